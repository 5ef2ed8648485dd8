"""builtin_interfaces/Time as seconds, for the tests' timing checks."""

from __future__ import annotations


def stamp_seconds(t) -> float:
    """Seconds of a builtin_interfaces/Time (``sec`` + ``nanosec``)."""
    return t.sec + t.nanosec * 1e-9
