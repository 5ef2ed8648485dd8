"""The ground station's configuration builder: defaults, method keys and named errors."""

from __future__ import annotations

from typing import Any

import pytest

from netuav_common.errors import ConfigError
from netuav_ground.methods.lssvr_method import LSSVRConfig
from netuav_ground.parameters import RENAMED_PARAMETERS, ground_config_from_parameters, ground_extra_parameter


def test_defaults_build_the_papers_configuration():
    config, settings = ground_config_from_parameters({})
    assert config.n_uav == 2 and config.compensation == "linear"
    mpc = config.mpc
    assert (mpc.horizon, mpc.control_horizon, mpc.q_weight, mpc.r_weight) == (20, 20, 2.0, 10.0)
    assert config.mpc.increment_bound is None  # 0 disables it
    assert settings.episode_length_s == 30.0 and settings.checkpoint == ""


def test_estimator_keys_go_to_the_method_without_their_prefix():
    config, _ = ground_config_from_parameters({"compensation": "gp_residual", "estimator.budget": 50})
    assert config.estimator_params == {"budget": 50}


def test_the_online_methods_settings_are_its_own_with_defaults():
    config, _ = ground_config_from_parameters({"compensation": "online", "estimator.budget": 40})
    assert config.estimator_config == LSSVRConfig(c=10.0, length_scale=1.0, features="paper", standardize=False,
                                                  budget=40, train_every_step=True)


def test_a_method_ignores_the_keys_only_other_shipped_methods_own():
    """A parameters file written for online flies linear (or switches to it live) unchanged."""
    online = {"estimator.c": 5.0, "estimator.budget": 40, "estimator.train_every_step": False}
    config, _ = ground_config_from_parameters({"compensation": "linear", **online})
    assert config.estimator_config == {} and config.estimator_params == {"c": 5.0, "budget": 40,
                                                                         "train_every_step": False}
    batch, _ = ground_config_from_parameters({"compensation": "batch", **online})
    assert (batch.estimator_config.c, batch.estimator_config.budget) == (5.0, 0)  # budget is online's, not batch's
    with pytest.raises(ValueError, match=r"estimator\.c must be a number > 0"):  # but a key it owns is checked
        ground_config_from_parameters({"compensation": "batch", "estimator.c": -1.0})


@pytest.mark.parametrize("old", sorted(RENAMED_PARAMETERS))
def test_a_former_learner_parameter_is_refused_naming_its_new_name(old: str):
    new = "estimator." + old.removeprefix("learner.")
    for refuse in (lambda: ground_config_from_parameters({"compensation": "online", old: 1}),
                   lambda: ground_extra_parameter(old, 1)):  # the node's declaration
        with pytest.raises(ConfigError, match=rf"^ground parameter {old} is now {new} ") as info:
            refuse()
        assert "\n" not in str(info.value)


@pytest.mark.parametrize(("params", "named"), [
    ({"n_uav": 0}, "n_uav must be >= 1"),
    ({"mpc.horizon": 0}, r"mpc\.horizon \(Np\) must be >= 1"),
    ({"mpc.horizon": 5, "mpc.control_horizon": 6}, r"mpc\.control_horizon \(Nu\) must be in \[1, mpc\.horizon=5\]"),
    ({"mpc.increment_bound": -1.0}, r"mpc\.increment_bound must be >= 0"),
    ({"learner.episode_length": -1.0}, r"learner\.episode_length must be >= 0"),
    ({"compensation": "online", "estimator.budget": 0}, r"estimator\.budget must be an integer >= 1"),
    ({"compensation": "batch", "estimator.c": 0.0}, r"estimator\.c must be a number > 0"),
    ({"compensation": "online", "estimator.length_scale": -1.0}, r"estimator\.length_scale must be a number > 0"),
    ({"compensation": "online", "estimator.features": "all"}, r"estimator\.features must be one of paper, extended"),
    ({"compensation": "online", "estimator.train_every_step": 1}, r"estimator\.train_every_step must be true or false"),
    ({"compensation": "linear", "estimator.cc": 10.0}, r"unknown parameter\(s\) estimator\.cc; allowed: none"),
    ({"compensation": "magic"}, "compensation must be one of"),
    ({"estimator.gain": 1.0}, r"unknown parameter\(s\) estimator\.gain; allowed: none"),
    ({"mpc.q_weigth": 2.0}, r"unknown parameter\(s\) mpc\.q_weigth"),
    ({"n_uav": 1.5}, "n_uav must be an integer"),
])
def test_bad_values_name_the_parameter(params: dict[str, Any], named: str):
    """Every refused value, the registry's and GroundConfig's own checks included, is a ConfigError naming it."""
    with pytest.raises(ConfigError, match=named):
        ground_config_from_parameters(params)
