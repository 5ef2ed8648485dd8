"""ROS-free decisions of the recorder: which topics, which QoS.

The recorder node (recorder_node.py) feeds these with what rclpy reports
(topic names, publishers' QoS converted to plain strings/ints); keeping the
logic here lets it be unit-tested without DDS.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from netuav_bag.rosbag2 import INFINITE_DURATION, QosProfile, dump_offered_qos

__all__ = [
    "DEFAULT_TOPIC_PREFIXES",
    "PublisherQos",
    "SubscriptionChoice",
    "choose_subscription_qos",
    "duration_from_ns",
    "load_message_class",
    "offered_qos_string",
    "policy_name",
    "topic_selected",
]

#: What the recorder and the bridge take by default: the fleet's topics (relative: under the node's
#: namespace) and the standard ones every node publishes on (absolute).
DEFAULT_TOPIC_PREFIXES: tuple[str, ...] = ("uav", "ground", "netem", "/diagnostics", "/tf")
_INFINITE_NS = INFINITE_DURATION[0] * 1_000_000_000 + INFINITE_DURATION[1]


def topic_selected(name: str, topics: Iterable[str], prefixes: Iterable[str]) -> bool:
    """True when ``name`` is one of ``topics`` or starts with one of ``prefixes``."""
    if name in set(topics):
        return True
    return any(p and name.startswith(p) for p in prefixes)


def policy_name(policy: object) -> str:
    """rmw ``*_to_str`` name of an rclpy QoS policy enum (``RELIABLE`` -> ``reliable``)."""
    name = getattr(policy, "name", None)
    if name is None:
        name = str(policy)
    name = name.rsplit(".", 1)[-1].lower()
    return name or "unknown"


def duration_from_ns(ns: int | None) -> tuple[int, int]:
    """(sec, nsec) of a duration in ns; infinite (or unset/negative) -> rmw's infinite."""
    if ns is None or ns < 0 or ns >= _INFINITE_NS:
        return INFINITE_DURATION
    return (ns // 1_000_000_000, ns % 1_000_000_000)


@dataclass(frozen=True)
class PublisherQos:
    """A discovered publisher's QoS as plain values (rmw string names, ns)."""

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10
    deadline_ns: int | None = None
    lifespan_ns: int | None = None
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int | None = None
    avoid_ros_namespace_conventions: bool = False

    def to_profile(self) -> QosProfile:
        def pick(value: str, allowed: set[str]) -> str:
            return value if value in allowed else "unknown"

        return QosProfile(
            history=pick(self.history, {"system_default", "keep_last", "keep_all", "unknown"}),
            depth=max(0, int(self.depth)),
            reliability=pick(
                self.reliability, {"system_default", "reliable", "best_effort", "best_available", "unknown"}
            ),
            durability=pick(
                self.durability, {"system_default", "transient_local", "volatile", "best_available", "unknown"}
            ),
            deadline=duration_from_ns(self.deadline_ns),
            lifespan=duration_from_ns(self.lifespan_ns),
            liveliness=pick(
                self.liveliness, {"system_default", "automatic", "manual_by_topic", "best_available", "unknown"}
            ),
            liveliness_lease_duration=duration_from_ns(self.liveliness_lease_duration_ns),
            avoid_ros_namespace_conventions=bool(self.avoid_ros_namespace_conventions),
        )


def offered_qos_string(publishers: Sequence[PublisherQos]) -> str:
    """Channel metadata ``offered_qos_profiles``: one profile per publisher."""
    return dump_offered_qos([p.to_profile() for p in publishers])


@dataclass(frozen=True)
class SubscriptionChoice:
    reliability: str  # "reliable" | "best_effort"
    durability: str  # "transient_local" | "volatile"
    depth: int


def choose_subscription_qos(publishers: Sequence[PublisherQos], depth: int = 1000) -> SubscriptionChoice:
    """rosbag2's adaptation: reliable only if every publisher is, same for transient_local.

    With no publisher known: reliable + volatile (matches reliable and
    best-effort-incompatible publishers the most commonly used way).
    """
    if not publishers:
        return SubscriptionChoice("reliable", "volatile", depth)
    reliable = all(p.reliability == "reliable" for p in publishers)
    transient = all(p.durability == "transient_local" for p in publishers)
    return SubscriptionChoice(
        "reliable" if reliable else "best_effort",
        "transient_local" if transient else "volatile",
        depth,
    )


def load_message_class(type_name: str) -> Any:
    """``pkg/msg/Type`` -> the generated Python message class (imported by name)."""
    parts = type_name.split("/")
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"invalid ROS type name {type_name!r} (expected pkg/msg/Type)")
    pkg, kind, cls = parts
    return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
