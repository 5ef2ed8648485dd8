"""Physical and controller parameters of the simulated quadrotors.

Two Crazyflie-class profiles are shipped.  They play the role of the paper's
"two nonlinear UAVs with different tracking performances" (Sec. VI): the same
airframe model, but one vehicle is tuned tightly with fast motors and the other
carries a 20 % payload, has slower motors and softer, less damped gains.

Units are SI throughout (kg, m, s, rad); rotor speeds are in rpm, which is the
unit the Crazyflie thrust/torque coefficients are quoted in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from netuav_common.validation import finite_float, nonneg_float, positive_float
from netuav_vehicle.reference_smoother import SmootherLimits

__all__ = [
    "GRAVITY",
    "PX4_MANUAL_LIMITS",
    "PX4_AUTO_LIMITS",
    "PIDGains",
    "QuadrotorParams",
    "PROFILES",
    "get_profile",
    "hover_rpm",
]

#: Magnitude of the gravitational acceleration [m/s^2] (world -z in ENU).
GRAVITY = 9.81

#: PX4's default horizontal limits of its jerk-limited trajectory in manual
#: position mode: MPC_ACC_HOR_MAX = 5 m/s^2, MPC_JERK_MAX = 8 m/s^3.
PX4_MANUAL_LIMITS = SmootherLimits(max_acceleration=5.0, max_jerk=8.0)
#: PX4's default horizontal limits in auto (mission) mode: MPC_ACC_HOR = 3 m/s^2,
#: MPC_JERK_AUTO = 4 m/s^3.
PX4_AUTO_LIMITS = SmootherLimits(max_acceleration=3.0, max_jerk=4.0)


@dataclass(frozen=True)
class PIDGains:
    """Gains of one PID channel.

    Gains are normalised by the plant's mass or inertia: the position loop
    outputs an acceleration [m/s^2] and the attitude loop an angular
    acceleration [rad/s^2] that is multiplied by the inertia to get a torque.
    This keeps the closed-loop bandwidth independent of the payload.

    Parameters
    ----------
    kp : float
        Proportional gain, >= 0.
    ki : float
        Integral gain, >= 0.
    kd : float
        Derivative gain (acts on the measured rate), >= 0.
    i_limit : float
        Largest magnitude of the integral *contribution* ``ki * integral``
        (anti-windup clamp), >= 0, in the loop's output unit.
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    i_limit: float = 0.0

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "i_limit"):
            nonneg_float(getattr(self, name), f"PIDGains.{name}")


@dataclass(frozen=True)
class QuadrotorParams:
    """Airframe, actuator and controller parameters of one quadrotor.

    The airframe is an X configuration; motor ``i`` sits at
    ``arm_length`` from the centre on the diagonals.  Motor thrust is
    ``kf * rpm**2`` [N] and its reaction torque ``km * rpm**2`` [N m].

    Parameters
    ----------
    name : str
        Profile name.
    mass : float
        Total mass [kg], > 0.
    arm_length : float
        Centre-to-rotor distance [m], > 0.
    ixx, iyy, izz : float
        Principal moments of inertia [kg m^2], > 0.
    kf : float
        Thrust coefficient [N / rpm^2], > 0.
    km : float
        Rotor drag-torque coefficient [N m / rpm^2], > 0.
    max_rpm : float
        Motor speed saturation [rpm], > 0; must exceed the hover speed.
    motor_time_constant : float
        Time constant of the first-order motor lag [s], > 0.
    drag_coefficient : float
        Linear aerodynamic drag [N s/m] on the air-relative velocity:
        ``F = -drag_coefficient * (v - wind)``, >= 0.
    pos_xy, pos_z : PIDGains
        Outer position loop gains (output: acceleration [m/s^2]).
    att_rp, att_yaw : PIDGains
        Inner attitude loop gains (output: angular acceleration [rad/s^2]).
    max_tilt : float
        Largest commanded roll/pitch [rad], in (0, pi/2).
    smoother : SmootherLimits
        Per-axis acceleration and jerk limits of the vehicle's trajectory
        smoother (:mod:`~netuav_vehicle.reference_smoother`); the acceleration
        limit may not exceed what the tilt limit allows, ``g tan(max_tilt)``.
    """

    name: str
    mass: float = 0.027
    arm_length: float = 0.0397
    ixx: float = 1.4e-5
    iyy: float = 1.4e-5
    izz: float = 2.17e-5
    kf: float = 3.16e-10
    km: float = 7.94e-12
    max_rpm: float = 21702.0
    motor_time_constant: float = 0.02
    drag_coefficient: float = 0.01
    pos_xy: PIDGains = field(default_factory=lambda: PIDGains(4.0, 0.0, 3.2, 0.0))
    pos_z: PIDGains = field(default_factory=lambda: PIDGains(6.0, 2.0, 4.0, 3.0))
    att_rp: PIDGains = field(default_factory=lambda: PIDGains(400.0, 0.0, 32.0, 0.0))
    att_yaw: PIDGains = field(default_factory=lambda: PIDGains(100.0, 0.0, 16.0, 0.0))
    max_tilt: float = 0.5
    smoother: SmootherLimits = field(default_factory=lambda: PX4_MANUAL_LIMITS)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        for attr in (
            "mass",
            "arm_length",
            "ixx",
            "iyy",
            "izz",
            "kf",
            "km",
            "max_rpm",
            "motor_time_constant",
        ):
            positive_float(getattr(self, attr), attr)
        nonneg_float(self.drag_coefficient, "drag_coefficient")
        finite_float(self.max_tilt, "max_tilt")
        if not 0.0 < self.max_tilt < 0.5 * math.pi:
            raise ValueError(f"max_tilt must be in (0, pi/2) rad, got {self.max_tilt!r}")
        if not isinstance(self.smoother, SmootherLimits):
            raise ValueError("smoother must be a SmootherLimits instance")
        if self.smoother.max_acceleration > GRAVITY * math.tan(self.max_tilt):
            raise ValueError(f"smoother.max_acceleration {self.smoother.max_acceleration} m/s^2 exceeds what the "
                             f"tilt limit allows, g tan(max_tilt) = {GRAVITY * math.tan(self.max_tilt):.2f} m/s^2")
        for attr in ("pos_xy", "pos_z", "att_rp", "att_yaw"):
            if not isinstance(getattr(self, attr), PIDGains):
                raise ValueError(f"{attr} must be a PIDGains instance")
        # Without thrust margin the altitude loop cannot hold, let alone climb.
        if self.max_rpm <= hover_rpm(self):
            raise ValueError(f"max_rpm must exceed the hover speed {hover_rpm(self):.0f} rpm, got {self.max_rpm!r}")


def hover_rpm(params: QuadrotorParams) -> float:
    """Rotor speed at which four rotors carry the weight [rpm].

    Parameters
    ----------
    params : QuadrotorParams
        Vehicle parameters.

    Returns
    -------
    float
        ``sqrt(m g / (4 kf))``.
    """
    return math.sqrt(params.mass * GRAVITY / (4.0 * params.kf))


PROFILES: dict[str, QuadrotorParams] = {
    # Tight tuning, fast motors: a 1 m step in x settles (5 %) in about 1.9 s
    # without overshoot.  No xy integrator: with the velocity feed-forward
    # (and the drag feed-forward) ramps track without one; without it a ramp
    # lags (kd + c/m) v / kp (step_response.ramp_lag), and an integrator only
    # adds overshoot on steps.
    "crazyflie_agile": QuadrotorParams(
        name="crazyflie_agile",
        mass=0.027,
        motor_time_constant=0.02,
        drag_coefficient=0.01,
        pos_xy=PIDGains(kp=4.0, ki=0.0, kd=3.2, i_limit=0.0),
        pos_z=PIDGains(kp=6.0, ki=2.0, kd=4.0, i_limit=3.0),
        att_rp=PIDGains(kp=400.0, ki=0.0, kd=32.0, i_limit=0.0),
        att_yaw=PIDGains(kp=100.0, ki=0.0, kd=16.0, i_limit=0.0),
        max_tilt=0.5,
        smoother=PX4_MANUAL_LIMITS,  # under g tan(0.5) = 5.36 m/s^2
    ),
    # 20 % payload on the same motors, slower motor response and soft but
    # damped position gains: the same step settles in about 3.5 s rather than
    # 1.9 s. (An under-damped tuning made the closed loop, whose planner
    # assumes an integrator, keep a limit cycle going.)
    "crazyflie_sluggish": QuadrotorParams(
        name="crazyflie_sluggish",
        mass=0.027 * 1.2,
        ixx=1.4e-5 * 1.2,
        iyy=1.4e-5 * 1.2,
        izz=2.17e-5 * 1.2,
        motor_time_constant=0.06,
        drag_coefficient=0.02,
        pos_xy=PIDGains(kp=1.0, ki=0.0, kd=1.1, i_limit=0.0),
        pos_z=PIDGains(kp=4.0, ki=1.5, kd=3.0, i_limit=3.0),
        att_rp=PIDGains(kp=150.0, ki=0.0, kd=18.0, i_limit=0.0),
        att_yaw=PIDGains(kp=50.0, ki=0.0, kd=10.0, i_limit=0.0),
        max_tilt=0.35,
        smoother=PX4_AUTO_LIMITS,  # under g tan(0.35) = 3.58 m/s^2
    ),
}


def get_profile(name: str) -> QuadrotorParams:
    """Return a shipped profile by name.

    Parameters
    ----------
    name : str
        One of the keys of :data:`PROFILES`.

    Returns
    -------
    QuadrotorParams
        The (immutable) profile.

    Raises
    ------
    ValueError
        If ``name`` is unknown; the message lists the known names.
    """
    try:
        return PROFILES[name]
    except (KeyError, TypeError):
        known = ", ".join(sorted(PROFILES))
        raise ValueError(f"unknown profile {name!r}; known profiles: {known}") from None
