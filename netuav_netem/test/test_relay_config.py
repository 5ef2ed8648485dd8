"""The relay's configuration builder: flat keys to link specs, per-UAV overrides, routes and clear errors."""

from __future__ import annotations

from typing import Any

import pytest

from netuav_common.errors import ConfigError
from netuav_netem.relay_config import ROUTE_DEFAULTS, relay_config_from_parameters

PAPER = {"n_uav": 2, "seed": 3,
         "uplink.delay.type": "gaussian", "uplink.delay.mean": 0.7, "uplink.delay.variance": 0.2,
         "downlink.delay.type": "gaussian", "downlink.delay.mean": 2.5, "downlink.delay.variance": 0.2}


def test_fleet_keys_reach_every_uav_and_an_override_reaches_one():
    config = relay_config_from_parameters({**PAPER, "uav2.downlink.delay.mean": 3.0})
    assert config.n_uav == 2 and config.seed == 3 and config.routes == ROUTE_DEFAULTS
    assert config.specs[(1, "downlink")]["delay"] == {"type": "gaussian", "mean": 2.5, "variance": 0.2}
    assert config.specs[(2, "downlink")]["delay"] == {"type": "gaussian", "mean": 3.0, "variance": 0.2}
    assert config.specs[(2, "uplink")]["delay"]["mean"] == 0.7


def test_an_overridden_delay_type_replaces_the_whole_delay_group():
    config = relay_config_from_parameters({**PAPER, "uav1.uplink.delay.type": "constant",
                                           "uav1.uplink.delay.value": 0.3})
    assert config.specs[(1, "uplink")]["delay"] == {"type": "constant", "value": 0.3}


def test_schedule_segments_and_cut_windows_are_nested():
    config = relay_config_from_parameters({
        **PAPER, "downlink.delay.type": "schedule", "downlink.delay.start": [0.0, 60.0],
        "downlink.delay.mean": [1.5, 2.5], "downlink.delay.variance": [0.2, 0.3],
        "uplink.cut_windows": [10.0, 15.0, 20.0, 21.0]})
    segments = config.specs[(1, "downlink")]["delay"]["segments"]
    assert segments == [{"start": 0.0, "model": {"type": "gaussian", "mean": 1.5, "variance": 0.2}},
                        {"start": 60.0, "model": {"type": "gaussian", "mean": 2.5, "variance": 0.3}}]
    assert config.specs[(2, "uplink")]["cut_windows"] == [[10.0, 15.0], [20.0, 21.0]]


def test_routes_come_from_parameters():
    config = relay_config_from_parameters({**PAPER, "routes.uplink.input": "plans/uav{i}"})
    assert config.routes["uplink"] == ("plans/uav{i}", "uav{i}/control")


@pytest.mark.parametrize(("change", "named"), [
    ({"n_uav": 0}, "n_uav must be >= 1"),
    ({"uav3.uplink.delay.mean": 1.0}, r"uav3\.uplink\.delay\.mean: uav id must be in 1\.\.2"),
    ({"uplnk.delay.mean": 1.0}, "unknown parameter 'uplnk.delay.mean'"),
    ({"uplink.delay.variance": -0.1}, "variance"),
    ({"uplink.cut_windows": [1.0, 2.0, 3.0]}, r"uav1\.uplink\.cut_windows must be a flat list"),
    ({"downlink.delay.type": "schedule", "downlink.delay.start": [0.0], "downlink.delay.mean": [1.0, 2.0],
      "downlink.delay.variance": [0.1]}, "a schedule needs start, mean and variance"),
    ({"routes.uplink.output": "uav/control"}, r"routes\.uplink\.output must contain \{i\}"),
    ({"routes.downlink.output": "ground/uav{i}/control"}, "four different topics"),
    ({"ns3.ground_position": [0.0, 0.0, 2.0]}, "no link has delay.type ns3"),
])
def test_bad_parameters_are_named(change: dict[str, Any], named: str):
    """Every refused value, the delay models' own checks included, is a ConfigError naming it."""
    replaced = "downlink.delay.type" in change  # a new delay type: drop the old type's keys
    params = {k: v for k, v in PAPER.items() if not (replaced and k.startswith("downlink.delay"))}
    with pytest.raises(ConfigError, match=named):
        relay_config_from_parameters({**params, **change})


def test_a_missing_delay_type_is_named():
    with pytest.raises(ConfigError, match=r"uav1\.uplink\.delay\.type is required"):
        relay_config_from_parameters({"n_uav": 1, "downlink.delay.type": "constant", "downlink.delay.value": 0.0})
