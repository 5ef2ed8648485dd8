"""Crazyflie-class quadrotors simulated with pybullet (DIRECT mode).

Frames follow REP-103: the world is ENU (x east, y north, z up), the body is
FLU (x forward, y left, z up); metres, seconds, radians.  Attitude is reported
as roll/pitch/yaw of the ZYX (yaw-pitch-roll) convention, ``R = Rz Ry Rx``.

Each vehicle runs a cascaded controller:

* outer position PID (default 60 Hz) -> desired world acceleration -> desired
  collective thrust and roll/pitch (yaw follows a setpoint, default 0);
* inner attitude PID at the physics rate (default 240 Hz) -> body torques;
* X-configuration mixer -> four rotor speed commands clipped to
  ``[0, max_rpm]`` -> first-order motor lag -> rotor forces and drag torque,
  plus linear aerodynamic drag on the air-relative velocity (``F = -c (v - w)``
  with the horizontal wind ``w`` of :meth:`Quadrotor.set_wind`), applied to the
  pybullet body.

Performance note: the per-step code uses plain floats and the ``math``
module only, reads the body state with exactly two pybullet calls and writes
it with two (one force, one torque), because the in-process simulator steps
two vehicles 14,400 times per simulated minute.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import TracebackType

import numpy as np
import pybullet as p

from netuav_vehicle.profiles import GRAVITY, PIDGains, QuadrotorParams, hover_rpm

__all__ = [
    "QuadrotorParams",
    "QuadrotorState",
    "Quadrotor",
    "QuadrotorWorld",
]

_SQRT1_2 = math.sqrt(0.5)


def _finite_vec3(name: str, values: object) -> tuple[float, float, float]:
    """Validate a 3-vector of finite reals and return it as floats."""
    try:
        x, y, z = (float(v) for v in values)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of 3 finite floats, got {values!r}") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f"{name} must be finite, got {(x, y, z)!r}")
    return x, y, z


@dataclass
class QuadrotorState:
    """Measured state of one quadrotor.

    Attributes
    ----------
    position : numpy.ndarray
        World (ENU) position of the centre of mass [m], shape (3,).
    attitude : numpy.ndarray
        Roll, pitch, yaw [rad] (ZYX convention), shape (3,).
    velocity : numpy.ndarray
        World-frame linear velocity [m/s], shape (3,).
    angular_velocity : numpy.ndarray
        World-frame angular velocity [rad/s], shape (3,).
    """

    position: np.ndarray
    attitude: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray


class Quadrotor:
    """One simulated quadrotor with its cascaded PID controller.

    Instances are created by :meth:`QuadrotorWorld.add_vehicle`; do not build
    them directly.  Physics advances only through :meth:`QuadrotorWorld.step`.
    """

    def __init__(
        self,
        world: QuadrotorWorld,
        body_id: int,
        params: QuadrotorParams,
        initial_position: tuple[float, float, float],
        dt: float,
        position_divider: int,
    ) -> None:
        self._world = world
        self._body = body_id
        self._cid = world.client_id
        self._params = params
        self._dt = dt

        # Cached pybullet bindings: attribute lookups on the module cost time.
        self._get_pose = p.getBasePositionAndOrientation
        self._get_vel = p.getBaseVelocity
        self._apply_force = p.applyExternalForce
        self._apply_torque = p.applyExternalTorque
        self._world_frame = p.WORLD_FRAME

        # Flattened constants used by the per-step code.
        self._m = params.mass
        self._ixx, self._iyy, self._izz = params.ixx, params.iyy, params.izz
        self._kf = params.kf
        self._k_yaw = params.km / params.kf  # rotor drag torque per newton of thrust
        self._d = params.arm_length * _SQRT1_2  # rotor offset along body x and y
        self._max_rpm = params.max_rpm
        self._max_thrust = 4.0 * params.kf * params.max_rpm**2
        # Exact discretisation of the first-order lag over one physics step.
        self._motor_alpha = 1.0 - math.exp(-dt / params.motor_time_constant)
        self._cd = params.drag_coefficient
        self._tan_tilt = math.tan(params.max_tilt)
        self._max_tilt = params.max_tilt

        self._div = position_divider
        self._outer_dt = dt * position_divider
        self._count = 0  # run the outer loop on the very first step

        pxy, pz, arp, ayaw = params.pos_xy, params.pos_z, params.att_rp, params.att_yaw
        self._kp_xy, self._ki_xy, self._kd_xy = pxy.kp, pxy.ki, pxy.kd
        self._kp_z, self._ki_z, self._kd_z = pz.kp, pz.ki, pz.kd
        self._kp_rp, self._ki_rp, self._kd_rp = arp.kp, arp.ki, arp.kd
        self._kp_yaw, self._ki_yaw, self._kd_yaw = ayaw.kp, ayaw.ki, ayaw.kd
        self._ilim_xy = _integral_limit(pxy)
        self._ilim_z = _integral_limit(pz)
        self._ilim_rp = _integral_limit(arp)
        self._ilim_yaw = _integral_limit(ayaw)

        # Setpoints (position, velocity feed-forward, yaw).
        self._sx, self._sy, self._sz = initial_position
        self._svx = self._svy = self._svz = 0.0
        self._fax = self._fay = self._faz = 0.0
        # Trajectory setpoints move along their velocity and acceleration between
        # updates (set_trajectory_setpoint); plain position setpoints hold.
        self._sax = self._say = 0.0
        self._sjx = self._sjy = 0.0
        self._moving = False
        self._since_set = 0.0
        self._syaw = 0.0
        self._wind_x = self._wind_y = 0.0

        # Controller memory.
        self._ix = self._iy = self._iz = 0.0
        self._iroll = self._ipitch = self._iyaw = 0.0
        self._ax = self._ay = 0.0
        self._az = GRAVITY
        self._roll_d = self._pitch_d = 0.0

        # Rotors start at hover speed so the vehicle does not drop at t=0.
        w_h = hover_rpm(params)
        self._w0 = self._w1 = self._w2 = self._w3 = w_h

    # ------------------------------------------------------------------ API
    @property
    def params(self) -> QuadrotorParams:
        """Parameters this vehicle was created with."""
        return self._params

    @property
    def body_id(self) -> int:
        """pybullet body unique id."""
        return self._body

    @property
    def motor_rpm(self) -> tuple[float, float, float, float]:
        """Current (lagged) rotor speeds [rpm], motors 0..3.

        Motor 0 is front-right, 1 rear-right, 2 rear-left, 3 front-left.
        """
        return (self._w0, self._w1, self._w2, self._w3)

    @property
    def position_setpoint(self) -> tuple[float, float, float]:
        """Current position setpoint [m] (world ENU)."""
        return (self._sx, self._sy, self._sz)

    def set_position_setpoint(
        self,
        x: float,
        y: float,
        z: float,
        vx: float = 0.0,
        vy: float = 0.0,
        vz: float = 0.0,
    ) -> None:
        """Set the position setpoint and optional velocity feed-forward.

        Parameters
        ----------
        x, y, z : float
            World (ENU) position setpoint [m]; must be finite.
        vx, vy, vz : float, optional
            Setpoint velocity [m/s] used as derivative-term reference
            (feed-forward for moving setpoints); must be finite.  Default 0,
            i.e. a fixed setpoint.

        Raises
        ------
        ValueError
            If any argument is not a finite real number.
        """
        sx, sy, sz = _finite_vec3("position setpoint (x, y, z)", (x, y, z))
        svx, svy, svz = _finite_vec3("velocity feed-forward (vx, vy, vz)", (vx, vy, vz))
        self._sx, self._sy, self._sz = sx, sy, sz
        self._svx, self._svy, self._svz = svx, svy, svz
        # Drag feed-forward: the acceleration needed to cancel the linear drag
        # at the setpoint velocity, so ramps are tracked without an integrator.
        k = self._cd / self._m
        self._fax, self._fay, self._faz = k * svx, k * svy, k * svz
        self._sax = self._say = 0.0
        self._sjx = self._sjy = 0.0
        self._moving = False

    def set_trajectory_setpoint(
        self,
        position: tuple[float, float, float],
        velocity_xy: tuple[float, float],
        acceleration_xy: tuple[float, float],
        jerk_xy: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        """Set a moving horizontal setpoint: position, velocity, acceleration and jerk now.

        Until the next call the position controller tracks
        ``p + v tau + a tau^2 / 2 + j tau^3 / 6`` with its velocity and
        acceleration as feed-forward (``tau`` the time since this call), the
        kinematic trajectory a smoother hands its position controller (PX4's
        trajectory setpoint: position, velocity and acceleration). Altitude
        holds.

        Raises
        ------
        ValueError
            If any value is not finite.
        """
        vx, vy, _ = _finite_vec3("trajectory velocity (vx, vy)", (*velocity_xy, 0.0))
        ax, ay, _ = _finite_vec3("trajectory acceleration (ax, ay)", (*acceleration_xy, 0.0))
        jx, jy, _ = _finite_vec3("trajectory jerk (jx, jy)", (*jerk_xy, 0.0))
        self.set_position_setpoint(*position, vx, vy, 0.0)
        self._sax, self._say = ax, ay
        self._sjx, self._sjy = jx, jy
        self._moving = True
        self._since_set = 0.0

    def set_wind(self, wx: float, wy: float) -> None:
        """Set the horizontal wind velocity (east, north) [m/s] the drag acts against.

        The controller does not know the wind; it is a disturbance.

        Raises
        ------
        ValueError
            If either component is not finite.
        """
        x, y = float(wx), float(wy)
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"wind (wx, wy) must be finite, got {(wx, wy)!r}")
        self._wind_x, self._wind_y = x, y

    @property
    def wind(self) -> tuple[float, float]:
        """Current horizontal wind velocity (east, north) [m/s]."""
        return (self._wind_x, self._wind_y)

    def set_yaw_setpoint(self, yaw: float) -> None:
        """Set the yaw setpoint [rad] (finite; wrapped to (-pi, pi]).

        Raises
        ------
        ValueError
            If ``yaw`` is not finite.
        """
        yaw = float(yaw)
        if not math.isfinite(yaw):
            raise ValueError(f"yaw must be finite, got {yaw!r}")
        self._syaw = math.atan2(math.sin(yaw), math.cos(yaw))

    def state(self) -> QuadrotorState:
        """Read the current state from pybullet.

        Returns
        -------
        QuadrotorState
            Position, attitude (roll, pitch, yaw), world velocity and
            world angular velocity, all as float arrays of shape (3,).
        """
        pos, orn = p.getBasePositionAndOrientation(self._body, physicsClientId=self._cid)
        lin, ang = p.getBaseVelocity(self._body, physicsClientId=self._cid)
        return QuadrotorState(
            position=np.array(pos, dtype=float),
            attitude=np.array(_euler_from_quaternion(*orn), dtype=float),
            velocity=np.array(lin, dtype=float),
            angular_velocity=np.array(ang, dtype=float),
        )

    # ------------------------------------------------------------ internals
    def _control_step(self) -> None:
        """Run the controller and apply force/torque for one physics step.

        Hot path: plain floats, locals, four pybullet calls.
        """
        cid = self._cid
        body = self._body
        dt = self._dt
        (px, py, pz), (qx, qy, qz, qw) = self._get_pose(body, physicsClientId=cid)
        (vx, vy, vz), (wx, wy, wz) = self._get_vel(body, physicsClientId=cid)

        # Rotation matrix body->world from the unit quaternion.
        xx = qx * qx
        yy = qy * qy
        zz = qz * qz
        xy = qx * qy
        xz = qx * qz
        yz = qy * qz
        wxq = qw * qx
        wyq = qw * qy
        wzq = qw * qz
        r00 = 1.0 - 2.0 * (yy + zz)
        r01 = 2.0 * (xy - wzq)
        r02 = 2.0 * (xz + wyq)
        r10 = 2.0 * (xy + wzq)
        r11 = 1.0 - 2.0 * (xx + zz)
        r12 = 2.0 * (yz - wxq)
        r20 = 2.0 * (xz - wyq)
        r21 = 2.0 * (yz + wxq)
        r22 = 1.0 - 2.0 * (xx + yy)

        # ---- outer position loop (decimated) ----
        self._count -= 1
        if self._count <= 0:
            self._count = self._div
            odt = self._outer_dt
            svx, svy = self._svx, self._svy
            fax, fay = self._fax, self._fay
            if self._moving:  # the trajectory setpoint has moved on since it was set
                tau = self._since_set
                sax = self._sax + self._sjx * tau  # acceleration now
                say = self._say + self._sjy * tau
                ex = self._sx + (svx + (0.5 * self._sax + self._sjx * tau / 6.0) * tau) * tau - px
                ey = self._sy + (svy + (0.5 * self._say + self._sjy * tau / 6.0) * tau) * tau - py
                svx += (self._sax + 0.5 * self._sjx * tau) * tau
                svy += (self._say + 0.5 * self._sjy * tau) * tau
                kdrag = self._cd / self._m
                fax, fay = kdrag * svx + sax, kdrag * svy + say
            else:
                ex = self._sx - px
                ey = self._sy - py
            ez = self._sz - pz
            lim = self._ilim_xy
            ix = self._ix + ex * odt
            ix = lim if ix > lim else (-lim if ix < -lim else ix)
            iy = self._iy + ey * odt
            iy = lim if iy > lim else (-lim if iy < -lim else iy)
            lim = self._ilim_z
            iz = self._iz + ez * odt
            iz = lim if iz > lim else (-lim if iz < -lim else iz)
            self._ix, self._iy, self._iz = ix, iy, iz
            kp = self._kp_xy
            ki = self._ki_xy
            kd = self._kd_xy
            ax = kp * ex + ki * ix + kd * (svx - vx) + fax
            ay = kp * ey + ki * iy + kd * (svy - vy) + fay
            az = self._kp_z * ez + self._ki_z * iz + self._kd_z * (self._svz - vz) + self._faz + GRAVITY
            # Never command "pull down": keep the thrust vector in the upper half space.
            if az < 0.1 * GRAVITY:
                az = 0.1 * GRAVITY
            # Tilt limit: the horizontal part may not exceed az * tan(max_tilt).
            ah2 = ax * ax + ay * ay
            amax = az * self._tan_tilt
            if ah2 > amax * amax:
                s = amax / math.sqrt(ah2)
                ax *= s
                ay *= s
            self._ax, self._ay, self._az = ax, ay, az
            # Desired roll/pitch: align body z with the desired acceleration,
            # expressed in the yaw-rotated frame (R e3 = Rz(yaw) (c_r s_p, -s_r, c_r c_p)).
            syaw = self._syaw
            cy = math.cos(syaw)
            sy = math.sin(syaw)
            axh = cy * ax + sy * ay
            ayh = -sy * ax + cy * ay
            self._pitch_d = math.atan2(axh, az)
            self._roll_d = math.atan2(-ayh, math.sqrt(axh * axh + az * az))
            ax_c, ay_c, az_c = ax, ay, az
        else:
            ax_c, ay_c, az_c = self._ax, self._ay, self._az

        # ---- collective thrust: project desired acceleration on body z ----
        thrust = self._m * (ax_c * r02 + ay_c * r12 + az_c * r22)
        if thrust < 0.0:
            thrust = 0.0

        # ---- inner attitude loop (every physics step) ----
        roll = math.atan2(r21, r22)
        s = -r20
        pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
        yaw = math.atan2(r10, r00)
        e_r = self._roll_d - roll
        e_p = self._pitch_d - pitch
        e_y = self._syaw - yaw
        # Shortest way round for yaw.
        if e_y > math.pi:
            e_y -= 2.0 * math.pi
        elif e_y < -math.pi:
            e_y += 2.0 * math.pi
        # Body rates = R^T * world angular velocity.
        wbx = r00 * wx + r10 * wy + r20 * wz
        wby = r01 * wx + r11 * wy + r21 * wz
        wbz = r02 * wx + r12 * wy + r22 * wz
        lim = self._ilim_rp
        ir = self._iroll + e_r * dt
        ir = lim if ir > lim else (-lim if ir < -lim else ir)
        ip = self._ipitch + e_p * dt
        ip = lim if ip > lim else (-lim if ip < -lim else ip)
        lim = self._ilim_yaw
        iyw = self._iyaw + e_y * dt
        iyw = lim if iyw > lim else (-lim if iyw < -lim else iyw)
        self._iroll, self._ipitch, self._iyaw = ir, ip, iyw
        kp = self._kp_rp
        ki = self._ki_rp
        kd = self._kd_rp
        tx = self._ixx * (kp * e_r + ki * ir - kd * wbx)
        ty = self._iyy * (kp * e_p + ki * ip - kd * wby)
        tz = self._izz * (self._kp_yaw * e_y + self._ki_yaw * iyw - self._kd_yaw * wbz)

        # ---- X mixer: per-rotor thrust, then rotor speed command ----
        # Motors: 0 front-right (+d,-d), 1 rear-right (-d,-d), 2 rear-left (-d,+d),
        # 3 front-left (+d,+d); yaw sign -,+,-,+ (diagonal pairs spin alike).
        d = self._d
        kyaw = self._k_yaw
        a = 0.25 * thrust
        b = 0.25 * tx / d
        c = 0.25 * ty / d
        e = 0.25 * tz / kyaw
        kf = self._kf
        wmax = self._max_rpm
        alpha = self._motor_alpha
        f = a - b - c - e
        wc = math.sqrt(f / kf) if f > 0.0 else 0.0
        w0 = self._w0
        w0 += alpha * ((wmax if wc > wmax else wc) - w0)
        f = a - b + c + e
        wc = math.sqrt(f / kf) if f > 0.0 else 0.0
        w1 = self._w1
        w1 += alpha * ((wmax if wc > wmax else wc) - w1)
        f = a + b + c - e
        wc = math.sqrt(f / kf) if f > 0.0 else 0.0
        w2 = self._w2
        w2 += alpha * ((wmax if wc > wmax else wc) - w2)
        f = a + b - c + e
        wc = math.sqrt(f / kf) if f > 0.0 else 0.0
        w3 = self._w3
        w3 += alpha * ((wmax if wc > wmax else wc) - w3)
        self._w0, self._w1, self._w2, self._w3 = w0, w1, w2, w3

        # ---- actual rotor forces -> body wrench ----
        f0 = kf * w0 * w0
        f1 = kf * w1 * w1
        f2 = kf * w2 * w2
        f3 = kf * w3 * w3
        t_act = f0 + f1 + f2 + f3
        tbx = d * (-f0 - f1 + f2 + f3)
        tby = d * (-f0 + f1 + f2 - f3)
        tbz = kyaw * (-f0 + f1 - f2 + f3)

        # World-frame force: thrust along body z plus linear drag on the airspeed.
        cd = self._cd
        fx = r02 * t_act - cd * (vx - self._wind_x)
        fy = r12 * t_act - cd * (vy - self._wind_y)
        fz = r22 * t_act - cd * vz
        # World-frame torque: R * body torque.
        twx = r00 * tbx + r01 * tby + r02 * tbz
        twy = r10 * tbx + r11 * tby + r12 * tbz
        twz = r20 * tbx + r21 * tby + r22 * tbz
        # One cheap check guards the physics: any NaN/inf makes the sum non-finite.
        if not math.isfinite(fx + fy + fz + twx + twy + twz):
            raise FloatingPointError(
                f"non-finite wrench for body {body}: force {(fx, fy, fz)}, torque {(twx, twy, twz)}"
            )
        wf = self._world_frame
        self._apply_force(body, -1, (fx, fy, fz), (px, py, pz), wf, physicsClientId=cid)
        self._apply_torque(body, -1, (twx, twy, twz), wf, physicsClientId=cid)
        self._since_set += dt


def _integral_limit(g: PIDGains) -> float:
    """Clamp on the integral state so that ``|ki * integral| <= i_limit``."""
    return g.i_limit / g.ki if g.ki > 0.0 else 0.0


def _euler_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw (ZYX) from a unit quaternion (x, y, z, w)."""
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = 2.0 * (qw * qy - qz * qx)
    pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


class QuadrotorWorld:
    """A pybullet DIRECT world holding any number of quadrotors.

    Parameters
    ----------
    physics_hz : int, optional
        Physics (and attitude loop) rate [Hz], 60..10000; default 240, the
        pybullet default time step.
    position_loop_hz : float, optional
        Rate of the outer position loop [Hz], default 60; rounded to an
        integer divider of ``physics_hz`` (at least 1).
    ground_plane : bool, optional
        Add a static collision plane at z = 0 (default False: free flight,
        cheaper, and the vehicles never need to land here).

    Notes
    -----
    The world owns its pybullet client; call :meth:`close` (or use it as a
    context manager) to disconnect.  Gravity is -9.81 m/s^2 along world z.
    """

    def __init__(
        self,
        physics_hz: int = 240,
        position_loop_hz: float = 60.0,
        ground_plane: bool = False,
    ) -> None:
        if isinstance(physics_hz, bool) or not isinstance(physics_hz, (int, np.integer)):
            raise ValueError(f"physics_hz must be an integer in [60, 10000], got {physics_hz!r}")
        if not 60 <= int(physics_hz) <= 10000:
            raise ValueError(f"physics_hz must be in [60, 10000], got {physics_hz!r}")
        plh = float(position_loop_hz)
        if not math.isfinite(plh) or not 0.0 < plh <= float(physics_hz):
            raise ValueError(f"position_loop_hz must be in (0, physics_hz={physics_hz}], got {position_loop_hz!r}")
        self._hz = int(physics_hz)
        self._dt = 1.0 / self._hz
        self._divider = max(1, int(math.floor(self._hz / plh + 0.5)))
        self._vehicles: list[Quadrotor] = []
        self._steps = 0
        self._cid: int | None = p.connect(p.DIRECT)
        if self._cid < 0:
            raise RuntimeError("pybullet.connect(DIRECT) failed")
        cid = self._cid
        p.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=cid)
        p.setTimeStep(self._dt, physicsClientId=cid)
        if ground_plane:
            plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
            p.createMultiBody(0.0, plane, physicsClientId=cid)
        self._step_sim = p.stepSimulation

    # ------------------------------------------------------------------ API
    @property
    def client_id(self) -> int:
        """pybullet physics client id."""
        if self._cid is None:
            raise RuntimeError("QuadrotorWorld is closed")
        return self._cid

    @property
    def dt(self) -> float:
        """Physics time step [s]."""
        return self._dt

    @property
    def physics_hz(self) -> int:
        """Physics rate [Hz]."""
        return self._hz

    @property
    def time(self) -> float:
        """Simulated time since creation [s] (steps * dt)."""
        return self._steps * self._dt

    @property
    def vehicles(self) -> tuple[Quadrotor, ...]:
        """Vehicles in creation order."""
        return tuple(self._vehicles)

    def add_vehicle(
        self,
        params: QuadrotorParams,
        initial_position: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 1.0),
    ) -> Quadrotor:
        """Create a quadrotor at rest, level, with rotors at hover speed.

        Parameters
        ----------
        params : QuadrotorParams
            Airframe and controller parameters (e.g. ``get_profile(...)``).
        initial_position : sequence of 3 floats, optional
            Initial world position [m]; also the initial position setpoint.

        Returns
        -------
        Quadrotor
            The new vehicle.

        Raises
        ------
        ValueError
            If ``params`` is not a QuadrotorParams or the position is not
            three finite floats.
        """
        if not isinstance(params, QuadrotorParams):
            raise ValueError(f"params must be a QuadrotorParams, got {type(params).__name__}")
        pos = _finite_vec3("initial_position", initial_position)
        cid = self.client_id
        # Sphere collision shape sized like the airframe; inertia is then set explicitly.
        col = p.createCollisionShape(p.GEOM_SPHERE, radius=params.arm_length + 0.02, physicsClientId=cid)
        body = p.createMultiBody(
            baseMass=params.mass,
            baseCollisionShapeIndex=col,
            basePosition=pos,
            baseOrientation=(0.0, 0.0, 0.0, 1.0),
            physicsClientId=cid,
        )
        # Default damping would add unmodelled drag; our drag model is explicit.
        # Bullet puts bodies at rest to sleep after ~2 s, and applied forces do
        # not wake them: a hovering UAV would freeze in place for good.
        p.changeDynamics(
            body,
            -1,
            localInertiaDiagonal=(params.ixx, params.iyy, params.izz),
            linearDamping=0.0,
            angularDamping=0.0,
            activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=cid,
        )
        # The fleet tracks one shared reference (paper Sec. VI) while the UAVs
        # are "networked in far distance": they must not collide with each
        # other in this shared world, so bodies do not collide at all.
        p.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=cid)
        quad = Quadrotor(self, body, params, pos, self._dt, self._divider)
        self._vehicles.append(quad)
        return quad

    def step(self, n: int = 1) -> None:
        """Advance the world ``n`` physics steps.

        Each step runs every vehicle's controller (which applies its force and
        torque) and then a single ``stepSimulation`` for the whole world.

        Parameters
        ----------
        n : int, optional
            Number of physics steps, >= 0 (default 1).
        """
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n!r}")
        cid = self.client_id
        step_sim = self._step_sim
        controls = [v._control_step for v in self._vehicles]
        for _ in range(n):
            for ctrl in controls:
                ctrl()
            step_sim(physicsClientId=cid)
        self._steps += n

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if self._cid is not None:
            try:
                p.disconnect(physicsClientId=self._cid)
            finally:
                self._cid = None
                self._vehicles.clear()

    def __enter__(self) -> QuadrotorWorld:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        # Best effort: a leaked DIRECT client keeps its memory until exit.
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown may have torn down pybullet
            pass
