"""The X-configuration airframe as arithmetic: mixer, motor lag, rotor forces and drag.

No physics engine here: :mod:`~netuav_vehicle.quadrotor` reads the body state from
pybullet, hands it to the controller (:mod:`~netuav_vehicle.controllers`) and these
models, and applies the world wrench they return.

Motors: 0 front-right (+d, -d), 1 rear-right (-d, -d), 2 rear-left (-d, +d),
3 front-left (+d, +d) in body (x, y), ``d = arm_length / sqrt(2)``; their reaction
torques have signs -, +, -, + (diagonal pairs spin alike). A rotor at ``w`` rpm
pushes ``kf w^2`` [N] and twists ``km w^2`` [N m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from netuav_vehicle.frames import Rotation
from netuav_vehicle.profiles import QuadrotorParams, hover_rpm

__all__ = ["Airframe", "Mixer", "MotorState", "Motors", "Vec3", "drag_force"]

_SQRT1_2 = math.sqrt(0.5)

Vec3 = tuple[float, float, float]
#: One value per motor, motors 0..3.
Quad4 = tuple[float, float, float, float]


class Mixer:
    """Allocation between collective thrust and body torques and the four rotors.

    Parameters
    ----------
    params : QuadrotorParams
        Arm length, thrust and torque coefficients and the speed limit.
    """

    def __init__(self, params: QuadrotorParams) -> None:
        self.d = params.arm_length * _SQRT1_2  # rotor offset along body x and y [m]
        self.k_yaw = params.km / params.kf  # rotor drag torque per newton of thrust [m]
        self.kf = params.kf
        self.max_rpm = params.max_rpm

    def rotor_thrusts(self, thrust: float, tx: float, ty: float, tz: float) -> Quad4:
        """Per-rotor thrusts [N] that produce ``thrust`` [N] and body torques ``(tx, ty, tz)`` [N m]."""
        a = 0.25 * thrust
        b = 0.25 * tx / self.d
        c = 0.25 * ty / self.d
        e = 0.25 * tz / self.k_yaw
        return (a - b - c - e, a - b + c + e, a + b + c - e, a + b - c + e)

    def speed_commands(self, thrust: float, tx: float, ty: float, tz: float) -> Quad4:
        """Rotor speed commands [rpm] for a thrust and body torques, each clipped to ``[0, max_rpm]``."""
        kf = self.kf
        wmax = self.max_rpm
        f0, f1, f2, f3 = self.rotor_thrusts(thrust, tx, ty, tz)
        w0 = math.sqrt(f0 / kf) if f0 > 0.0 else 0.0
        w1 = math.sqrt(f1 / kf) if f1 > 0.0 else 0.0
        w2 = math.sqrt(f2 / kf) if f2 > 0.0 else 0.0
        w3 = math.sqrt(f3 / kf) if f3 > 0.0 else 0.0
        return (
            wmax if w0 > wmax else w0,
            wmax if w1 > wmax else w1,
            wmax if w2 > wmax else w2,
            wmax if w3 > wmax else w3,
        )

    def wrench(self, f0: float, f1: float, f2: float, f3: float) -> Quad4:
        """The inverse of :meth:`rotor_thrusts`: collective thrust [N] and body torques [N m]."""
        d = self.d
        return (
            f0 + f1 + f2 + f3,
            d * (-f0 - f1 + f2 + f3),
            d * (-f0 + f1 + f2 - f3),
            self.k_yaw * (-f0 + f1 - f2 + f3),
        )


@dataclass
class MotorState:
    """Lagged rotor speeds [rpm], motors 0..3."""

    w0: float
    w1: float
    w2: float
    w3: float


class Motors:
    """Four motors, each a first-order lag from its speed command to its speed.

    They start at hover speed, so a vehicle does not drop at t = 0.

    Parameters
    ----------
    params : QuadrotorParams
        The motor time constant and the hover speed's mass and thrust coefficient.
    dt : float
        Step [s] the lag is discretised over (exactly).
    """

    def __init__(self, params: QuadrotorParams, dt: float) -> None:
        self.alpha = 1.0 - math.exp(-dt / params.motor_time_constant)
        w_h = hover_rpm(params)
        self.state = MotorState(w_h, w_h, w_h, w_h)

    @property
    def speeds(self) -> Quad4:
        """Current rotor speeds [rpm], motors 0..3."""
        s = self.state
        return (s.w0, s.w1, s.w2, s.w3)

    def step(self, commands: Quad4) -> Quad4:
        """Advance the speeds one step towards ``commands`` [rpm]; return the new speeds.

        ``w += alpha (command - w)``, with ``alpha = 1 - exp(-dt / tau)`` the exact
        discretisation of the lag over a step that holds its command.
        """
        alpha = self.alpha
        s = self.state
        c0, c1, c2, c3 = commands
        w0 = s.w0 + alpha * (c0 - s.w0)
        w1 = s.w1 + alpha * (c1 - s.w1)
        w2 = s.w2 + alpha * (c2 - s.w2)
        w3 = s.w3 + alpha * (c3 - s.w3)
        s.w0, s.w1, s.w2, s.w3 = w0, w1, w2, w3
        return (w0, w1, w2, w3)


def drag_force(cd: float, vx: float, vy: float, vz: float, wind_x: float, wind_y: float) -> Vec3:
    """Linear aerodynamic drag [N] on the air-relative velocity, ``-cd (v - w)``; the wind is horizontal."""
    return (-(cd * (vx - wind_x)), -(cd * (vy - wind_y)), -(cd * vz))


class Airframe:
    """The rotor forces and drag of one vehicle, as a world-frame wrench.

    Parameters
    ----------
    params : QuadrotorParams
        Geometry, coefficients and the drag coefficient.
    """

    def __init__(self, params: QuadrotorParams) -> None:
        self.mixer = Mixer(params)
        self.drag_coefficient = params.drag_coefficient
        #: Horizontal wind (east, north) [m/s] the drag acts against.
        self.wind: tuple[float, float] = (0.0, 0.0)

    def wrench(self, r: Rotation, speeds: Quad4, vx: float, vy: float, vz: float) -> tuple[Vec3, Vec3]:
        """World force [N] and torque [N m] of rotors at ``speeds`` [rpm] on a body at attitude ``r``.

        The force is the total thrust along body z plus the drag on the airspeed; the torque
        is the body torque rotated into the world.
        """
        kf = self.mixer.kf
        w0, w1, w2, w3 = speeds
        thrust, tbx, tby, tbz = self.mixer.wrench(kf * w0 * w0, kf * w1 * w1, kf * w2 * w2, kf * w3 * w3)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
        dx, dy, dz = drag_force(self.drag_coefficient, vx, vy, vz, *self.wind)
        force = (r02 * thrust + dx, r12 * thrust + dy, r22 * thrust + dz)
        torque = (
            r00 * tbx + r01 * tby + r02 * tbz,
            r10 * tbx + r11 * tby + r12 * tbz,
            r20 * tbx + r21 * tby + r22 * tbz,
        )
        return force, torque
