"""The two baselines: the model predictor against a direct integration, the GP against a direct solve."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netuav_ground.compensation import linear_compensation
from netuav_ground.estimators import Observation, TrainingPair
from netuav_ground.methods.gp_residual import GPResidual
from netuav_ground.methods.model_predictor import ModelPredictor
from netuav_ground.parameters import default_state_estimator
from netuav_ground.planning_model import PlanningModel
from netuav_vehicle.input_buffer import InputBuffer

MODEL = PlanningModel(v=0.05, control_period=0.1)
CONTEXT = default_state_estimator("linear", MODEL).context  # the ground station's defaults
NOW = 50.0


def _obs(age, inputs, times, applied=(0.0, 0.0), y=(1.0, -1.0), plans=None):
    inputs = np.asarray(inputs, dtype=float).reshape(-1, 2)
    return Observation(y=np.asarray(y, float), stamp_s=NOW - age, age_s=age, now_s=NOW,
                       gamma=linear_compensation(inputs, age, MODEL), extra=np.array([0.0, 0.0, *applied]),
                       inputs=inputs, input_times_s=np.asarray(times, float), control_period=0.1, plans=plans)


def _predictor(**params):
    return ModelPredictor(ModelPredictor.validate_parameters(params), CONTEXT)


def _vehicle_replay(plans, times, delay, stamp, ticks):
    """What the vehicle's own InputBuffer applies at each tick, each plan arriving ``delay`` after it was sent."""
    buffer = InputBuffer(control_period=0.1)
    order = sorted(range(len(times)), key=lambda j: times[j])
    applied = []
    for i in range(ticks):
        tau = stamp + 0.1 * i
        for j in order:
            if times[j] + delay <= tau + 1e-9:
                buffer.offer(times[j], plans[j], seq=j)
        applied.append(buffer.select(tau).input)
    return np.array(applied)


def _plans(rng, h=12, nu=6):
    plans = rng.uniform(-1, 1, (h, nu, 2))
    return plans, NOW - 0.1 * np.arange(1, h + 1)  # newest first: the last step was one period ago


def test_model_predictor_replays_the_buffer():
    """Uplink 0.3 s: the element of the newest arrived plan at each of the 5 ticks, as the InputBuffer picks it."""
    rng = np.random.default_rng(4)
    plans, times = _plans(rng)
    applied = _vehicle_replay(plans, times, 0.3, NOW - 0.5, 6)
    # The vehicle reports the input it applied at the stamp.
    obs = _obs(0.5, plans[:, 0], times, applied=applied[0], plans=plans)
    want = obs.y + MODEL.v * applied[:5].sum(axis=0)
    np.testing.assert_allclose(_predictor(uplink_delay=0.3, estimate_uplink_delay=False).estimate(obs), want,
                               atol=1e-12)
    estimating = _predictor()  # learns the 0.3 s from the reported input
    np.testing.assert_allclose(estimating.estimate(obs), want, atol=1e-12)
    assert estimating.uplink_delay_s == pytest.approx(0.3)
    # Not eq. 4: that sums the first elements.
    assert np.abs(want - (obs.y + obs.gamma)).max() > 1e-3


def test_model_predictor_closed_form():
    """Model predictor closed form and equal to eq4 without uplink delay."""
    rng = np.random.default_rng(1)
    plans, times = _plans(rng)
    obs = _obs(0.5, plans[:, 0], times, plans=plans)
    np.testing.assert_allclose(_predictor(estimate_uplink_delay=False).estimate(obs), obs.y + obs.gamma,
                               atol=1e-12)
    # A fractional age: the last tick counts for its fraction, 0.25 s = 2.5 ticks of a constant input.
    u = np.array([0.4, -0.8])
    const = np.tile(u, (12, 6, 1))
    obs = _obs(0.25, const[:, 0], times, plans=const)
    np.testing.assert_allclose(_predictor(estimate_uplink_delay=False).estimate(obs), obs.y + 0.05 * u * 2.5)
    # No plan in effect yet (0.4 s uplink, history of one plan): the applied input fills the first ticks.
    obs = _obs(0.5, [[1.0, 0.0]], [NOW - 0.1], applied=(0.0, 1.0), plans=np.tile([1.0, 0.0], (1, 6, 1)))
    got = _predictor(uplink_delay=0.4, estimate_uplink_delay=False).estimate(obs)
    np.testing.assert_allclose(got, obs.y + 0.05 * np.array([0.0, 5.0]))  # ticks at -0.5 .. -0.1: none arrived


@pytest.mark.parametrize("params,named", [({"uplink_delay": -0.1}, "estimator.uplink_delay"),
                                          ({"use_applied_input": 1}, "estimator.use_applied_input"),
                                          ({"estimate_uplink_delay": "yes"}, "estimator.estimate_uplink_delay"),
                                          ({"budget": 0}, "estimator.budget")])
def test_model_predictor_parameters_are_checked(params, named):
    with pytest.raises(ValueError, match=named):
        ModelPredictor.validate_parameters(params)


def _gp(**params):
    return GPResidual(GPResidual.validate_parameters(params), CONTEXT)


def _direct_gp_mean(xs, zs, x, ell, sf2, sn2):
    """The GP posterior mean by an explicit kernel and a dense solve (no Cholesky, no vectorised kernel)."""
    n = len(xs)
    k = [[sf2 * math.exp(-sum((a - b) ** 2 for a, b in zip(xs[i], xs[j], strict=True)) / (2 * ell * ell))
          + (sn2 if i == j else 0.0) for j in range(n)] for i in range(n)]
    ks = [sf2 * math.exp(-sum((a - b) ** 2 for a, b in zip(x, xs[i], strict=True)) / (2 * ell * ell))
          for i in range(n)]
    return np.array(ks) @ np.linalg.solve(np.array(k), np.array(zs))


def test_gp_residual_is_the_posterior_mean():
    """Gp residual is the posterior mean of the newest budget pairs."""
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
    est = default_state_estimator("gp_residual", MODEL, budget=10)
    for i in range(5):
        est.add_training_pair(np.array([0.1 * i, 0.0]), np.zeros(2), np.array([0.1 * i + 0.05, 0.0]))
    est.end_episode()
    np.savez(tmp_path / "gp.npz", **est.get_state())
    restored = default_state_estimator("gp_residual", MODEL, budget=10)
    with np.load(tmp_path / "gp.npz") as data:
        restored.set_state(dict(data))
    y, g = np.array([0.22, 0.0]), np.zeros(2)
    np.testing.assert_array_equal(restored.estimate(y, g), est.estimate(y, g))
    assert restored.sample_count == 5
    with pytest.raises(ValueError, match="estimator.noise_variance"):
        GPResidual.validate_parameters({"noise_variance": 0.0})
    with pytest.raises(ValueError, match="estimator.budget"):
        GPResidual.validate_parameters({"budget": 2.5})
