"""Tests of delay compensation (eq. 4, eq. 11) and training-pair collection."""

import numpy as np
import pytest

from netuav_ground.compensation import (
    InputHistory,
    TrainingPairCollector,
    delay_steps,
    linear_compensation,
)
from netuav_ground.features import SCALER_WARMUP_PAIRS
from netuav_ground.lssvr import LSSVR
from netuav_ground.parameters import default_state_estimator
from netuav_ground.planning_model import PlanningModel

MODEL = PlanningModel(v=0.05, control_period=0.1)


@pytest.mark.parametrize(
    "delay, steps",
    [
        (0.0, 0),
        (0.04, 0),
        (0.05, 1),
        (0.1, 1),
        (0.14, 1),
        (0.15, 2),
        (0.25, 3),
        (0.35, 4),
        (1.0, 10),
        (2.45, 25),
        (2.5, 25),
        (2.55, 26),
    ],
)
def test_delay_steps_rounds_half_up(delay, steps):
    assert delay_steps(delay, 0.1) == steps


@pytest.mark.parametrize("delay", [-0.1, float("nan"), float("inf")])
def test_delay_steps_rejects_bad_delay(delay):
    with pytest.raises(ValueError, match="delay_s"):
        delay_steps(delay, 0.1)


def test_delay_steps_rejects_bad_period():
    with pytest.raises(ValueError, match="control_period"):
        delay_steps(0.1, 0.0)


@pytest.mark.parametrize("delay, n", [(0.04, 0), (0.05, 1), (0.15, 2), (2.5, 25), (0.7, 7)])
def test_linear_compensation_closed_form(delay, n):
    rng = np.random.default_rng(3)
    hist = rng.uniform(-1, 1, (40, 2))
    # With A = I the sum is v times the sum of the newest n inputs.
    expected = 0.05 * sum((hist[j] for j in range(n)), np.zeros(2))
    np.testing.assert_allclose(linear_compensation(hist, delay, MODEL), expected, atol=1e-15)


def test_linear_compensation_multi_uav_and_short_history():
    rng = np.random.default_rng(4)
    hist = rng.uniform(-1, 1, (5, 3, 2))
    # 2.5 s needs 25 steps; only 5 exist, so all 5 are used.
    expected = 0.05 * hist.sum(axis=0)
    out = linear_compensation(hist, 2.5, MODEL)
    assert out.shape == (3, 2)
    np.testing.assert_allclose(out, expected, atol=1e-15)


def test_linear_compensation_validates():
    with pytest.raises(ValueError, match="input_history"):
        linear_compensation(np.zeros((4, 3)), 0.2, MODEL)
    bad = np.zeros((4, 2))
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        linear_compensation(bad, 0.2, MODEL)


def test_input_history_newest_first_and_wraps():
    h = InputHistory(n_uav=2, length=3)
    assert h.as_array().shape == (0, 2, 2)
    pushed = [np.full((2, 2), float(i)) for i in range(5)]
    for i, u in enumerate(pushed):
        h.push(u)
        arr = h.as_array()
        expected = [pushed[j] for j in range(i, max(-1, i - 3), -1)]
        np.testing.assert_array_equal(arr, np.array(expected))
    assert len(h) == 3
    arr = h.as_array()
    arr[0] = 99.0  # a copy: must not alter the buffer
    assert h.as_array()[0, 0, 0] == 4.0


def test_input_history_validates():
    h = InputHistory(1, 4)
    with pytest.raises(ValueError, match="shape"):
        h.push(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="finite"):
        h.push(np.array([[np.inf, 0.0]]))
    with pytest.raises(ValueError, match="length"):
        InputHistory(1, 0)


def test_estimator_none_and_linear():
    y, g = np.array([1.0, 2.0]), np.array([0.1, -0.3])
    assert np.array_equal(default_state_estimator("none", MODEL).estimate(y, g), y)
    np.testing.assert_allclose(default_state_estimator("linear", MODEL).estimate(y, g), [1.1, 1.7])


def test_estimator_unknown_mode():
    with pytest.raises(ValueError, match="none.*linear.*batch.*online.*oracle"):
        default_state_estimator("kalman", MODEL)


def test_estimator_rejects_nan():
    est = default_state_estimator("linear", MODEL)
    with pytest.raises(ValueError, match="finite"):
        est.estimate(np.array([np.nan, 0.0]), np.zeros(2))
    with pytest.raises(ValueError, match="shape"):
        est.add_training_pair(np.zeros(3), np.zeros(2), np.zeros(2))


def _residual(y, g):
    """Synthetic unmodelled effect of the delay, depending on (y, gamma)."""
    return np.array([0.3 * np.sin(y[0]) + 0.5 * g[1], -0.2 * np.cos(y[1]) + 0.4 * g[0]])


def _episode(rng, n=150):
    ys = rng.uniform(-2, 2, (n, 2))
    gs = rng.uniform(-0.5, 0.5, (n, 2))
    xs = np.array([y + g + _residual(y, g) for y, g in zip(ys, gs, strict=True)])
    return ys, gs, xs


def _mean_error(est, data):
    ys, gs, xs = data
    return np.mean(
        [np.linalg.norm(est.estimate(y, g) - x) for y, g, x in zip(ys, gs, xs, strict=True)]
    )


@pytest.mark.parametrize("mode, every_pair", [("batch", False), ("online", False), ("online", True)])
def test_learning_modes_reduce_error_vs_linear(mode, every_pair):
    rng = np.random.default_rng(5)
    online = {"budget": 120, "train_every_step": every_pair} if mode == "online" else {}
    est = default_state_estimator(mode, MODEL, c=100.0, length_scale=1.0, **online)
    lin = default_state_estimator("linear", MODEL)
    test_data = _episode(rng, 100)
    before = _mean_error(est, test_data)
    assert before == pytest.approx(_mean_error(lin, test_data))  # learned term is 0 untrained
    for _ in range(2):
        for y, g, x in zip(*_episode(rng), strict=True):
            est.add_training_pair(y, g, x)
            est.train_pending()
        est.end_episode()
    assert est.sample_count == (300 if mode == "batch" else 120)
    assert est.pairs_seen == 300
    assert est.last_update_time_s > 0.0
    assert _mean_error(est, test_data) < 0.2 * _mean_error(lin, test_data)


def test_online_every_step_and_checkpoint(tmp_path):
    rng = np.random.default_rng(6)
    est = default_state_estimator("online", MODEL, budget=30, train_every_step=True)
    for i, (y, g, x) in enumerate(zip(*_episode(rng, 50), strict=True)):
        est.add_training_pair(y, g, x)
        assert est.sample_count == min(i, 30)  # queued, learned at the next train_pending
        assert est.train_pending() == 1
        assert est.sample_count == min(i + 1, 30)
    assert est.episode_job() is None  # nothing left for an episode update
    path = tmp_path / "est.npz"
    np.savez(path, **est.get_state())
    restored = default_state_estimator("online", MODEL, budget=30, train_every_step=True)
    with np.load(path) as data:
        restored.set_state(dict(data))
    y, g = np.array([0.3, -0.4]), np.array([0.1, 0.2])
    np.testing.assert_allclose(restored.estimate(y, g), est.estimate(y, g), atol=1e-10)
    assert restored.sample_count == 30


def test_batch_checkpoint_roundtrip(tmp_path):
    rng = np.random.default_rng(7)
    est = default_state_estimator("batch", MODEL)
    for y, g, x in zip(*_episode(rng, 40), strict=True):
        est.add_training_pair(y, g, x)
    est.end_episode()
    est.add_training_pair(np.zeros(2), np.zeros(2), np.ones(2))  # pending, untrained
    path = tmp_path / "b.npz"
    np.savez(path, **est.get_state())
    restored = default_state_estimator("batch", MODEL)
    with np.load(path) as data:
        restored.set_state(dict(data))
    assert restored.sample_count == 40
    y, g = np.array([0.5, 0.5]), np.zeros(2)
    np.testing.assert_allclose(restored.estimate(y, g), est.estimate(y, g), atol=1e-12)


def test_train_every_step_and_budget_are_the_online_methods_own():
    assert default_state_estimator("online", MODEL).train_every_step  # the paper's online learning is the default
    assert not default_state_estimator("online", MODEL, train_every_step=False).train_every_step
    # batch does not take them (online's own: ignored, as any other shipped method's keys)
    batch = default_state_estimator("batch", MODEL, train_every_step=True, budget=10)
    assert not batch.train_every_step and batch.method.config.budget == 0


def test_collector_matches_within_tolerance_and_removes():
    col = TrainingPairCollector(tolerance_s=0.02, max_age_s=100.0)
    for k in range(10):
        col.record(0.1 * k, np.array([k, 0.0]), np.array([0.0, k]), np.full(4, float(k)))
    out = col.match(0.31, np.array([7.0, 7.0]))
    assert len(out) == 1
    y, g, extra, x = out[0]
    np.testing.assert_array_equal(extra, [3.0] * 4)
    np.testing.assert_array_equal(y, [3.0, 0.0])
    np.testing.assert_array_equal(g, [0.0, 3.0])
    np.testing.assert_array_equal(x, [7.0, 7.0])
    assert len(col) == 9
    assert col.match(0.31, np.zeros(2)) == []  # removed on first match
    assert col.match(0.55, np.zeros(2)) == []  # nothing within 0.02 s


def test_collector_memory_is_bounded_by_age():
    col = TrainingPairCollector(tolerance_s=0.01, max_age_s=1.0)
    for k in range(1000):
        col.record(0.1 * k, np.zeros(2), np.zeros(2))
        # 1 s of records at 10 Hz, plus the boundary record
        assert len(col) <= 11
    # an old stamp no longer matches: its record was discarded
    assert col.match(5.0, np.zeros(2)) == []
    assert len(col.match(99.5, np.zeros(2))) == 1


def test_collector_hard_cap_and_validation():
    col = TrainingPairCollector(tolerance_s=0.0, max_age_s=1e9, max_records=5)
    for k in range(20):
        col.record(float(k), np.zeros(2), np.zeros(2))
    assert len(col) == 5
    with pytest.raises(ValueError, match="tolerance_s"):
        TrainingPairCollector(-1.0)
    with pytest.raises(ValueError, match="finite"):
        col.record(1.0, np.array([np.nan, 0.0]), np.zeros(2))


def test_episode_job_leaves_the_live_learner():
    """The job's learner equals end_episode's; the estimator serves the old one until installed."""
    rng = np.random.default_rng(3)
    pairs = [(rng.normal(size=2), rng.normal(size=2) * 0.1) for _ in range(60)]

    def truth(y, g):  # a smooth residual the learner can pick up
        return y + g + 0.2 * np.tanh(y)

    for mode in ("online", "batch"):
        online = {"budget": 40, "train_every_step": False} if mode == "online" else {}
        direct = default_state_estimator(mode, PlanningModel(), **online)
        threaded = default_state_estimator(mode, PlanningModel(), **online)
        for y, g in pairs:
            direct.add_training_pair(y, g, truth(y, g))
            threaded.add_training_pair(y, g, truth(y, g))
        direct.end_episode()
        job = threaded.episode_job()
        assert job is not None
        probe_y, probe_g = np.array([0.3, -0.2]), np.array([0.05, 0.0])
        before = threaded.estimate(probe_y, probe_g)
        learner, seconds = job()
        np.testing.assert_array_equal(threaded.estimate(probe_y, probe_g), before)  # not installed yet
        threaded.install_learner(learner, seconds)
        np.testing.assert_allclose(threaded.estimate(probe_y, probe_g), direct.estimate(probe_y, probe_g),
                                   rtol=1e-12, atol=1e-12)
        assert threaded.sample_count == direct.sample_count > 0 and threaded.last_update_time_s == seconds
    assert default_state_estimator("linear", PlanningModel()).episode_job() is None


def test_online_pair_by_pair_equals_batch_fit_below_budget():
    """Below the budget, learning pair by pair (eq. 9) gives the batch LS-SVR of the same pairs (eq. 6)."""
    rng = np.random.default_rng(11)
    ys, gs, xs = _episode(rng, 80)
    online = default_state_estimator("online", MODEL, c=10.0, length_scale=1.0, budget=200)
    for y, g, x in zip(ys, gs, xs, strict=True):
        online.add_training_pair(y, g, x)
        online.train_pending()
    batch = LSSVR(10.0, 1.0).fit(np.hstack([ys, gs]), xs - (ys + gs))
    probe = rng.uniform(-2, 2, (20, 4))
    for f in probe:
        expected = f[:2] + f[2:] + batch.predict(f[None, :])[0]
        np.testing.assert_allclose(online.estimate(f[:2], f[2:]), expected, atol=1e-8)


def test_extended_features_use_the_observed_velocity_and_input():
    """A residual that depends only on the observed velocity is learnt by the extended set, not the paper's."""
    rng = np.random.default_rng(12)
    n = 200
    ys, gs = rng.uniform(-2, 2, (n, 2)), rng.uniform(-0.5, 0.5, (n, 2))
    extras = rng.uniform(-1, 1, (n, 4))
    residual = 0.5 * extras[:, :2]  # lag proportional to the velocity
    xs = ys + gs + residual
    errors = {}
    for features in ("paper", "extended"):
        est = default_state_estimator("batch", MODEL, c=100.0, length_scale=1.0, features=features)
        for y, g, x, e in zip(ys[:150], gs[:150], xs[:150], extras[:150], strict=True):
            est.add_training_pair(y, g, x, e)
        est.end_episode()
        errors[features] = np.mean([np.linalg.norm(est.estimate(y, g, e) - x)
                                    for y, g, x, e in zip(ys[150:], gs[150:], xs[150:], extras[150:], strict=True)])
    linear = np.mean(np.linalg.norm(residual[150:], axis=1))
    assert errors["extended"] < 0.3 * linear
    assert errors["paper"] > 0.7 * linear  # the paper's features cannot see the velocity


def test_standardized_batch_equals_a_fit_on_standardized_data():
    rng = np.random.default_rng(13)
    ys, gs, xs = _episode(rng, 60)
    ys = ys * 5.0  # features of very different scales
    xs = ys + gs + np.array([_residual(y / 5.0, g) for y, g in zip(ys, gs, strict=True)])
    est = default_state_estimator("batch", MODEL, c=10.0, length_scale=1.0, standardize=True)
    for y, g, x in zip(ys, gs, xs, strict=True):
        est.add_training_pair(y, g, x)
    est.end_episode()
    feats = np.hstack([ys, gs])
    mean, std = feats.mean(axis=0), feats.std(axis=0)
    reference = LSSVR(10.0, 1.0).fit((feats - mean) / std, xs - (ys + gs))
    probe = np.array([1.0, -2.0, 0.1, 0.2])
    expected = probe[:2] + probe[2:] + reference.predict(((probe - mean) / std)[None, :])[0]
    np.testing.assert_allclose(est.estimate(probe[:2], probe[2:]), expected, atol=1e-10)


def test_standardized_online_learner(tmp_path):
    """Standardized online waits for its scale then learns and checkpoints."""
    rng = np.random.default_rng(14)
    ys, gs, xs = _episode(rng, 150)
    est = default_state_estimator("online", MODEL, budget=120, standardize=True)
    for i, (y, g, x) in enumerate(zip(ys, gs, xs, strict=True)):
        est.add_training_pair(y, g, x)
        est.train_pending()
        if i + 1 < SCALER_WARMUP_PAIRS:
            assert est.sample_count == 0  # held back until the scale is fixed
    assert est.sample_count == 120
    path = tmp_path / "s.npz"
    np.savez(path, **est.get_state())
    restored = default_state_estimator("online", MODEL, budget=120, standardize=True)
    with np.load(path) as data:
        restored.set_state(dict(data))
    probe_y, probe_g = np.array([0.4, 0.1]), np.array([0.0, -0.2])
    np.testing.assert_allclose(restored.estimate(probe_y, probe_g), est.estimate(probe_y, probe_g), atol=1e-9)
    assert np.linalg.norm(est.estimate(probe_y, probe_g) - (probe_y + probe_g)) > 1e-3  # it learnt something
