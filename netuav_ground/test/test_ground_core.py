"""GroundStationCore's compensation modes: the oracle bound and online learning pair by pair."""

from __future__ import annotations

import numpy as np
import pytest

from netuav_ground.ground_config import COMPENSATION_MODES
from netuav_ground.ground_core import GroundStationCore
from netuav_ground.mpc import MPCConfig
from netuav_ground.parameters import default_ground_config

PERIOD = 0.1


def _core(mode: str, **kw) -> GroundStationCore:
    return GroundStationCore(default_ground_config(mpc=MPCConfig(n_uav=2), compensation=mode, **kw))


def test_oracle_estimates_are_the_true_positions():
    core = _core("oracle")
    core.on_observation(0, 0.0, np.array([0.0, 0.0]))
    core.on_observation(1, 0.0, np.array([1.0, 1.0]))
    truth = np.array([[0.3, -0.2], [1.5, 0.9]])
    step = core.step(2.0, true_positions=truth)
    assert step is not None
    np.testing.assert_array_equal(step.estimates, truth)
    np.testing.assert_array_equal(step.observations, [[0.0, 0.0], [1.0, 1.0]])  # what arrived, for the record


def test_oracle_refuses_missing_or_nonfinite_truth():
    """Oracle without truth is an error and non finite truth is refused."""
    core = _core("oracle")
    core.on_observation(0, 0.0, np.zeros(2))
    core.on_observation(1, 0.0, np.zeros(2))
    with pytest.raises(ValueError, match="true planner states"):
        core.step(0.5)
    with pytest.raises(ValueError, match="finite"):
        core.step(0.5, true_positions=np.array([[np.nan, 0.0], [0.0, 0.0]]))


def test_oracle_is_a_listed_mode():
    assert "oracle" in COMPENSATION_MODES


def _run_steps(core: GroundStationCore, steps: int, delay_steps: int, learn: bool) -> list[int]:
    """Observations arrive ``delay_steps`` periods late; the true state is a slow drift."""
    samples = []
    for k in range(steps):
        t = k * PERIOD
        sent = k - delay_steps
        if sent >= 0:
            for q in range(2):
                # Each UAV lags the integrator model a little: a residual to learn.
                core.on_observation(q, sent * PERIOD, np.array([0.01 * sent + 0.1 * q, -0.01 * sent]))
        core.step(t)
        if learn:
            core.train_pending()
        samples.append(core.learner_samples)
    return samples


def test_online_learns_every_pair_as_it_arrives():
    """Pairs are matched once the state of their own step arrives, and learned at once."""
    core = _core("online", estimator_params={"budget": 50})
    samples = _run_steps(core, 80, delay_steps=5, learn=True)
    # The first step runs at k = 0, from the known start states; its pair waits
    # for the state measured at that step, which arrives 5 periods late.
    first = next(i for i, s in enumerate(samples) if s > 0)
    assert first == 5
    # From then on the learner grows by one pair per UAV per step until the budget.
    assert samples[first + 10] - samples[first] == 20
    assert samples[-1] == 100  # 2 UAVs at the budget of 50
    assert core.learner_updates > 100  # pruning went on past the budget
    assert all(e.pairs_seen == core.learner_updates // 2 for e in core.estimators)


def test_when_pairs_are_learned():
    """Pairs wait for train pending and per episode online waits for the episode."""
    core = _core("online", estimator_params={"budget": 50})
    assert max(_run_steps(core, 30, delay_steps=5, learn=False)) == 0  # queued, not learned
    assert core.train_pending() > 0 and core.learner_samples > 0
    per_episode = _core("online", estimator_params={"budget": 50, "train_every_step": False})
    _run_steps(per_episode, 30, delay_steps=5, learn=True)
    assert per_episode.learner_samples == 0
    per_episode.end_episode()
    assert per_episode.learner_samples > 0


def test_live_method_switch():
    """Live method switch keeps observations and brings back what was learned."""
    core = _core("online", estimator_params={"budget": 50})
    _run_steps(core, 40, delay_steps=5, learn=True)
    learned = core.learner_samples
    assert learned > 0
    online_estimators = core.estimators
    core.retune(default_ground_config(mpc=MPCConfig(n_uav=2), compensation="linear"))
    assert core.learner_samples == 0 and core.ready()  # the observations stayed
    # Linear compensation of the held observation (stamp 3.4 s, 0.6 s old at 4.0 s): with the
    # integrator model A = I, B = v I, gamma is v times the sum of the last 6 inputs sent.
    inputs = core.history.as_array()
    step = core.step(4.0)
    np.testing.assert_allclose(step.estimates, step.observations + 0.05 * inputs[:6].sum(axis=0), atol=1e-12)
    online = default_ground_config(mpc=MPCConfig(n_uav=2), compensation="online", estimator_params={"budget": 50})
    core.retune(online)
    assert core.estimators is online_estimators and core.learner_samples == learned
    # Other settings of the method are another method: it starts empty.
    core.retune(default_ground_config(mpc=MPCConfig(n_uav=2), compensation="online", estimator_params={"budget": 60}))
    assert core.estimators is not online_estimators and core.learner_samples == 0
    core.retune(online)
    # A key online does not own (gp_residual's) is not online's setting: the learner carries on.
    core.retune(default_ground_config(mpc=MPCConfig(n_uav=2), compensation="online",
                                      estimator_params={"budget": 50, "noise_variance": 0.5}))
    assert core.estimators is online_estimators and core.learner_samples == learned
    core.retune(online)
    with pytest.raises(ValueError, match="can change while running"):
        core.retune(default_ground_config(mpc=MPCConfig(n_uav=3), compensation="online"))
    with pytest.raises(ValueError, match="compensation must be one of"):
        core.retune(default_ground_config(mpc=MPCConfig(n_uav=2), compensation="no_such_method"))
    assert core.config.compensation == "online"  # a refused change changed nothing
