"""ROS-free parts of the Foxglove bridge: its configuration, counters and diagnostics.

The bridge node (foxglove_bridge_node.py) discovers topics as the recorder
does and forwards their serialized CDR bytes to a Foxglove SDK WebSocket
server.  Flow control is the SDK's: each client has an outbox of
``client_backlog`` messages; when it is full the oldest message is dropped,
never waited for, so a slow client cannot back-pressure the node.  The SDK
(0.30) does not report how many it dropped: it logs ``outbox for client ...
full`` at most once per 30 s, and disconnects a client whose control queue
fills.  :class:`SdkDropReports` counts those reports (a lower bound of the
slow-client episodes, not of messages); :class:`BridgeStats` counts what the
bridge received and handed to the server per topic, and what each client is
subscribed to.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from netuav_bag.recording import DEFAULT_TOPIC_PREFIXES
from netuav_common.errors import ConfigError
from netuav_common.param_specs import ParamSpec, defaults_of
from netuav_common.topics import DIAGNOSTICS_TOPIC as COMMON_DIAGNOSTICS_TOPIC
from netuav_common.typed_params import as_float, as_int, as_list, as_str, with_defaults

__all__ = [
    "DIAGNOSTICS_TOPIC",
    "NODE_NAME",
    "PARAMETERS",
    "BRIDGE_PARAMETERS",
    "BridgeConfig",
    "BridgeStats",
    "SdkDropReports",
    "bridge_config_from_parameters",
]

NODE_NAME = "foxglove_bridge"
DIAGNOSTICS_TOPIC = COMMON_DIAGNOSTICS_TOPIC  # the bridge reports on /diagnostics like every node
#: The bridge's parameters (all read-only).
BRIDGE_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("host", "127.0.0.1", "address the WebSocket server binds"),
    ParamSpec("port", 8765, "WebSocket port (0: any free port, logged)", 0, 65535),
    ParamSpec("topics", [DIAGNOSTICS_TOPIC], "exact topic names to forward"),
    ParamSpec("topic_prefixes", list(DEFAULT_TOPIC_PREFIXES),
              "forward every topic whose name starts with one of these"),
    ParamSpec("discovery_period", 0.25, "topic polling period, s", 0.0),
    ParamSpec("qos_depth", 100, "subscription history depth", 1),
    ParamSpec("client_backlog", 1024, "messages queued per client before the SDK drops", 1),
    ParamSpec("diagnostics_period", 1.0, "period of the bridge's diagnostics, s", 0.0),
)
PARAMETERS: dict[str, Any] = defaults_of(BRIDGE_PARAMETERS)


@dataclass(frozen=True)
class BridgeConfig:
    host: str
    port: int  # 0: any free port (the node logs the one it got)
    topics: tuple[str, ...]
    topic_prefixes: tuple[str, ...]
    discovery_period: float
    qos_depth: int
    client_backlog: int
    diagnostics_period: float


def _topic_names(params: Mapping[str, Any], key: str) -> tuple[str, ...]:
    names = as_list(params, key)
    for name in names:
        if not isinstance(name, str) or not name or name.startswith("~"):
            raise ConfigError(f"{key}: {name!r} is not a topic name (absolute, or relative to the namespace)")
    return tuple(names)


def _positive(value: float, key: str) -> float:
    if value <= 0:
        raise ConfigError(f"{key} must be > 0, got {value!r}")
    return value


def bridge_config_from_parameters(params: Mapping[str, Any]) -> BridgeConfig:
    """Validate the node's parameters (dotted name -> value); a ConfigError names the bad one."""
    p = with_defaults(params, PARAMETERS)
    host = as_str(p, "host")
    if not host:
        raise ConfigError("host must be an address to bind, e.g. 127.0.0.1")
    port = as_int(p, "port")
    if not 0 <= port <= 65535:
        raise ConfigError(f"port must be in 0..65535 (0: any free port), got {port}")
    topics = _topic_names(p, "topics")
    prefixes = _topic_names(p, "topic_prefixes")
    if not topics and not prefixes:
        raise ConfigError("topics and topic_prefixes are both empty: nothing to forward")
    depth = as_int(p, "qos_depth")
    backlog = as_int(p, "client_backlog")
    for key, value in (("qos_depth", depth), ("client_backlog", backlog)):
        if value < 1:
            raise ConfigError(f"{key} must be >= 1, got {value}")
    return BridgeConfig(host=host, port=port, topics=topics, topic_prefixes=prefixes,
                        discovery_period=_positive(as_float(p, "discovery_period"), "discovery_period"),
                        qos_depth=depth, client_backlog=backlog,
                        diagnostics_period=_positive(as_float(p, "diagnostics_period"), "diagnostics_period"))


class SdkDropReports(logging.Handler):
    """Counts the SDK's reports of a full client outbox (messages dropped) and of backlog disconnects.

    Attach to the ``foxglove`` logger; the SDK forwards its Rust log records
    to Python's ``logging`` under ``foxglove.*`` names.
    """

    def __init__(self) -> None:
        super().__init__(level=logging.INFO)
        self.outbox_full = 0
        self.backlog_disconnects = 0

    def emit(self, record: logging.LogRecord) -> None:
        text = record.getMessage()
        if text.startswith("outbox for client") and text.endswith("full"):
            self.outbox_full += 1
        elif "message backlog on the server is full" in text:
            self.backlog_disconnects += 1


class BridgeStats:
    """What the bridge forwarded and who listens; the SDK calls the client hooks from its own threads."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.forwarded: dict[str, int] = {}
        self.subscriptions: dict[int, set[str]] = {}  # client id -> topics
        self.clients_seen: set[int] = set()
        self._changed = False

    def add_topic(self, topic: str) -> None:
        self.forwarded.setdefault(topic, 0)

    def subscribed(self, client: int, topic: str) -> None:
        with self._lock:
            self.clients_seen.add(client)
            self.subscriptions.setdefault(client, set()).add(topic)
            self._changed = True

    def unsubscribed(self, client: int, topic: str) -> None:
        with self._lock:
            topics = self.subscriptions.get(client)
            if topics is not None:
                topics.discard(topic)
                if not topics:
                    del self.subscriptions[client]
            self._changed = True

    def take_changed(self) -> bool:
        """True once after any (un)subscription since the last call."""
        with self._lock:
            changed, self._changed = self._changed, False
            return changed

    def wanted(self) -> set[str]:
        """The topics at least one client is subscribed to."""
        with self._lock:
            return set().union(*self.subscriptions.values())

    def status(self, drops: SdkDropReports, previous_outbox_full: int) -> tuple[bool, str, list[tuple[str, str]]]:
        """(warn, message, key/values) for the bridge's DiagnosticStatus.

        ``warn`` is set when the SDK reported a full outbox since
        ``previous_outbox_full`` (its count at the last status).
        """
        with self._lock:
            subscribed = {c: sorted(t) for c, t in self.subscriptions.items()}
            seen = len(self.clients_seen)
        total = sum(self.forwarded.values())
        warn = drops.outbox_full > previous_outbox_full
        message = ("slow client: messages dropped (SDK outbox of a client full)" if warn
                   else f"{len(subscribed)} subscribed client(s), {len(self.forwarded)} topics")
        values = [("topics", str(len(self.forwarded))),
                  ("messages_forwarded", str(total)),
                  ("subscribed_clients", str(len(subscribed))),
                  ("clients_seen", str(seen)),
                  ("outbox_full_reports", str(drops.outbox_full)),
                  ("backlog_disconnects", str(drops.backlog_disconnects))]
        values += [(f"client{c}.topics", str(len(t))) for c, t in sorted(subscribed.items())]
        return warn, message, values
