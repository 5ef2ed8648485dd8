"""Tests of the vehicle configuration builder: the feed-forward and wind keys."""

from __future__ import annotations

from typing import Any

import pytest

from netuav_vehicle.parameters import vehicle_config_from_parameters
from netuav_vehicle.wind import WindConfig


def test_defaults_track_position_only_in_still_air() -> None:
    cfg = vehicle_config_from_parameters({})
    assert cfg.velocity_feedforward is False
    assert cfg.wind == WindConfig((0.0, 0.0), 0.0, 2.0) and not cfg.wind.enabled
    assert cfg.seed == 0


def test_wind_and_feedforward_are_read() -> None:
    cfg = vehicle_config_from_parameters({"velocity_feedforward": True, "wind.mean": [1, -0.5],
                                          "wind.gust_std": 0.3, "wind.gust_time_constant": 4, "seed": 7})
    assert cfg.velocity_feedforward is True and cfg.seed == 7
    assert cfg.wind == WindConfig((1.0, -0.5), 0.3, 4.0) and cfg.wind.enabled


@pytest.mark.parametrize(("params", "name"), [
    ({"velocity_feedforward": 1}, "velocity_feedforward"),
    ({"velocity_feedforward": "true"}, "velocity_feedforward"),
    ({"wind.mean": [1.0]}, "wind.mean"),
    ({"wind.mean": [1.0, "x"]}, "wind.mean"),
    ({"wind.mean": 1.0}, "wind.mean"),
    ({"wind.gust_std": -1.0}, "wind.gust_std"),
    ({"wind.gust_time_constant": 0.0}, "wind.gust_time_constant"),
    ({"seed": -1}, "seed"),
    ({"wind.speed": 1.0}, "wind.speed"),
])
def test_bad_values_name_the_parameter(params: dict[str, Any], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        vehicle_config_from_parameters(params)
