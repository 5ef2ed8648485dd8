"""QoS profiles as rosbag2 stores them (version-9 policy strings, rmw's infinite durations)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import yaml

from .layout import INFINITE_DURATION
from .yaml_text import yaml_dump

_HISTORY = {"system_default", "keep_last", "keep_all", "unknown"}
_RELIABILITY = {"system_default", "reliable", "best_effort", "best_available", "unknown"}
_DURABILITY = {"system_default", "transient_local", "volatile", "best_available", "unknown"}
_LIVELINESS = {"system_default", "automatic", "manual_by_topic", "best_available", "unknown"}


def _duration(value: tuple[int, int]) -> dict[str, int]:
    sec, nsec = value
    return {"sec": int(sec), "nsec": int(nsec)}


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile as rosbag2 (metadata version 9) stores it."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = INFINITE_DURATION
    lifespan: tuple[int, int] = INFINITE_DURATION
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = INFINITE_DURATION
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (
            ("history", _HISTORY),
            ("reliability", _RELIABILITY),
            ("durability", _DURABILITY),
            ("liveliness", _LIVELINESS),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"QoS {name} {value!r} not one of {sorted(allowed)}")
        if self.depth < 0:
            raise ValueError("QoS depth must be >= 0")

    def to_dict(self) -> dict[str, Any]:
        """Key order of rosbag2_storage/src/rosbag2_storage/qos.cpp."""
        return {
            "history": self.history,
            "depth": int(self.depth),
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration(self.deadline),
            "lifespan": _duration(self.lifespan),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration(self.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }


def dump_offered_qos(profiles: Iterable[QosProfile | dict[str, Any]]) -> str:
    """Serialize a list of profiles like ``rosbag2_storage::serialize_rclcpp_qos_vector``."""
    items = [p.to_dict() if isinstance(p, QosProfile) else dict(p) for p in profiles]
    return yaml_dump(items)


def offered_qos_yaml(
    reliability: str = "reliable",
    durability: str = "volatile",
    history: str = "keep_last",
    depth: int = 10,
    *,
    deadline: tuple[int, int] = INFINITE_DURATION,
    lifespan: tuple[int, int] = INFINITE_DURATION,
    liveliness: str = "automatic",
    liveliness_lease_duration: tuple[int, int] = INFINITE_DURATION,
    avoid_ros_namespace_conventions: bool = False,
) -> str:
    """The channel-metadata ``offered_qos_profiles`` string for one publisher."""
    return dump_offered_qos(
        [
            QosProfile(
                history=history,
                depth=depth,
                reliability=reliability,
                durability=durability,
                deadline=deadline,
                lifespan=lifespan,
                liveliness=liveliness,
                liveliness_lease_duration=liveliness_lease_duration,
                avoid_ros_namespace_conventions=avoid_ros_namespace_conventions,
            )
        ]
    )


def parse_offered_qos(text: str) -> list[dict[str, Any]]:
    """Parse an ``offered_qos_profiles`` string; ``[]`` for empty or malformed."""
    if not text:
        return []
    try:
        data = yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError):  # RecursionError: nested deeper than the parser's stack
        return []
    return [d for d in data if isinstance(d, dict)] if isinstance(data, list) else []
