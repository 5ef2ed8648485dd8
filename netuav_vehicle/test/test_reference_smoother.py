"""The jerk-limited trajectory smoother against closed forms of the time-optimal S-curve.

A velocity step dv from rest with jerk limit j and acceleration limit A:
below dv = A^2 / j the acceleration peaks at sqrt(dv j) < A and the step takes
2 sqrt(dv / j); above, it plateaus at A and takes dv / A + A / j. The
velocity is point-symmetric about the half-way time, so once arrived the
position is dv (t - T / 2): a lag dv T / 2 behind the instantaneous step.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from netuav_vehicle.profiles import GRAVITY, PROFILES, get_profile
from netuav_vehicle.reference_smoother import (
    AxisState,
    JerkLimitedAxis,
    SmootherLimits,
    TrajectorySmoother,
    velocity_step_profile,
)

A, J = 5.0, 8.0  # PX4's manual-mode defaults: the switch between the regimes is at A^2 / j = 3.125 m/s
LIMITS = SmootherLimits(max_acceleration=A, max_jerk=J)
SMALL, LARGE = 0.5, 6.0  # m/s: below and above A^2 / j
DT = 1e-3


def _duration(dv: float) -> float:
    return 2.0 * math.sqrt(dv / J) if dv <= A * A / J else dv / A + A / J


def _run(axis: JerkLimitedAxis, commands: list[tuple[float, float]], dt: float = DT) -> np.ndarray:
    """(time, position, velocity, acceleration) after every step of ``dt``; ``commands``: (velocity, seconds)."""
    rows = []
    t = 0.0
    for command, seconds in commands:
        for _ in range(int(round(seconds / dt))):
            s = axis.step(command, dt)
            t += dt
            rows.append((t, s.position, s.velocity, s.acceleration))
    return np.array(rows)


def _assert_within_limits(rows: np.ndarray, dt: float = DT) -> None:
    acc = rows[:, 3]
    assert np.abs(acc).max() <= A + 1e-9
    assert np.abs(np.diff(acc) / dt).max() <= J * (1 + 1e-9)


@pytest.mark.parametrize("dv", [SMALL, LARGE, -SMALL, -LARGE])
def test_a_step_from_rest_arrives_at_the_closed_form_time(dv: float) -> None:
    duration = _duration(abs(dv))
    assert velocity_step_profile(dv, LIMITS) == pytest.approx((duration, abs(dv) * duration / 2.0), rel=1e-12)
    early = JerkLimitedAxis(LIMITS).step(dv, duration - 0.01)
    assert abs(early.velocity) < abs(dv) and early.acceleration != 0.0  # not there yet
    s = JerkLimitedAxis(LIMITS).step(dv, duration)
    assert s.velocity == pytest.approx(dv, abs=1e-12) and s.acceleration == pytest.approx(0.0, abs=1e-12)
    # The position lags the instantaneous step by dv T / 2.
    assert s.position == pytest.approx(dv * duration / 2.0, abs=1e-12)


@pytest.mark.parametrize("dv", [SMALL, LARGE])
def test_a_step_never_exceeds_the_limits_and_lags_by_half_its_duration(dv: float) -> None:
    rows = _run(JerkLimitedAxis(LIMITS), [(dv, 3.0)])
    _assert_within_limits(rows)
    peak = np.abs(rows[:, 3]).max()
    assert peak == pytest.approx(min(A, math.sqrt(dv * J)), rel=1e-3)  # the regime's peak is reached
    t, position, velocity, acceleration = rows[-1]
    assert (velocity, acceleration) == (dv, 0.0)
    assert position == pytest.approx(dv * t - dv * _duration(dv) / 2.0, abs=1e-9)


def test_the_state_does_not_depend_on_the_step_size() -> None:
    """0.1 s and 1 ms steps under the same commands (changing every 0.1 s) land on the same state at 1 s."""
    commands = [0.5, 0.5, -0.3, 2.0, 6.0, 6.0, -1.0, -1.0, 0.0, 4.0]
    coarse, fine = JerkLimitedAxis(LIMITS, 1.5), JerkLimitedAxis(LIMITS, 1.5)
    for c in commands:
        coarse.step(c, 0.1)
        for _ in range(100):
            fine.step(c, 1e-3)
    for field in ("position", "velocity", "acceleration"):
        assert getattr(coarse.state, field) == pytest.approx(getattr(fine.state, field), abs=1e-9)
    assert coarse.state.acceleration != 0.0  # mid-profile: the comparison is not of two rests


def test_a_held_command_is_held_exactly() -> None:
    axis = JerkLimitedAxis(LIMITS, position=2.0)
    assert axis.step(0.0, 0.1) == AxisState(2.0, 0.0, 0.0)  # at rest, no command: nothing moves
    axis.step(SMALL, 1.0)  # arrived (0.5 s)
    for _ in range(50):
        before = axis.state.position
        s = axis.step(SMALL, 0.1)
        assert (s.velocity, s.acceleration) == (SMALL, 0.0)
        assert s.position == pytest.approx(before + SMALL * 0.1, abs=1e-15)


@pytest.mark.parametrize("reverse_after", [0.2, 3.0])  # mid-acceleration, and from a cruise at 6 m/s
def test_a_reversal_from_a_moving_state_is_still_limited(reverse_after: float) -> None:
    rows = _run(JerkLimitedAxis(LIMITS), [(LARGE, reverse_after), (-LARGE, 5.0)])
    _assert_within_limits(rows)
    assert (rows[-1, 2], rows[-1, 3]) == (-LARGE, 0.0)
    if reverse_after == 3.0:  # from a cruise: a step of 2 * LARGE from zero acceleration
        arrived = rows[np.argmax(rows[:, 2] == -LARGE), 0] - reverse_after
        assert arrived == pytest.approx(_duration(2 * LARGE), abs=2 * DT)


def test_the_axes_are_shaped_independently() -> None:
    smoother = TrajectorySmoother(LIMITS, 1.0, -2.0)
    x, y = smoother.step(SMALL, 0.0, 1.0)
    assert (y.position, y.velocity, y.acceleration) == (-2.0, 0.0, 0.0)
    assert x.velocity == SMALL and smoother.position == (x.position, -2.0)


@pytest.mark.parametrize("bad", [{"max_acceleration": 0.0}, {"max_jerk": -1.0}, {"max_acceleration": math.nan},
                                 {"max_jerk": math.inf}, {"max_acceleration": True}])
def test_limits_are_validated(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError, match=next(iter(bad))):
        SmootherLimits(**{"max_acceleration": A, "max_jerk": J, **bad})


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_profiles_accelerate_no_harder_than_their_tilt_allows(name: str) -> None:
    params = get_profile(name)
    tilt_limit = GRAVITY * math.tan(params.max_tilt)
    assert params.smoother.max_acceleration < tilt_limit
    with pytest.raises(ValueError, match="tilt limit"):
        dataclasses.replace(params, smoother=SmootherLimits(tilt_limit * 1.01, params.smoother.max_jerk))
    with pytest.raises(ValueError, match="SmootherLimits"):
        dataclasses.replace(params, smoother=(1.0, 1.0))
