"""Input classification and NaN guards of GroundStationCore (the message check: test_observations.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netuav_ground.ground_core import GroundStationCore
from netuav_ground.mpc import MPCConfig
from netuav_ground.observations import ObservationOutcome
from netuav_ground.parameters import default_ground_config


def _core(mode: str = "linear") -> GroundStationCore:
    return GroundStationCore(default_ground_config(mpc=MPCConfig(n_uav=2, horizon=10, control_horizon=10),
                                          compensation=mode))


def test_offer_observation_classifies_duplicates_and_reordering():
    core = _core()
    assert core.offer_observation(0, 10.0, np.array([0.1, 0.2])) is ObservationOutcome.ACCEPTED
    assert core.offer_observation(0, 10.0, np.array([0.1, 0.2])) is ObservationOutcome.DUPLICATE
    assert core.offer_observation(0, 9.5, np.array([0.0, 0.0])) is ObservationOutcome.REORDERED
    assert core.offer_observation(0, 10.1, np.array([0.2, 0.2])) is ObservationOutcome.ACCEPTED
    assert core.offer_observation(0, 11.0, np.array([math.nan, 0.0])) is ObservationOutcome.MALFORMED
    assert core.offer_observation(5, 11.0, np.array([0.0, 0.0])) is ObservationOutcome.MALFORMED
    assert core.offer_observation(0, math.inf, np.array([0.0, 0.0])) is ObservationOutcome.MALFORMED
    assert core.offer_observation(0, 11.0, np.zeros(3)) is ObservationOutcome.MALFORMED
    assert (core.duplicates, core.reordered, core.rejected) == (1, 1, 4)
    assert core.on_observation(1, 10.0, np.array([0.0, 0.0])) is True
    assert core.on_observation(1, 10.0, np.array([0.0, 0.0])) is False
    step = core.step(10.2)
    assert step is not None and np.isfinite(step.plans).all()
    np.testing.assert_allclose(step.observations[0], [0.2, 0.2])  # the newest, not the reordered one


class _NanLearner:
    n_samples = 1

    def predict(self, x):
        return np.full((len(x), 2), np.nan)


def test_nan_from_the_learner_never_reaches_the_mpc():
    core = _core("online")
    for est in core.estimators:
        est.method._learner = _NanLearner()
    core.on_observation(0, 0.0, np.array([0.0, 0.0]))
    core.on_observation(1, 0.0, np.array([1.0, 1.0]))
    step = core.step(0.1)
    assert np.isfinite(step.estimates).all() and np.isfinite(step.plans).all()
    assert core.estimator_fallbacks == 2 and core.nonfinite_replaced == 0


def test_nonfinite_plan_is_replaced(monkeypatch):
    """Nonfinite plan is replaced by zero and reported as fallback."""
    core = _core()
    core.on_observation(0, 0.0, np.array([0.0, 0.0]))
    core.on_observation(1, 0.0, np.array([1.0, 1.0]))
    monkeypatch.setattr(core.mpc, "solve", lambda *a: np.full((10, 2, 2), np.nan))
    step = core.step(0.1)
    assert step.status == "fallback" and np.all(step.plans == 0.0)
    step = core.step(0.2)  # the zero plan went into the input history, nothing non-finite kept
    assert np.isfinite(step.estimates).all()


def _stale_core() -> GroundStationCore:
    return GroundStationCore(default_ground_config(mpc=MPCConfig(n_uav=2, horizon=10, control_horizon=10),
                                          stale_timeout_s=1.0))


def _observe(core: GroundStationCore, q: int, t: float, delay: float = 0.05) -> None:
    core.on_observation(q, t - delay, np.array([0.0, 0.0]))


def _observe_both(core: GroundStationCore, t: float, delay: float = 0.05) -> None:
    for q in (0, 1):
        _observe(core, q, t, delay)


def _first_stale(steps: list, q: int) -> float:
    return next(s.time_s for s in steps if not s.active[q])


def _only_uav_2_reports(core: GroundStationCore, ks: range, step_from: int) -> list:
    """UAV 2 reports at 0.1 k for k in ``ks``; the station steps from ``step_from`` on."""
    steps = []
    for k in ks:
        _observe(core, 1, 0.1 * k)
        if k >= step_from:
            steps.append(core.step(0.1 * k))
    return steps


def _assert_only_uav_1_stale_from(steps: list, t: float) -> None:
    assert _first_stale(steps, 0) == pytest.approx(t)
    assert all(s.active[1] for s in steps)


def test_a_uav_that_stops_reporting_goes_stale_after_the_timeout():
    core = _stale_core()
    steps = []
    for k in range(30):
        t = 0.1 * k
        if k < 10:
            _observe_both(core, t)
        else:
            _observe(core, 1, t)  # UAV 1 stopped at t = 0.9 (stamp 0.85)
        steps.append(core.step(t))
    # Stale once its newest stamp (0.85 s) is more than 1.0 s old, i.e. from t = 1.9 s on.
    assert _first_stale(steps, 0) == pytest.approx(1.9)
    assert all(s.active[1] for s in steps)
    assert all(not s.active[0] and not s.plans[:, 0, :].any() for s in steps if s.time_s > 1.9)


def test_station_stall_is_not_uav_staleness():
    """A stall of the station itself does not make every uav stale."""
    core = _stale_core()
    for k in range(10):
        _observe_both(core, 0.1 * k)
        core.step(0.1 * k)
    # The station stalls from 0.9 s to 2.4 s and, as rclpy does, runs two
    # steps before the observations that queued meanwhile are taken ...
    for t in (2.4, 2.44):
        late = core.step(t)
        assert late.observation_age_s.min() > 1.0 and late.active.all(), t
    # ... which then arrive oldest first, with steps in between.
    _observe_both(core, 1.0)
    mid_drain = core.step(2.5)
    assert mid_drain.observation_age_s.min() > 1.5 and mid_drain.active.all()
    for k in range(11, 26):
        _observe_both(core, round(0.1 * k, 10))
    assert core.step(2.6).active.all()
    # Stamps caught up, the discount is gone: UAV 2 reports on, UAV 1 does not,
    # and is stale once its newest stamp (2.45 s) is over 1 s old.
    _assert_only_uav_1_stale_from(_only_uav_2_reports(core, range(27, 40), 27), 3.5)


def test_dead_uav_detected_after_stall():
    """A uav that died before a stall is detected that much later."""
    core = _stale_core()
    for k in range(10):
        if k <= 5:
            _observe(core, 0, 0.1 * k)  # UAV 1's last stamp: 0.45 s
        _observe(core, 1, 0.1 * k)
        core.step(0.1 * k)
    # Without a stall it would be stale from 1.5 s on; the station stalls from
    # 0.9 s to 2.4 s (1.4 s late), UAV 2's queued states arrive, UAV 1's never.
    steps = [core.step(2.4), *_only_uav_2_reports(core, range(10, 30), 25)]
    # Stale once 0.45 s + 1.4 s + 1.0 s has passed: from 2.9 s on.
    _assert_only_uav_1_stale_from(steps, 2.9)


def test_old_observations_are_stale():
    """Observations that keep arriving but are too old are stale."""
    core = _stale_core()
    for k in range(20):
        t = 0.1 * k
        _observe_both(core, t, delay=1.5)
        step = core.step(t)
    assert not step.active.any()
