"""The cascaded flight controller of one quadrotor: pure arithmetic, no physics engine.

* outer position PID (decimated, default 60 Hz) -> desired world acceleration,
  limited to the upper half space and the tilt limit -> desired roll/pitch
  (yaw follows a setpoint);
* collective thrust: the desired acceleration projected on the body z axis;
* inner attitude PID at every physics step -> body torques;
* the X mixer (:class:`~netuav_vehicle.airframe.Mixer`) -> four rotor speed commands.

Gains are normalised by mass and inertia (:class:`~netuav_vehicle.profiles.PIDGains`).
The per-step code uses plain floats and ``math`` only: the in-process simulator
steps two vehicles 14,400 times per simulated minute.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from netuav_vehicle.airframe import Mixer, Quad4, Vec3
from netuav_vehicle.frames import Rotation, clamp
from netuav_vehicle.profiles import GRAVITY, PIDGains, QuadrotorParams

__all__ = [
    "AttitudeController",
    "AttitudeLoopState",
    "CascadedController",
    "PositionController",
    "PositionLoopState",
    "Setpoint",
    "collective_thrust",
    "integral_limit",
    "limit_acceleration",
    "shortest_angle",
    "tilt_for_acceleration",
]


def integral_limit(g: PIDGains) -> float:
    """Clamp on the integral state so that ``|ki * integral| <= i_limit``."""
    return g.i_limit / g.ki if g.ki > 0.0 else 0.0


def shortest_angle(e: float) -> float:
    """An angle error in (-pi, pi] taken the short way round (``e`` within one turn of it)."""
    if e > math.pi:
        e -= 2.0 * math.pi
    elif e < -math.pi:
        e += 2.0 * math.pi
    return e


@dataclass
class Setpoint:
    """What the position loop tracks: a held position or a moving trajectory, and a yaw.

    ``drag_ax, drag_ay, drag_az`` is the acceleration that cancels the linear drag at
    the setpoint velocity (so ramps track without an integrator). A trajectory
    setpoint (``moving``) moves on along its velocity, acceleration and jerk for
    ``since_set`` seconds after it was set.
    """

    x: float
    y: float
    z: float
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    drag_ax: float = 0.0
    drag_ay: float = 0.0
    drag_az: float = 0.0
    ax: float = 0.0
    ay: float = 0.0
    jx: float = 0.0
    jy: float = 0.0
    moving: bool = False
    since_set: float = 0.0
    yaw: float = 0.0


def limit_acceleration(ax: float, ay: float, az: float, tan_tilt: float) -> Vec3:
    """A desired acceleration [m/s^2] the vehicle can fly.

    Never "pull down": ``az`` is at least ``0.1 g``; then the horizontal part is scaled
    down to at most ``az tan(max_tilt)``, keeping its direction.
    """
    if az < 0.1 * GRAVITY:
        az = 0.1 * GRAVITY
    ah2 = ax * ax + ay * ay
    amax = az * tan_tilt
    if ah2 > amax * amax:
        s = amax / math.sqrt(ah2)
        ax *= s
        ay *= s
    return ax, ay, az


def tilt_for_acceleration(ax: float, ay: float, az: float, yaw: float) -> tuple[float, float]:
    """Roll and pitch [rad] that align body z with a desired acceleration at heading ``yaw``.

    The acceleration is expressed in the yaw-rotated frame
    (``R e3 = Rz(yaw) (c_r s_p, -s_r, c_r c_p)``).
    """
    cy = math.cos(yaw)
    sy = math.sin(yaw)
    axh = cy * ax + sy * ay
    ayh = -sy * ax + cy * ay
    pitch = math.atan2(axh, az)
    roll = math.atan2(-ayh, math.sqrt(axh * axh + az * az))
    return roll, pitch


def collective_thrust(mass: float, ax: float, ay: float, az: float, r: Rotation) -> float:
    """Thrust [N] of a desired acceleration projected on the body z axis; never negative."""
    thrust = mass * (ax * r[2] + ay * r[5] + az * r[8])
    if thrust < 0.0:
        thrust = 0.0
    return thrust


@dataclass
class PositionLoopState:
    """Memory of the position loop: integrals [m s], last output acceleration [m/s^2] and tilt [rad]."""

    ix: float = 0.0
    iy: float = 0.0
    iz: float = 0.0
    ax: float = 0.0
    ay: float = 0.0
    az: float = GRAVITY
    roll_d: float = 0.0
    pitch_d: float = 0.0


class PositionController:
    """PID on the position error -> desired world acceleration and the tilt that gives it.

    Parameters
    ----------
    params : QuadrotorParams
        Gains ``pos_xy``, ``pos_z``, the tilt limit, mass and drag coefficient.
    dt : float
        Period of this loop [s].
    """

    def __init__(self, params: QuadrotorParams, dt: float) -> None:
        self.dt = dt
        self.drag_per_mass = params.drag_coefficient / params.mass
        self.tan_tilt = math.tan(params.max_tilt)
        self.xy = params.pos_xy
        self.z = params.pos_z
        self.ilim_xy = integral_limit(params.pos_xy)
        self.ilim_z = integral_limit(params.pos_z)
        self.state = PositionLoopState()

    def update(self, sp: Setpoint, px: float, py: float, pz: float, vx: float, vy: float, vz: float) -> None:
        """One period: new integrals, acceleration and tilt in :attr:`state`."""
        dt = self.dt
        svx, svy = sp.vx, sp.vy
        fax, fay = sp.drag_ax, sp.drag_ay
        if sp.moving:  # the trajectory setpoint has moved on since it was set
            tau = sp.since_set
            sax = sp.ax + sp.jx * tau  # acceleration now
            say = sp.ay + sp.jy * tau
            ex = sp.x + (svx + (0.5 * sp.ax + sp.jx * tau / 6.0) * tau) * tau - px
            ey = sp.y + (svy + (0.5 * sp.ay + sp.jy * tau / 6.0) * tau) * tau - py
            svx += (sp.ax + 0.5 * sp.jx * tau) * tau
            svy += (sp.ay + 0.5 * sp.jy * tau) * tau
            kdrag = self.drag_per_mass
            fax, fay = kdrag * svx + sax, kdrag * svy + say
        else:
            ex = sp.x - px
            ey = sp.y - py
        ez = sp.z - pz
        st = self.state
        ix = clamp(st.ix + ex * dt, self.ilim_xy)
        iy = clamp(st.iy + ey * dt, self.ilim_xy)
        iz = clamp(st.iz + ez * dt, self.ilim_z)
        st.ix, st.iy, st.iz = ix, iy, iz
        g, gz = self.xy, self.z
        ax = g.kp * ex + g.ki * ix + g.kd * (svx - vx) + fax
        ay = g.kp * ey + g.ki * iy + g.kd * (svy - vy) + fay
        az = gz.kp * ez + gz.ki * iz + gz.kd * (sp.vz - vz) + sp.drag_az + GRAVITY
        ax, ay, az = limit_acceleration(ax, ay, az, self.tan_tilt)
        st.ax, st.ay, st.az = ax, ay, az
        st.roll_d, st.pitch_d = tilt_for_acceleration(ax, ay, az, sp.yaw)


@dataclass
class AttitudeLoopState:
    """Integrals of the attitude errors [rad s]."""

    iroll: float = 0.0
    ipitch: float = 0.0
    iyaw: float = 0.0


class AttitudeController:
    """PID on the roll/pitch/yaw error, damping on the body rates -> body torques [N m].

    Parameters
    ----------
    params : QuadrotorParams
        Gains ``att_rp``, ``att_yaw`` and the inertia.
    dt : float
        Period of this loop [s] (the physics step).
    """

    def __init__(self, params: QuadrotorParams, dt: float) -> None:
        self.dt = dt
        self.ixx, self.iyy, self.izz = params.ixx, params.iyy, params.izz
        self.rp = params.att_rp
        self.yaw = params.att_yaw
        self.ilim_rp = integral_limit(params.att_rp)
        self.ilim_yaw = integral_limit(params.att_yaw)
        self.state = AttitudeLoopState()

    def update(
        self, r: Rotation, wx: float, wy: float, wz: float, roll_d: float, pitch_d: float, yaw_d: float
    ) -> Vec3:
        """Body torques for attitude ``r``, world angular velocity ``w`` and the desired attitude."""
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
        roll = math.atan2(r21, r22)
        pitch = math.asin(clamp(-r20, 1.0))
        yaw = math.atan2(r10, r00)
        e_r = roll_d - roll
        e_p = pitch_d - pitch
        e_y = shortest_angle(yaw_d - yaw)
        # Body rates = R^T * world angular velocity.
        wbx = r00 * wx + r10 * wy + r20 * wz
        wby = r01 * wx + r11 * wy + r21 * wz
        wbz = r02 * wx + r12 * wy + r22 * wz
        st = self.state
        dt = self.dt
        ir = clamp(st.iroll + e_r * dt, self.ilim_rp)
        ip = clamp(st.ipitch + e_p * dt, self.ilim_rp)
        iyw = clamp(st.iyaw + e_y * dt, self.ilim_yaw)
        st.iroll, st.ipitch, st.iyaw = ir, ip, iyw
        g, gy = self.rp, self.yaw
        return (
            self.ixx * (g.kp * e_r + g.ki * ir - g.kd * wbx),
            self.iyy * (g.kp * e_p + g.ki * ip - g.kd * wby),
            self.izz * (gy.kp * e_y + gy.ki * iyw - gy.kd * wbz),
        )


class CascadedController:
    """Position loop every ``position_divider`` steps, attitude loop and mixer every step.

    The outer loop runs on the very first step.

    Parameters
    ----------
    params : QuadrotorParams
        Airframe and gains.
    initial_position : tuple of 3 floats
        The first (held) position setpoint [m].
    dt : float
        Physics step [s].
    position_divider : int
        Physics steps per position-loop period, >= 1.
    """

    def __init__(
        self, params: QuadrotorParams, initial_position: Vec3, dt: float, position_divider: int
    ) -> None:
        self.mass = params.mass
        self.drag_per_mass = params.drag_coefficient / params.mass
        self.dt = dt
        self.position_divider = position_divider
        self.setpoint = Setpoint(*initial_position)
        self.position = PositionController(params, dt * position_divider)
        self.attitude = AttitudeController(params, dt)
        self.mixer = Mixer(params)
        self._countdown = 0

    def hold(self, x: float, y: float, z: float, vx: float, vy: float, vz: float) -> None:
        """Hold a position, with a velocity feed-forward (its drag feed-forward included)."""
        sp = self.setpoint
        sp.x, sp.y, sp.z = x, y, z
        sp.vx, sp.vy, sp.vz = vx, vy, vz
        k = self.drag_per_mass
        sp.drag_ax, sp.drag_ay, sp.drag_az = k * vx, k * vy, k * vz
        sp.ax = sp.ay = 0.0
        sp.jx = sp.jy = 0.0
        sp.moving = False

    def track(self, position: Vec3, vx: float, vy: float, ax: float, ay: float, jx: float, jy: float) -> None:
        """Follow a horizontal trajectory from ``position`` now; altitude holds."""
        self.hold(*position, vx, vy, 0.0)
        sp = self.setpoint
        sp.ax, sp.ay = ax, ay
        sp.jx, sp.jy = jx, jy
        sp.moving = True
        sp.since_set = 0.0

    def set_yaw(self, yaw: float) -> None:
        """Yaw setpoint [rad], wrapped to (-pi, pi]."""
        self.setpoint.yaw = math.atan2(math.sin(yaw), math.cos(yaw))

    def step(
        self, r: Rotation, px: float, py: float, pz: float,
        vx: float, vy: float, vz: float, wx: float, wy: float, wz: float,
    ) -> Quad4:
        """Rotor speed commands [rpm] for the body state of this physics step."""
        sp = self.setpoint
        self._countdown -= 1
        if self._countdown <= 0:
            self._countdown = self.position_divider
            self.position.update(sp, px, py, pz, vx, vy, vz)
        pos = self.position.state
        thrust = collective_thrust(self.mass, pos.ax, pos.ay, pos.az, r)
        tx, ty, tz = self.attitude.update(r, wx, wy, wz, pos.roll_d, pos.pitch_d, sp.yaw)
        sp.since_set += self.dt
        return self.mixer.speed_commands(thrust, tx, ty, tz)
