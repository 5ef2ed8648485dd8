"""The Foxglove bridge's configuration, counters and diagnostics (no ROS, no server)."""

from __future__ import annotations

import logging

import pytest

from netuav_bag.live_bridge import (
    DIAGNOSTICS_TOPIC,
    BridgeStats,
    SdkDropReports,
    bridge_config_from_parameters,
)
from netuav_common.errors import ConfigError


def test_defaults_bind_loopback_and_forward_recorded_topics():
    """Defaults bind loopback and forward the recorders topics and own diagnostics."""
    config = bridge_config_from_parameters({})
    assert config.host == "127.0.0.1"
    assert config.port == 8765
    assert config.topic_prefixes == ("uav", "ground", "netem", "/diagnostics", "/tf")
    assert config.topics == (DIAGNOSTICS_TOPIC,)


def test_address_and_port_are_parameters():
    config = bridge_config_from_parameters({"host": "::1", "port": 0, "client_backlog": 8})
    assert (config.host, config.port, config.client_backlog) == ("::1", 0, 8)


@pytest.mark.parametrize(("params", "named"), [
    ({"port": 70000}, "port"),
    ({"port": -1}, "port"),
    ({"port": 1.5}, "port"),
    ({"host": ""}, "host"),
    ({"topics": ["~/state"]}, "topics"),
    ({"topics": [], "topic_prefixes": []}, "topic_prefixes"),
    ({"client_backlog": 0}, "client_backlog"),
    ({"qos_depth": 0}, "qos_depth"),
    ({"diagnostics_period": 0.0}, "diagnostics_period"),
    ({"discovery_period": -1.0}, "discovery_period"),
    ({"prot": 1}, "prot"),
])
def test_bad_parameter_is_named(params, named):
    """Every refused value is a ConfigError naming it."""
    with pytest.raises(ConfigError, match=named):
        bridge_config_from_parameters(params)


def _record(logger: str, text: str) -> logging.LogRecord:
    return logging.LogRecord(logger, logging.INFO, "", 0, text, (), None)


def test_full_outboxes_and_disconnects_are_counted():
    """Sdk reports of full outboxes and backlog disconnects are counted."""
    drops = SdkDropReports()
    drops.emit(_record("foxglove.websocket.connected_client.send_lossy", "outbox for client 127.0.0.1:5000 full"))
    drops.emit(_record("foxglove.websocket.connected_client", "Disconnected because the message backlog on the "
                                                              "server is full. The backlog size is configurable."))
    drops.emit(_record("foxglove.websocket.server", "Registered client 127.0.0.1:5000"))
    assert (drops.outbox_full, drops.backlog_disconnects) == (1, 1)


def test_status_warns_after_a_new_full_outbox():
    """Status warns only after a new full outbox report and tracks subscriptions."""
    stats, drops = BridgeStats(), SdkDropReports()
    stats.add_topic("/uav1/state")
    stats.forwarded["/uav1/state"] = 5
    stats.subscribed(1, "/uav1/state")
    stats.subscribed(2, "/uav1/state")
    stats.unsubscribed(2, "/uav1/state")
    warn, _message, values = stats.status(drops, 0)
    kv = dict(values)
    assert not warn
    assert (kv["messages_forwarded"], kv["subscribed_clients"], kv["clients_seen"]) == ("5", "1", "2")
    assert kv["client1.topics"] == "1" and "client2.topics" not in kv
    drops.outbox_full = 1
    warn, message, values = stats.status(drops, 0)
    assert warn and "dropped" in message and dict(values)["outbox_full_reports"] == "1"
    assert not stats.status(drops, 1)[0]


def test_wanted_topics_follow_subscriptions():
    """Wanted topics follow subscriptions and changes are reported once."""
    stats = BridgeStats()
    assert not stats.take_changed() and stats.wanted() == set()
    stats.subscribed(1, "/a")
    stats.subscribed(2, "/a")
    stats.subscribed(2, "/b")
    assert stats.take_changed() and not stats.take_changed()
    assert stats.wanted() == {"/a", "/b"}
    stats.unsubscribed(2, "/a")
    stats.unsubscribed(2, "/b")
    assert stats.take_changed()
    assert stats.wanted() == {"/a"}
