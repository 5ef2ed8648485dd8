"""The ground station's configuration builder: defaults, method keys and named errors."""

from __future__ import annotations

from typing import Any

import pytest

from netuav_common.errors import ConfigError
from netuav_ground.parameters import GROUND_DEFAULTS, ground_config_from_parameters, learner_arguments


def test_defaults_build_the_papers_configuration():
    config, settings = ground_config_from_parameters({})
    assert config.n_uav == 2 and config.compensation == "linear"
    mpc = config.mpc
    assert (mpc.horizon, mpc.control_horizon, mpc.q_weight, mpc.r_weight) == (20, 20, 2.0, 10.0)
    assert config.mpc.increment_bound is None  # 0 disables it
    assert (config.learner_c, config.learner_budget) == (10.0, 3000)
    assert settings.episode_length_s == 30.0 and settings.checkpoint == ""


def test_estimator_keys_go_to_the_method_without_their_prefix():
    config, _ = ground_config_from_parameters({"compensation": "gp_residual", "estimator.budget": 50})
    assert config.estimator_params == {"budget": 50}


def test_learner_arguments_read_the_learner_keys():
    assert learner_arguments() == {"c": GROUND_DEFAULTS["learner.c"], "length_scale": 1.0, "budget": 3000,
                                   "train_every_step": True, "feature_set": "paper", "standardize": False}
    assert learner_arguments({"learner.budget": 40})["budget"] == 40


@pytest.mark.parametrize(("params", "named"), [
    ({"n_uav": 0}, "n_uav must be >= 1"),
    ({"mpc.horizon": 0}, r"mpc\.horizon \(Np\) must be >= 1"),
    ({"mpc.horizon": 5, "mpc.control_horizon": 6}, r"mpc\.control_horizon \(Nu\) must be in \[1, mpc\.horizon=5\]"),
    ({"mpc.increment_bound": -1.0}, r"mpc\.increment_bound must be >= 0"),
    ({"learner.episode_length": -1.0}, r"learner\.episode_length must be >= 0"),
    ({"learner.budget": 0}, r"learner\.budget must be an integer >= 1"),
    ({"learner.c": 0.0}, r"learner\.c must be a finite number > 0"),
    ({"learner.features": "all"}, r"learner\.features must be one of paper, extended"),
    ({"learner.train_every_step": 1}, r"learner\.train_every_step must be true or false"),
    ({"compensation": "magic"}, "compensation must be one of"),
    ({"estimator.gain": 1.0}, r"unknown parameter\(s\) estimator\.gain; allowed: none"),
    ({"mpc.q_weigth": 2.0}, r"unknown parameter\(s\) mpc\.q_weigth"),
    ({"n_uav": 1.5}, "n_uav must be an integer"),
])
def test_bad_values_name_the_parameter(params: dict[str, Any], named: str):
    """Every refused value, the registry's and GroundConfig's own checks included, is a ConfigError naming it."""
    with pytest.raises(ConfigError, match=named):
        ground_config_from_parameters(params)
