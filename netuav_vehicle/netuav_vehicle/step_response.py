"""Measured tracking performance of a vehicle profile (pybullet, no network).

:func:`step_response` flies a 1 m position-setpoint step along x and reports
rise time (10-90 %), overshoot and 5 % settling time; :func:`ramp_lag` flies
a setpoint moving at constant speed along x, moved at every physics step, and
reports the steady along-track lag.  Both use the vehicle's own cascaded
controller (:mod:`netuav_vehicle.controllers`) in still air.
:func:`planned_input_response` hands a whole vehicle
(:class:`~netuav_vehicle.vehicle_core.VehicleCore`, with its tracking) a
planned input step or ramp, as the ground station would, and reports how far
its trajectory reference departs from the planning model and its position
from the reference.

Print both profiles' figures::

    python3 -m netuav_vehicle.step_response
"""

from __future__ import annotations

import math

import numpy as np

from netuav_vehicle.profiles import PROFILES, QuadrotorParams
from netuav_vehicle.quadrotor import QuadrotorWorld
from netuav_vehicle.vehicle_core import VehicleCore

__all__ = ["step_response", "ramp_lag", "planned_input_response", "PLANNED_INPUTS"]

#: The planned inputs of :func:`planned_input_response`: u_x over 6 s at 10 Hz, then 0 for 4 s.
#: ``step``: u_x = 1 (0.5 m/s with v = 0.05); ``ramp``: u_x rising from 0 to 1 over 3 s, then held.
PLANNED_INPUTS = {"step": lambda k: 1.0, "ramp": lambda k: min(1.0, k / 30.0)}

ALTITUDE_M = 1.0
SETTLING_BAND = 0.05


def _check(name: str, value: float, low: float) -> float:
    f = float(value)
    if not math.isfinite(f) or f <= low:
        raise ValueError(f"{name} must be a finite number > {low:g}, got {value!r}")
    return f


def step_response(params: QuadrotorParams, step_m: float = 1.0, duration_s: float = 10.0,
                  physics_hz: int = 240) -> dict[str, float]:
    """Response of the x position to a setpoint step of ``step_m`` at t = 0 from hover.

    Returns
    -------
    dict
        ``rise_time_s`` (10 % to 90 % of the step), ``overshoot_m`` (largest
        excursion past the target, 0 if none), ``settling_time_s`` (from
        which on the error stays within 5 % of the step; ``inf`` if it does
        not within ``duration_s``), ``final_error_m`` (target minus x at the
        end).  Times are physics-step resolution.
    """
    step = _check("step_m", step_m, 0.0)
    duration = _check("duration_s", duration_s, 0.0)
    with QuadrotorWorld(physics_hz=physics_hz) as world:
        quad = world.add_vehicle(params, (0.0, 0.0, ALTITUDE_M))
        quad.set_position_setpoint(step, 0.0, ALTITUDE_M)
        n = int(round(duration * physics_hz))
        x = np.empty(n + 1)
        x[0] = 0.0
        for k in range(1, n + 1):
            world.step(1)
            x[k] = quad.state().position[0]
    t = np.arange(n + 1) / physics_hz
    frac = x / step
    above10, above90 = np.flatnonzero(frac >= 0.1), np.flatnonzero(frac >= 0.9)
    rise = float(t[above90[0]] - t[above10[0]]) if above90.size else math.inf
    outside = np.flatnonzero(np.abs(x - step) > SETTLING_BAND * step)
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == n:
        settling = math.inf
    else:
        settling = float(t[outside[-1] + 1])
    return {"rise_time_s": rise, "overshoot_m": max(0.0, float(x.max() - step)),
            "settling_time_s": settling, "final_error_m": float(step - x[-1])}


def ramp_lag(params: QuadrotorParams, speed_m_s: float = 0.5, velocity_feedforward: bool = False,
             duration_s: float = 20.0, physics_hz: int = 240) -> float:
    """Steady along-track lag [m] behind a setpoint moving along x at ``speed_m_s``.

    The setpoint ``x_s(t) = speed * t`` starts at the hovering vehicle and is
    moved at every physics step; with ``velocity_feedforward`` the controller
    also gets its velocity.  The lag is the mean of ``x_s - x`` over the last
    quarter of ``duration_s`` (long enough for the start transient to decay).
    """
    speed = _check("speed_m_s", speed_m_s, 0.0)
    duration = _check("duration_s", duration_s, 0.0)
    ff = speed if velocity_feedforward else 0.0
    n = int(round(duration * physics_hz))
    tail = n - n // 4
    lags = []
    with QuadrotorWorld(physics_hz=physics_hz) as world:
        quad = world.add_vehicle(params, (0.0, 0.0, ALTITUDE_M))
        dt = world.dt
        for k in range(n):
            quad.set_position_setpoint(speed * k * dt, 0.0, ALTITUDE_M, ff, 0.0, 0.0)
            world.step(1)
            if k >= tail:
                lags.append(speed * (k + 1) * dt - quad.state().position[0])  # at the new time
    return float(np.mean(lags))


def planned_input_response(params: QuadrotorParams, kind: str = "step", tracking: str = "smoothed",
                           v: float = 0.05, period_s: float = 0.1) -> dict[str, float]:
    """One vehicle's response to a planned input ``kind`` (:data:`PLANNED_INPUTS`) sent at t = 0 as one sequence.

    Returns
    -------
    dict
        ``reference_lag_m``: largest distance of the trajectory reference x*
        from the planning model's s(k) = s(0) + v sum u (what the planner
        does not know); ``position_error_m``: largest distance of the
        position from x*; ``final_offset_m``: |p - s| at the end, at rest.
    """
    plan = PLANNED_INPUTS[kind]
    moving, total = 60, 100
    inputs = np.array([[plan(k) if k < moving else 0.0, 0.0] for k in range(total)])
    with QuadrotorWorld() as world:
        core = VehicleCore(1, world.add_vehicle(params, (0.0, 0.0, ALTITUDE_M)), period_s, v, ALTITUDE_M,
                           tracking=tracking)
        core.receive_sequence(0.0, inputs)
        substeps = int(round(world.physics_hz * period_s))
        model_x, ref_lag, pos_err = 0.0, 0.0, 0.0
        for k in range(total):
            report = core.control_tick(k * period_s)
            model_x += v * report.input[0]
            world.step(substeps)
            m = core.measure((k + 1) * period_s)
            ref_lag = max(ref_lag, abs(model_x - float(m.setpoint[0])))
            pos_err = max(pos_err, float(np.hypot(*(m.position[:2] - m.setpoint[:2]))))
        final = float(np.hypot(m.position[0] - model_x, m.position[1]))
    return {"reference_lag_m": ref_lag, "position_error_m": pos_err, "final_offset_m": final}


def main() -> None:
    """Print step response and ramp lag (0.5 m/s, with and without feed-forward) per profile."""
    for name, params in PROFILES.items():
        s = step_response(params)
        lag, lag_ff = ramp_lag(params, 0.5, False), ramp_lag(params, 0.5, True)
        print(f"{name}: rise {s['rise_time_s']:.3f} s, overshoot {s['overshoot_m']:.4f} m, "
              f"settling (5 %) {s['settling_time_s']:.3f} s; ramp 0.5 m/s lag {lag:.4f} m, "
              f"with velocity feed-forward {lag_ff:.4f} m")


if __name__ == "__main__":
    main()
