"""The two baselines: the model predictor against a direct integration, the GP against a direct solve."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netuav_ground.baselines import GPResidual, ModelPredictor
from netuav_ground.compensation import StateEstimator, linear_compensation
from netuav_ground.estimators import EstimatorContext, Observation, TrainingPair
from netuav_ground.planning_model import PlanningModel

MODEL = PlanningModel(v=0.05, control_period=0.1)
NOW = 50.0


def _obs(age, inputs, times, applied=(0.0, 0.0), y=(1.0, -1.0)):
    inputs = np.asarray(inputs, dtype=float).reshape(-1, 2)
    return Observation(y=np.asarray(y, float), stamp_s=NOW - age, age_s=age, now_s=NOW,
                       gamma=linear_compensation(inputs, age, MODEL), extra=np.array([0.0, 0.0, *applied]),
                       inputs=inputs, input_times_s=np.asarray(times, float), control_period=0.1)


def _predictor(**params):
    return ModelPredictor(ModelPredictor.validate_parameters(params), EstimatorContext(model=MODEL))


def _integrate(obs, delay, use_applied):
    """Midpoint sum over 20000 slices of [stamp, now]: dx/dt = v u(t) / T, u the newest input in effect."""
    t = obs.stamp_s + (np.arange(20000) + 0.5) * obs.age_s / 20000
    total = np.zeros(2)
    for ti in t:
        acting = [j for j, tj in enumerate(obs.input_times_s) if tj + delay <= ti]
        u = obs.inputs[min(acting)] if acting else (obs.extra[2:] if use_applied else np.zeros(2))
        total += u
    return obs.y + MODEL.v / 0.1 * total * obs.age_s / 20000


@pytest.mark.parametrize("delay,use_applied", [(0.0, True), (0.13, True), (0.13, False)])
def test_model_predictor_integrates_the_sent_inputs_over_the_exact_age(delay, use_applied):
    rng = np.random.default_rng(4)
    inputs = rng.uniform(-1, 1, (6, 2))
    times = NOW - 0.1 * np.arange(1, 7)  # newest first: u(k-1) sent one period ago
    obs = _obs(0.47, inputs, times, applied=(0.3, -0.6))
    got = _predictor(uplink_delay=delay, use_applied_input=use_applied).estimate(obs)
    # The sum errs by at most a slice (2.4e-5 s) per input change: under 1e-4 m here.
    np.testing.assert_allclose(got, _integrate(obs, delay, use_applied), atol=1e-4)


def test_model_predictor_closed_form_and_equal_to_eq4_at_whole_periods():
    # Constant input u over the whole age: y + v u age / T.
    u = np.array([0.4, -0.8])
    obs = _obs(0.25, np.tile(u, (5, 1)), NOW - 0.1 * np.arange(1, 6))
    np.testing.assert_allclose(_predictor().estimate(obs), obs.y + 0.05 * u * 2.5)
    # History shorter than the age: the uncovered part uses the vehicle's applied input.
    obs = _obs(0.3, [[1.0, 0.0]], [NOW - 0.1], applied=(0.0, 1.0))
    np.testing.assert_allclose(_predictor().estimate(obs), obs.y + 0.05 * np.array([1.0, 2.0]))
    # Whole periods, no uplink delay: eq. 4.
    inputs = np.random.default_rng(1).uniform(-1, 1, (8, 2))
    obs = _obs(0.5, inputs, NOW - 0.1 * np.arange(1, 9))
    np.testing.assert_allclose(_predictor().estimate(obs), obs.y + obs.gamma, atol=1e-12)


@pytest.mark.parametrize("params,named", [({"uplink_delay": -0.1}, "estimator.uplink_delay"),
                                          ({"use_applied_input": 1}, "estimator.use_applied_input"),
                                          ({"budget": 0}, "estimator.")])
def test_model_predictor_parameters_are_checked(params, named):
    with pytest.raises(ValueError, match=named):
        ModelPredictor.validate_parameters(params)


def _gp(**params):
    return GPResidual(GPResidual.validate_parameters(params), EstimatorContext(model=MODEL))


def _direct_gp_mean(xs, zs, x, ell, sf2, sn2):
    """The GP posterior mean by an explicit kernel and a dense solve (no Cholesky, no vectorised kernel)."""
    n = len(xs)
    k = [[sf2 * math.exp(-sum((a - b) ** 2 for a, b in zip(xs[i], xs[j], strict=True)) / (2 * ell * ell))
          + (sn2 if i == j else 0.0) for j in range(n)] for i in range(n)]
    ks = [sf2 * math.exp(-sum((a - b) ** 2 for a, b in zip(x, xs[i], strict=True)) / (2 * ell * ell))
          for i in range(n)]
    return np.array(ks) @ np.linalg.solve(np.array(k), np.array(zs))


def test_gp_residual_is_the_posterior_mean_of_the_newest_budget_pairs():
    rng = np.random.default_rng(7)
    gp = _gp(budget=4, length_scale=0.8, signal_variance=0.5, noise_variance=0.02)
    pairs = [TrainingPair(y=rng.uniform(-1, 1, 2), gamma=rng.uniform(-0.2, 0.2, 2), extra=np.zeros(4),
                          x_true=rng.uniform(-1, 1, 2)) for _ in range(6)]
    for p in pairs:
        gp.add_training_pair(p)
    assert gp.sample_count == 0
    gp.install(gp.episode_job()())
    assert gp.sample_count == 4 and gp.pairs_seen == 6
    kept = pairs[2:]  # the budget keeps the newest 4
    xs = [list(np.concatenate([p.y, p.gamma])) for p in kept]
    zs = [list(p.x_true - (p.y + p.gamma)) for p in kept]
    obs = _obs(0.3, [[0.2, 0.1]], [NOW - 0.1], y=(0.1, 0.4))
    want = obs.y + obs.gamma + _direct_gp_mean(xs, zs, list(np.concatenate([obs.y, obs.gamma])), 0.8, 0.5, 0.02)
    np.testing.assert_allclose(gp.estimate(obs), want, rtol=1e-10, atol=1e-12)


def test_gp_residual_checkpoint_and_parameters(tmp_path):
    est = StateEstimator("gp_residual", MODEL, params={"budget": 10})
    for i in range(5):
        est.add_training_pair(np.array([0.1 * i, 0.0]), np.zeros(2), np.array([0.1 * i + 0.05, 0.0]))
    est.end_episode()
    np.savez(tmp_path / "gp.npz", **est.get_state())
    restored = StateEstimator("gp_residual", MODEL, params={"budget": 10})
    with np.load(tmp_path / "gp.npz") as data:
        restored.set_state(dict(data))
    y, g = np.array([0.22, 0.0]), np.zeros(2)
    np.testing.assert_array_equal(restored.estimate(y, g), est.estimate(y, g))
    assert restored.sample_count == 5
    with pytest.raises(ValueError, match="estimator.noise_variance"):
        GPResidual.validate_parameters({"noise_variance": 0.0})
    with pytest.raises(ValueError, match="estimator.budget"):
        GPResidual.validate_parameters({"budget": 2.5})
