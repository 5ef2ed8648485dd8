"""Node ``foxglove_bridge``: the graph's topics, live, to the Foxglove app over WebSocket.

Usage::

    ros2_run netuav_bag foxglove_bridge --ros-args [-p port:=8765] [-p host:=127.0.0.1]

then open ``ws://127.0.0.1:8765`` in the Foxglove app ("Open connection",
"Foxglove WebSocket").  Topics are found as the recorder finds them (same
prefixes, same QoS choice) and advertised with the ``ros2msg`` schema the
recorder writes into bags and ``cdr`` encoding; the serialized messages are
forwarded as received, never deserialized.  The bridge subscribes on DDS only
to the topics some client is subscribed to, so an idle bridge costs the graph
nothing but discovery.  The server is the Foxglove SDK's
(subprotocol ``foxglove.sdk.v1``, the SDK's name of the Foxglove WebSocket
protocol v1); its per-client outbox drops the oldest message when a client
is slow.  Diagnostics (diagnostic_msgs/DiagnosticArray) on
``/diagnostics`` (status ``foxglove_bridge``), forwarded too.  Parameters and their
validation: :mod:`netuav_bag.live_bridge`.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any, cast

import foxglove
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from foxglove import Channel, Schema
from foxglove.websocket import ServerListener
from rclpy.node import Node

from netuav_bag.discovery_node import DiscoveredTopic, TopicDiscovery
from netuav_bag.live_bridge import (
    BRIDGE_PARAMETERS,
    DIAGNOSTICS_TOPIC,
    NODE_NAME,
    BridgeConfig,
    BridgeStats,
    SdkDropReports,
    bridge_config_from_parameters,
)
from netuav_common.ros.lifecycle import run_node
from netuav_common.ros.qos import DATA_QOS

STOP_TIMEOUT_S = 2.0
SUBSCRIBE_PERIOD_S = 0.05  # how soon a client's subscribe reaches DDS


class _Listener:
    """foxglove.websocket.ServerListener: keeps BridgeStats' view of the subscriptions."""

    def __init__(self, stats: BridgeStats) -> None:
        self.stats = stats

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.stats.subscribed(client.id, channel.topic)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        self.stats.unsubscribed(client.id, channel.topic)


class FoxgloveBridge:
    def __init__(self, node: Node, config: BridgeConfig) -> None:
        self.node = node
        self.stats = BridgeStats()
        self.drops = SdkDropReports()
        # The SDK's Rust log records reach Python's logging (stderr, the node's log) once this is called.
        foxglove.set_log_level(logging.INFO)
        logging.getLogger("foxglove").addHandler(self.drops)
        self._reported_full = 0
        self.stalled = False
        self.server = foxglove.start_server(name="netuav", host=config.host, port=config.port,
                                            # a partial ServerListener (the Protocol lists five callbacks;
                                            # the SDK calls those an object has): only the subscriptions
                                            server_listener=cast("ServerListener", _Listener(self.stats)),
                                            message_backlog_size=config.client_backlog)
        self.channels: dict[str, Channel] = {}
        self.topics: dict[str, DiscoveredTopic] = {}
        self.subscriptions: dict[str, Any] = {}  # DDS subscriptions, only while a client wants the topic
        self._diag_pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DATA_QOS)
        self._discovery = TopicDiscovery(node, config.topics, config.topic_prefixes, config.qos_depth, False,
                                         self._advertise)
        node.create_timer(config.discovery_period, self._discovery.poll)
        node.create_timer(SUBSCRIBE_PERIOD_S, self._follow_clients)
        node.create_timer(config.diagnostics_period, self._publish_diagnostics)
        node.get_logger().info(f"Foxglove WebSocket server on ws://{config.host}:{self.server.port}")
        print(f"[{NODE_NAME}] listening on ws://{config.host}:{self.server.port}", file=sys.stderr, flush=True)

    def _advertise(self, topic: DiscoveredTopic) -> None:
        schema = Schema(name=topic.type_name, encoding="ros2msg", data=topic.definition.encode())
        self.channels[topic.name] = Channel(topic.name, schema=schema, message_encoding="cdr",
                                            metadata={"topic_type_hash": topic.type_hash})
        self.topics[topic.name] = topic
        self.stats.add_topic(topic.name)
        self.node.get_logger().info(f"advertising {topic.name} [{topic.type_name}] ({topic.reliability}, "
                                    f"{topic.durability})")

    def _follow_clients(self) -> None:
        """Subscribe on DDS to the topics some client subscribed to, and only those (executor thread)."""
        if not self.stats.take_changed():
            return
        wanted = self.stats.wanted() & set(self.topics)
        for name in sorted(set(self.subscriptions) - wanted):
            self.node.destroy_subscription(self.subscriptions.pop(name))
        for name in sorted(wanted - set(self.subscriptions)):
            topic = self.topics[name]
            self.subscriptions[name] = self.node.create_subscription(
                topic.msg_class, name, self._forwarder(name), topic.qos, raw=True)

    def _forwarder(self, name: str) -> Any:
        log = self.channels[name].log
        forwarded = self.stats.forwarded

        def on_message(data: bytes) -> None:
            log(data, log_time=time.time_ns())
            forwarded[name] += 1

        return on_message

    def _publish_diagnostics(self) -> None:
        warn, message, values = self.stats.status(self.drops, self._reported_full)
        self._reported_full = self.drops.outbox_full
        status = DiagnosticStatus(level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK, name=NODE_NAME,
                                  message=message, hardware_id="netuav",
                                  values=[KeyValue(key=k, value=v) for k, v in values])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.node.get_clock().now().to_msg()
        self._diag_pub.publish(array)

    def stop(self) -> str:
        # The SDK's stop waits until every client's outbox is sent: a client that stopped reading (a
        # frozen app) would hold it for as long as it stays connected, so it gets STOP_TIMEOUT_S.
        stopper = threading.Thread(target=self.server.stop, name="foxglove-stop", daemon=True)
        stopper.start()
        stopper.join(STOP_TIMEOUT_S)
        self.stalled = stopper.is_alive()
        logging.getLogger("foxglove").removeHandler(self.drops)
        total = sum(self.stats.forwarded.values())
        return (f"{total} messages forwarded on {len(self.channels)} topics to {len(self.stats.clients_seen)} "
                f"client(s); SDK outbox-full reports {self.drops.outbox_full}"
                + (f"; server stop abandoned after {STOP_TIMEOUT_S:.0f} s (a client stopped reading)"
                   if self.stalled else ""))


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``foxglove_bridge``."""
    bridges: list[FoxgloveBridge] = []

    def start(node: Node, config: BridgeConfig) -> FoxgloveBridge:
        bridges.append(FoxgloveBridge(node, config))
        return bridges[0]

    code = run_node(NODE_NAME, list(sys.argv if args is None else args),
                    bridge_config_from_parameters, start, FoxgloveBridge.stop, BRIDGE_PARAMETERS)
    if bridges and bridges[0].stalled:
        # The SDK's exit hook would wait for the stalled client again; DDS is already released.
        sys.stderr.flush()
        os._exit(code)
    return code


if __name__ == "__main__":
    sys.exit(main())
