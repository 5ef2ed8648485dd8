"""ROS-free logic of the player: options, topic selection, remapping, QoS, timing.

Used by player_node.py; unit-tested in netuav_bag/test/test_playback.py.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "Pacer",
    "PlaybackQos",
    "parse_remap",
    "parse_remaps",
    "playback_qos",
    "recorded_policy",
    "remap_topic",
    "select_topics",
    "split_ros_args",
]


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """``(own args, ROS args)``: ROS args are ``--ros-args ...`` up to ``--`` or the end.

    Unlike rclpy's ``remove_ros_args`` this keeps ``/old:=/new`` outside
    ``--ros-args`` (the player's ``--remap`` values) as the player's own.
    """
    own: list[str] = []
    ros: list[str] = []
    in_ros = False
    for arg in argv:
        if arg == "--ros-args":
            in_ros = True
            ros.append(arg)
        elif in_ros and arg == "--":
            in_ros = False
        elif in_ros:
            ros.append(arg)
        else:
            own.append(arg)
    return own, ros


def parse_remap(text: str) -> tuple[str, str]:
    """``"/old:=/new"`` -> ``("/old", "/new")``; ValueError otherwise."""
    old, sep, new = text.partition(":=")
    old, new = old.strip(), new.strip()
    if not sep or not old or not new:
        raise ValueError(f"remap {text!r} is not of the form /old:=/new")
    for name in (old, new):
        if not name.startswith("/"):
            raise ValueError(f"remap {text!r}: topic names must be absolute (start with '/')")
    return old, new


def parse_remaps(items: Iterable[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        old, new = parse_remap(item)
        if old in out and out[old] != new:
            raise ValueError(f"topic {old!r} remapped twice ({out[old]!r} and {new!r})")
        out[old] = new
    return out


def remap_topic(name: str, remaps: Mapping[str, str]) -> str:
    return remaps.get(name, name)


def select_topics(available: Iterable[str], wanted: Sequence[str] | None) -> tuple[list[str], list[str]]:
    """``(selected, missing)``: all of ``available`` when ``wanted`` is None/empty."""
    avail = list(available)
    if not wanted:
        return sorted(avail), []
    present = set(avail)
    selected = [t for t in dict.fromkeys(wanted) if t in present]
    missing = [t for t in dict.fromkeys(wanted) if t not in present]
    return selected, missing


@dataclass(frozen=True)
class PlaybackQos:
    reliability: str  # "reliable" | "best_effort"
    durability: str  # "transient_local" | "volatile"
    history: str  # "keep_last" | "keep_all"
    depth: int


#: rmw's enum values, as rosbag2 before metadata version 9 (Humble, Iron) wrote them: ``(int)p.reliability``.
_RMW_ENUMS: dict[str, dict[int, str]] = {
    "reliability": {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"},
    "durability": {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"},
    "history": {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"},
}


def recorded_policy(profile: Mapping[str, Any], policy: str) -> str:
    """A recorded profile's ``policy`` as a name, whether written as a name (v9+) or an rmw integer (pre-v9)."""
    value = profile.get(policy, "")
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int) or (isinstance(value, str) and value.isdigit()):
        return _RMW_ENUMS[policy].get(int(value), "unknown")
    return str(value)


def playback_qos(profiles: Sequence[Mapping[str, Any]], default_depth: int = 10) -> PlaybackQos:
    """Publisher QoS matching the recorded offered profiles.

    Reliable / transient-local only if every recorded publisher offered it
    (so every subscriber that matched a recorded publisher matches the
    player); depth = the largest recorded depth (>= 1), ``default_depth``
    when unknown (0); keep_all if any publisher kept all.
    """
    if not profiles:
        return PlaybackQos("reliable", "volatile", "keep_last", default_depth)
    reliable = all(recorded_policy(p, "reliability") == "reliable" for p in profiles)
    transient = all(recorded_policy(p, "durability") == "transient_local" for p in profiles)
    keep_all = any(recorded_policy(p, "history") == "keep_all" for p in profiles)
    depths = [int(p.get("depth", 0) or 0) for p in profiles]
    depth = max(depths) if depths and max(depths) > 0 else default_depth
    return PlaybackQos(
        "reliable" if reliable else "best_effort",
        "transient_local" if transient else "volatile",
        "keep_all" if keep_all else "keep_last",
        depth,
    )


class Pacer:
    """Due times of bag messages against a monotonic clock, without drift.

    A message logged at ``log_ns`` is due at ``start + (log_ns - base_ns) /
    rate / 1e9`` seconds of the monotonic clock, where ``start`` is the
    clock reading of ``begin()``; lateness never accumulates because every
    due time is computed from the fixed start, not from the previous send.
    """

    def __init__(
        self,
        rate: float,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        max_sleep: float = 0.05,
    ) -> None:
        if not rate > 0:
            raise ValueError(f"rate must be > 0, not {rate!r}")
        self.rate = float(rate)
        self._clock = clock
        self._sleep = sleep
        self._max_sleep = max_sleep
        self._start: float | None = None
        self._base_ns = 0

    def begin(self, base_ns: int) -> None:
        self._base_ns = int(base_ns)
        self._start = self._clock()

    def due(self, log_ns: int) -> float:
        if self._start is None:
            raise RuntimeError("Pacer.begin() was not called")
        return self._start + (int(log_ns) - self._base_ns) / 1e9 / self.rate

    def bag_time_ns(self) -> int:
        """The bag time now (inverse of :meth:`due`): what a /clock publisher sends."""
        if self._start is None:
            raise RuntimeError("Pacer.begin() was not called")
        return self._base_ns + int((self._clock() - self._start) * self.rate * 1e9)

    def wait_until_due(self, log_ns: int, stop: Callable[[], bool] = lambda: False) -> bool:
        """Sleep until ``log_ns`` is due; False when ``stop()`` became true first."""
        target = self.due(log_ns)
        while True:
            if stop():
                return False
            remaining = target - self._clock()
            if remaining <= 0:
                return True
            self._sleep(min(remaining, self._max_sleep))
