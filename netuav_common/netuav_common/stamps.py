"""ROS time stamps (``builtin_interfaces/Time`` and kin) to and from numbers.

Duck-typed on ``sec`` / ``nanosec``, so this module needs no ROS import and
every message with a stamp goes through the same conversion.
"""

from __future__ import annotations

import math
from typing import Any, TypeVar

__all__ = ["set_stamp", "stamp_ns", "stamp_seconds", "seconds_to_ns"]

StampT = TypeVar("StampT")

_NS_PER_S = 1_000_000_000


def seconds_to_ns(t: float) -> int:
    """``t`` seconds as integer nanoseconds, rounded to the nearest."""
    if not math.isfinite(t):
        raise ValueError(f"a stamp must be finite, got {t!r}")
    return int(round(t * 1e9))


def set_stamp(stamp: StampT, ns: int) -> StampT:
    """Fill ``stamp.sec`` / ``stamp.nanosec`` from ``ns`` nanoseconds (floor division) and return it."""
    stamp.sec, stamp.nanosec = divmod(int(ns), _NS_PER_S)  # type: ignore[attr-defined]
    return stamp


def stamp_seconds(stamp: Any) -> float:
    """A stamp's time, s."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_ns(stamp: Any) -> int:
    """A stamp's time in integer nanoseconds (exact, unlike :func:`stamp_seconds`)."""
    return int(stamp.sec) * _NS_PER_S + int(stamp.nanosec)
