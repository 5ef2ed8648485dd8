"""A vehicle's trajectory smoother: planned velocities -> a jerk-limited trajectory reference.

The ground station plans increments ``v u(k)`` per control period (eqs. 2-3);
as a velocity command that is ``v u(k) / T``, and it may jump from one tick to
the next.  Real autopilots never hand such a command to their position
controller: PX4 shapes velocity setpoints into time-optimal jerk-limited
S-curves (its ``VelocitySmoothing``, the "jerk-limited type trajectory", with
the limits ``MPC_JERK_*`` and ``MPC_ACC_HOR*``), and the position controller
tracks the smoothed position, velocity and acceleration.  This module is that
shaping, per axis: from the current acceleration ``a`` and velocity ``v`` it
reaches the commanded velocity as fast as the jerk limit ``j`` and the
acceleration limit ``A`` allow, with zero acceleration on arrival:

* jerk ``+d j`` until the acceleration peaks at ``a_p`` (``|a_p| <= A``),
* zero jerk at ``a_p`` while needed (only when ``A`` binds),
* jerk ``-d j`` back to zero acceleration, exactly at the commanded velocity,

with ``a_p^2 = d j dv + a^2 / 2`` when ``A`` does not bind (``dv`` the velocity
still to go once ``a`` is brought back to 0, ``d`` its sign).  The profile is
re-planned from the reached state whenever the command changes, and every
step integrates it exactly (piecewise-constant jerk), so a step of any length
lands on the profile.  The planner does not know this shaping: it is the
part of the vehicles' response that eqs. 2-3 leave out.

Unlike PX4 the axes are shaped independently (PX4 synchronises x and y so that
they arrive together); the limits apply per axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from netuav_common.validation import positive_float

__all__ = ["SmootherLimits", "AxisState", "JerkLimitedAxis", "TrajectorySmoother", "velocity_step_profile"]

# Velocity and acceleration differences below these are "arrived" (floating point dust).
_V_EPS = 1e-12
_A_EPS = 1e-12


@dataclass(frozen=True)
class SmootherLimits:
    """Per-axis limits of the trajectory smoother.

    Parameters
    ----------
    max_acceleration : float
        ``A``, m/s^2, > 0.
    max_jerk : float
        ``j``, m/s^3, > 0.
    """

    max_acceleration: float
    max_jerk: float

    def __post_init__(self) -> None:
        positive_float(self.max_acceleration, "max_acceleration")
        positive_float(self.max_jerk, "max_jerk")


@dataclass
class AxisState:
    """Position [m], velocity [m/s] and acceleration [m/s^2] of one axis of the reference."""

    position: float = 0.0
    velocity: float = 0.0
    acceleration: float = 0.0


def _plan(a0: float, dv_total: float, j: float, a_max: float) -> list[tuple[float, float]]:
    """The time-optimal profile as ``(jerk, duration)`` segments, from acceleration ``a0`` to zero,
    changing the velocity by ``dv_total``."""
    # Velocity gained while bringing a0 back to zero at full jerk.
    dv_brake = a0 * abs(a0) / (2.0 * j)
    rest = dv_total - dv_brake
    if abs(rest) <= _V_EPS:  # only the braking ramp is left
        return [(-math.copysign(j, a0), abs(a0) / j)] if abs(a0) > _A_EPS else []
    d = 1.0 if rest > 0.0 else -1.0
    peak = math.sqrt(d * j * dv_total + 0.5 * a0 * a0)  # |a_p| with no acceleration plateau
    if peak <= a_max:
        return [(d * j, (peak - d * a0) / j), (-d * j, peak / j)]
    # Plateau at d * a_max: the velocity still to go once on it and off it again.
    up = (d * a_max - a0) / (d * j)
    dv_up = a0 * up + 0.5 * d * j * up * up
    dv_down = d * a_max * a_max / (2.0 * j)
    hold = (dv_total - dv_up - dv_down) / (d * a_max)
    return [(d * j, up), (0.0, max(hold, 0.0)), (-d * j, a_max / j)]


def _integrate(state: AxisState, segments: list[tuple[float, float]], dt: float) -> None:
    """Advance ``state`` by ``dt`` along ``segments`` (then zero jerk), exactly."""
    left = dt
    for jerk, duration in segments:
        if left <= 0.0:
            return
        tau = min(duration, left)
        a, v = state.acceleration, state.velocity
        state.position += v * tau + 0.5 * a * tau * tau + jerk * tau ** 3 / 6.0
        state.velocity = v + a * tau + 0.5 * jerk * tau * tau
        state.acceleration = a + jerk * tau
        left -= tau
    if left > 0.0:
        state.position += state.velocity * left + 0.5 * state.acceleration * left * left
        state.velocity += state.acceleration * left


class JerkLimitedAxis:
    """One axis of the smoother (see the module docstring).

    Parameters
    ----------
    limits : SmootherLimits
    position : float
        Start position, m (at rest).
    """

    def __init__(self, limits: SmootherLimits, position: float = 0.0) -> None:
        self.limits = limits
        self.state = AxisState(position=float(position))

    def step(self, velocity_command: float, dt: float) -> AxisState:
        """Shape towards ``velocity_command`` [m/s] for ``dt`` s; returns the new state (a copy)."""
        s = self.state
        j, a_max = self.limits.max_jerk, self.limits.max_acceleration
        segments = _plan(s.acceleration, float(velocity_command) - s.velocity, j, a_max)
        _integrate(s, segments, dt)
        # Arrived: snap the floating point dust so that a held command is held exactly.
        if abs(s.velocity - velocity_command) <= 1e-9 and abs(s.acceleration) <= 1e-9:
            s.velocity, s.acceleration = float(velocity_command), 0.0
        return AxisState(s.position, s.velocity, s.acceleration)


class TrajectorySmoother:
    """The x-y trajectory reference of one vehicle: two :class:`JerkLimitedAxis`.

    Parameters
    ----------
    limits : SmootherLimits
    x, y : float
        Start position, m (at rest).
    """

    def __init__(self, limits: SmootherLimits, x: float, y: float) -> None:
        self.axes = (JerkLimitedAxis(limits, x), JerkLimitedAxis(limits, y))

    def step(self, vx: float, vy: float, dt: float) -> tuple[AxisState, AxisState]:
        """Shape towards the velocity command ``(vx, vy)`` for ``dt`` s; the new x and y states."""
        return self.axes[0].step(vx, dt), self.axes[1].step(vy, dt)

    @property
    def position(self) -> tuple[float, float]:
        """Current reference position (x, y), m."""
        return self.axes[0].state.position, self.axes[1].state.position


def velocity_step_profile(dv: float, limits: SmootherLimits) -> tuple[float, float]:
    """Closed form for a velocity step ``dv`` from rest: (time to arrive, s; position lag behind the step, m).

    The lag is what the reference falls behind an instantaneous velocity
    step once it has arrived: ``dv * T / 2`` for the symmetric profile of
    duration ``T`` (its velocity is point-symmetric about the half-way point).
    """
    j, a_max = limits.max_jerk, limits.max_acceleration
    size = abs(dv)
    if size <= a_max * a_max / j:
        duration = 2.0 * math.sqrt(size / j)
    else:
        duration = size / a_max + a_max / j
    return duration, size * duration / 2.0
