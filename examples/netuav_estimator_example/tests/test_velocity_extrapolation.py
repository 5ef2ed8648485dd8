"""The example plugin: its estimate, its parameters, its discovery and a run in the in-process simulator."""

from __future__ import annotations

import importlib.metadata

import numpy as np
import pytest
from netuav_estimator_example import VelocityExtrapolation

from netuav_ground.estimators import (
    ENTRY_POINT_GROUP,
    Observation,
    estimator_factory,
    installed_estimators,
)

NAME = "velocity_extrapolation"


def _obs(y, v, age):
    return Observation(y=np.asarray(y, float), stamp_s=10.0 - age, age_s=age, now_s=10.0, gamma=np.zeros(2),
                       extra=np.array([*v, 0.0, 0.0]), inputs=np.zeros((0, 2)), input_times_s=np.zeros(0),
                       control_period=0.1)


def test_moves_the_observation_along_its_velocity_for_its_age():
    est = VelocityExtrapolation(0.5, None)  # it needs nothing of the station's context
    # 0.5 * (0.4, -0.2) m/s * 2.5 s = (0.5, -0.25) m
    np.testing.assert_allclose(est.estimate(_obs([1.0, 2.0], [0.4, -0.2], 2.5)), [1.5, 1.75])


@pytest.mark.parametrize("params,named", [({"gain": -1.0}, "estimator.gain"), ({"gain": "x"}, "estimator.gain"),
                                          ({"gian": 1.0}, "estimator.gian")])
def test_bad_parameters_name_the_parameter(params, named):
    with pytest.raises(ValueError, match=named):
        VelocityExtrapolation.validate_parameters(params)


def test_installed_as_an_entry_point():
    """Installed with pip (scripts/setup.sh does): the registry finds it by name."""
    names = [ep.name for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)]
    assert NAME in names
    assert NAME in installed_estimators()
    assert estimator_factory(NAME) is VelocityExtrapolation


def test_runs_in_the_in_process_simulator():
    """Selected by name in a scenario: every estimate is the plugin's, none fell back."""
    from netuav_sim.scenario import Scenario
    from netuav_sim.simulator import Simulator

    scenario = Scenario(shared={"n_uav": 2, "control_period": 0.1, "seed": 3,
                                "initial_positions": [0.0, 0.0, 1.0, 0.0]},
                        ground={"compensation": NAME, "estimator.gain": 0.5},
                        relay={"uplink.delay.type": "constant", "uplink.delay.value": 0.2,
                               "downlink.delay.type": "constant", "downlink.delay.value": 0.5})
    sim = Simulator(scenario)
    result = sim.run_episode(4.0)
    assert all(isinstance(e.method, VelocityExtrapolation) for e in sim.ground.estimators)
    assert sim.ground.estimator_fallbacks == 0
    ran = np.isfinite(result.estimates[:, 0, 0])
    assert ran.sum() > 20
    assert result.tracking_error_per_step()[-1] < result.tracking_error_per_step()[ran.argmax()]
