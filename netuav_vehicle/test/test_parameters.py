"""Tests of the vehicle configuration builder: the tracking, start and wind keys."""

from __future__ import annotations

from typing import Any

import pytest

from netuav_common.errors import ConfigError
from netuav_vehicle.parameters import vehicle_config_from_parameters
from netuav_vehicle.wind import WindConfig


def test_defaults_track_the_smoothed_reference_in_still_air() -> None:
    cfg = vehicle_config_from_parameters({})
    assert cfg.tracking == "smoothed"
    assert cfg.wind == WindConfig((0.0, 0.0), 0.0, 2.0) and not cfg.wind.enabled
    assert cfg.seed == 0


def test_wind_and_tracking_are_read() -> None:
    cfg = vehicle_config_from_parameters({"tracking": "mismatched", "wind.mean": [1, -0.5],
                                          "wind.gust_std": 0.3, "wind.gust_time_constant": 4, "seed": 7})
    assert cfg.tracking == "mismatched" and cfg.seed == 7
    assert cfg.wind == WindConfig((1.0, -0.5), 0.3, 4.0) and cfg.wind.enabled


def test_each_uav_takes_its_pair_of_the_initial_positions() -> None:
    params = {"n_uav": 3, "initial_positions": [1.0, -2.0, 3.0, 4.0], "altitude": 1.5}
    assert vehicle_config_from_parameters({**params, "uav_id": 2}).initial_position == (3.0, 4.0, 1.5)
    assert vehicle_config_from_parameters({**params, "uav_id": 3}).initial_position == (0.0, 0.0, 1.5)


@pytest.mark.parametrize(("params", "name"), [
    ({"tracking": "feedforward"}, "tracking must be one of smoothed, mismatched"),
    ({"tracking": True}, "tracking"),
    ({"velocity_feedforward": True}, "velocity_feedforward"),  # the old key is unknown now
    ({"initial_positions": [1.0, 2.0, 3.0]}, "initial_positions"),
    ({"wind.mean": [1.0]}, "wind.mean"),
    ({"wind.mean": [1.0, "x"]}, "wind.mean"),
    ({"wind.mean": 1.0}, "wind.mean"),
    ({"wind.gust_std": -1.0}, "wind.gust_std"),
    ({"wind.gust_time_constant": 0.0}, "wind.gust_time_constant"),
    ({"seed": -1}, "seed"),
    ({"wind.speed": 1.0}, "wind.speed"),
    ({"profile": "no_such_quadrotor"}, "unknown profile 'no_such_quadrotor'"),
])
def test_bad_values_name_the_parameter(params: dict[str, Any], name: str) -> None:
    """Every refused value, the wind's and the profile's own checks included, is a ConfigError naming it."""
    with pytest.raises(ConfigError, match=name):
        vehicle_config_from_parameters(params)
