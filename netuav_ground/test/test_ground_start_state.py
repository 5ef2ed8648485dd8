"""The ground station plans from the known start state until a UAV is observed, and validates what it feeds back."""

from __future__ import annotations

import numpy as np
import pytest

from netuav_ground.ground_config import PLANNER_STATES
from netuav_ground.ground_core import GroundStationCore
from netuav_ground.mpc import MPCConfig
from netuav_ground.parameters import default_ground_config, ground_config_from_parameters

START = ((1.0, -2.0), (3.0, 0.5))
V = 0.05  # the default planning gain: x(k+1) = x(k) + v u(k)


def _core(**kw) -> GroundStationCore:
    return GroundStationCore(default_ground_config(mpc=MPCConfig(n_uav=2, horizon=10, control_horizon=10),
                                                   compensation="linear", initial_positions=START, **kw))


def test_first_step_plans_from_the_start_state():
    """No observation yet: the first call steps, its estimate is the start state, aged 0."""
    step = _core().step(5.0)
    assert step is not None
    np.testing.assert_array_equal(step.estimates, START)
    np.testing.assert_array_equal(step.observation_age_s, [0.0, 0.0])
    assert step.active.all()
    assert np.abs(step.plans).max() > 0.0  # the start is away from the reference: it plans a move


def test_the_start_is_stamped_at_the_first_step():
    """One period on, linear compensation moves the start by v times the input sent at the first step."""
    core = _core()
    first = core.step(5.0)
    second = core.step(5.1)
    np.testing.assert_allclose(second.observation_age_s, [0.1, 0.1], atol=1e-12)
    np.testing.assert_allclose(second.estimates, np.asarray(START) + V * first.plans[0], atol=1e-12)


def test_an_observation_replaces_the_start_of_its_uav_only():
    core = _core()
    core.step(5.0)
    core.on_observation(0, 5.0, np.array([7.0, 8.0]))
    step = core.step(5.0 + 1e-9)
    np.testing.assert_array_equal(step.observations[0], [7.0, 8.0])
    np.testing.assert_array_equal(step.observations[1], START[1])


def test_a_reset_mid_flight_waits_for_observations_a_new_episode_does_not():
    """reset_observations(): no plan until every UAV is observed again; from_start=True: the starts again."""
    core = _core()
    for q in range(2):
        core.on_observation(q, 5.0, np.array([9.0, 9.0]))
    assert core.step(5.0) is not None
    core.reset_observations()
    assert not core.ready() and core.step(5.1) is None
    core.on_observation(0, 5.1, np.zeros(2))
    assert core.step(5.2) is None  # UAV 2 is still unobserved
    core.on_observation(1, 5.1, np.zeros(2))
    assert core.step(5.2) is not None
    core.reset_observations(from_start=True)
    step = core.step(100.0)
    assert step is not None
    np.testing.assert_array_equal(step.estimates, START)  # not the observations before the reset


def test_parameters_reach_the_config():
    config, _ = ground_config_from_parameters({"n_uav": 2, "initial_positions": [1, -2, 3, 0.5],
                                               "planner_state": "position"})
    assert config.planner_state == "position"
    np.testing.assert_array_equal(config.start_state, START)
    assert ground_config_from_parameters({})[0].planner_state == "reference" == PLANNER_STATES[0]


@pytest.mark.parametrize(("params", "named"), [
    ({"planner_state": "velocity"}, "planner_state must be one of reference, position"),
    ({"initial_positions": [1.0, 2.0, 3.0]}, "initial_positions must be finite"),
    ({"initial_positions": [1.0, float("nan")]}, "initial_positions must be finite"),
])
def test_bad_values_name_the_parameter(params, named):
    with pytest.raises(ValueError, match=named):
        ground_config_from_parameters(params)


def test_a_start_for_each_uav_is_required():
    with pytest.raises(ValueError, match="each of the 2 UAVs"):
        default_ground_config(mpc=MPCConfig(n_uav=2), initial_positions=((0.0, 0.0),))


def test_planner_state_and_start_are_fixed_while_running():
    core = _core()
    with pytest.raises(ValueError, match="can change while running"):
        core.retune(default_ground_config(mpc=core.config.mpc, compensation="linear", initial_positions=START,
                                          planner_state="position"))


def test_a_station_joining_a_flight_waits_for_observations():
    """initial_state_known false (a restart mid-flight): no plan until every UAV is observed, then as usual."""
    core = _core(initial_state_known=False)
    assert core.step(5.0) is None
    core.on_observation(0, 5.0, np.array([7.0, 8.0]))
    assert core.step(5.1) is None  # UAV 2 still unobserved: its start is not to be trusted
    core.on_observation(1, 5.05, np.array([-1.0, 2.0]))
    step = core.step(5.2)
    assert step is not None
    np.testing.assert_array_equal(step.observations, [[7.0, 8.0], [-1.0, 2.0]])
    assert ground_config_from_parameters({"initial_state_known": False})[0].initial_state_known is False


def test_a_new_episode_starts_at_rest():
    """The start state stands in with zero velocity and input, whatever the last episode observed."""
    core = _core()
    core.step(5.0)
    core.on_observation(0, 5.0, np.array([7.0, 8.0]), np.array([0.4, -0.3, 1.0, -1.0]))
    core.reset_observations(from_start=True)
    seen = []
    original = core.estimators[0].estimate_observation
    core.estimators[0].estimate_observation = lambda obs: (seen.append(obs.extra.copy()), original(obs))[1]
    core.step(10.0)
    np.testing.assert_array_equal(seen[0], np.zeros(4))
