"""Topic discovery shared by the recorder and the Foxglove bridge (the rclpy side).

:class:`TopicDiscovery` polls ``get_topic_names_and_types()``, keeps the
topics :func:`~netuav_bag.recording.topic_selected` picks, waits for a
publisher (its QoS decides the subscription's), and hands each new topic to a
callback as a :class:`DiscoveredTopic`: its message class, the full
``ros2msg`` definition and RIHS01 hash rosbag2 writes into bags, the
publishers' QoS and the subscription QoS (rosbag2's adaptation, see
:func:`~netuav_bag.recording.choose_subscription_qos`).  The decisions are in
the ROS-free :mod:`netuav_bag.recording` and :mod:`netuav_bag.msg_definitions`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from netuav_bag.msg_definitions import message_definition, type_hash
from netuav_bag.recording import (
    PublisherQos,
    choose_subscription_qos,
    load_message_class,
    policy_name,
    topic_selected,
)

__all__ = ["DiscoveredTopic", "TopicDiscovery", "publisher_qos"]


def _duration_ns(d: Any) -> int | None:
    try:
        return int(d.nanoseconds)
    except (AttributeError, TypeError, ValueError):
        return None


def publisher_qos(profile: Any) -> PublisherQos:
    """rclpy QoSProfile of a discovered publisher -> plain values."""
    return PublisherQos(
        reliability=policy_name(profile.reliability),
        durability=policy_name(profile.durability),
        history=policy_name(profile.history),
        depth=int(profile.depth),
        deadline_ns=_duration_ns(profile.deadline),
        lifespan_ns=_duration_ns(profile.lifespan),
        liveliness=policy_name(profile.liveliness),
        liveliness_lease_duration_ns=_duration_ns(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


@dataclass(frozen=True)
class DiscoveredTopic:
    """A topic ready to subscribe raw: what the recorder writes as its schema and channel."""

    name: str
    type_name: str
    msg_class: Any
    definition: str
    type_hash: str
    publishers: tuple[PublisherQos, ...]
    reliability: str  # "reliable" | "best_effort"
    durability: str  # "transient_local" | "volatile"
    qos: QoSProfile


class TopicDiscovery:
    """Finds new topics on each :meth:`poll` and calls ``on_topic`` once per topic.

    A topic with several types, or whose type is not installed, is warned
    about once and ignored.
    """

    def __init__(self, node: Node, topics: Sequence[str], prefixes: Sequence[str], qos_depth: int,
                 keep_all: bool, on_topic: Callable[[DiscoveredTopic], None]) -> None:
        self.node = node
        self.topics: list[str] = []
        self.prefixes: list[str] = []
        self.set_filter(topics, prefixes)
        self.qos_depth = qos_depth
        self.keep_all = keep_all
        self.on_topic = on_topic
        self.known: set[str] = set()
        self.ignored: set[str] = set()

    def set_filter(self, topics: Sequence[str], prefixes: Sequence[str]) -> None:
        """Which topics to find; already known topics stay known (the caller drops what no longer matches)."""
        # Relative names (e.g. the default prefixes ``uav``, ``ground``) are the node's namespace's.
        self.topics = [self.node.resolve_topic_name(t) for t in topics]
        self.prefixes = [p if p.startswith("/") else self.node.resolve_topic_name(p) for p in prefixes]

    def selected(self, name: str) -> bool:
        return topic_selected(name, self.topics, self.prefixes)

    def poll(self) -> None:
        for name, types in self.node.get_topic_names_and_types():
            if name in self.known or name in self.ignored:
                continue
            if not self.selected(name):
                continue
            found = self._inspect(name, list(types))
            if found is not None:
                self.known.add(name)
                self.on_topic(found)

    def _inspect(self, name: str, types: list[str]) -> DiscoveredTopic | None:
        log = self.node.get_logger()
        if len(types) != 1:
            log.warning(f"ignoring {name}: it has several types {types}")
            self.ignored.add(name)
            return None
        type_name = types[0]
        infos = self.node.get_publishers_info_by_topic(name)
        if not infos:
            return None  # subscribers only so far: wait for a publisher (its QoS)
        try:
            msg_class = load_message_class(type_name)
            definition = message_definition(type_name)
            rihs = type_hash(type_name)
        except (ImportError, AttributeError, LookupError, ValueError) as exc:
            log.warning(f"ignoring {name} [{type_name}]: {exc}")
            self.ignored.add(name)
            return None
        pubs = tuple(publisher_qos(i.qos_profile) for i in infos)
        choice = choose_subscription_qos(pubs, self.qos_depth)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_ALL if self.keep_all else HistoryPolicy.KEEP_LAST,
            depth=choice.depth,
            reliability=ReliabilityPolicy.RELIABLE
            if choice.reliability == "reliable"
            else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL
            if choice.durability == "transient_local"
            else DurabilityPolicy.VOLATILE,
        )
        return DiscoveredTopic(name, type_name, msg_class, definition, rihs, pubs, choice.reliability,
                               choice.durability, qos)
