"""relay_config with ns3 links: validated at start-up, without importing ns-3."""

from __future__ import annotations

import pytest

from netuav_netem.relay_config import relay_config_from_parameters

NS3 = {"uplink.delay.type": "ns3", "downlink.delay.type": "ns3"}


def test_ns3_links_carry_the_channel_config() -> None:
    config = relay_config_from_parameters({**NS3, "n_uav": 2, "ns3.ground_position": [-30.0, 0.0, 1.5]})
    assert config.ns3 is not None and config.ns3.ground_position == (-30.0, 0.0, 1.5)
    assert all(config.uses_ns3(u, d) for u in (1, 2) for d in ("uplink", "downlink"))
    assert config.describe()["uav2.downlink"]["delay"]["type"] == "ns3"
    with pytest.raises(ValueError, match="is an ns3 link"):
        config.link(1, "uplink")


def test_mixed_links_and_per_uav_override() -> None:
    config = relay_config_from_parameters({"n_uav": 2, "uplink.delay.type": "constant", "uplink.delay.value": 0.1,
                                           "downlink.delay.type": "gaussian", "downlink.delay.mean": 1.0,
                                           "downlink.delay.std": 0.1, "uav2.downlink.delay.type": "ns3"})
    assert config.ns3 is not None
    assert [config.uses_ns3(u, "downlink") for u in (1, 2)] == [False, True]
    assert config.link(1, "downlink").delay.mean_at(0.0) == 1.0
    assert not config.uses_ns3(2, "uplink")


@pytest.mark.parametrize("params,match", [
    ({**NS3, "ns3.standard": "80211z"}, r"ns3\.standard"),
    ({**NS3, "uplink.loss.type": "bernoulli", "uplink.loss.p": 0.1}, "an ns3 link takes no other keys"),
    ({**NS3, "downlink.delay.mean": 1.0}, "an ns3 link takes no other keys"),
    ({"uplink.delay.type": "constant", "uplink.delay.value": 0.0, "downlink.delay.type": "constant",
      "downlink.delay.value": 0.0, "ns3.tx_power_dbm": 20.0}, "no link has delay.type ns3"),
])
def test_bad_ns3_parameters_are_named(params, match) -> None:
    with pytest.raises(ValueError, match=match):
        relay_config_from_parameters(params)
