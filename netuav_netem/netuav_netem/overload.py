"""Overload guard of one relay link: a bounded arrival rate and a bounded number of held packets.

ROS-free.  A flooding publisher must cost the relay a bounded amount of work
and memory, and only on its own link: each (UAV, direction) has its own
:class:`LinkGuard`, so a flood on one UAV's topic never takes another UAV's
share.  Policy, checked in this order when a packet arrives:

1. ``rate_limit``: a token bucket of ``max_rate`` packets/s with a burst of
   ``max(1, max_rate)`` packets (one second's worth); a packet that finds
   it empty is dropped before the link model sees it (the link's random
   stream is not advanced, so a flood does not change the delays later
   packets draw).
2. ``queue_full``: tail drop when the link already holds ``max_held``
   packets for delayed release.

The guard only decides; the relay core (:mod:`netuav_netem.relay_core`)
counts the drops per reason, the relay reports the counts on
``/diagnostics`` and, to keep a flood off ``netem/records`` as well, records
these drops as counts only (no per-packet DelayRecord).
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["OVERLOAD_REASONS", "LinkGuard", "OverloadLimits"]

#: The drop reasons of :meth:`LinkGuard.admit`, in the order they are checked.
OVERLOAD_REASONS = ("rate_limit", "queue_full")


@dataclass(frozen=True)
class OverloadLimits:
    """Per-link bounds: arrival rate (packets/s) and packets held for release."""

    max_rate: float = 200.0
    max_held: int = 500

    def __post_init__(self) -> None:
        if not self.max_rate > 0.0 or self.max_rate == float("inf"):
            raise ValueError(f"overload.max_rate must be a finite number > 0 (packets/s), got {self.max_rate!r}")
        if isinstance(self.max_held, bool) or not isinstance(self.max_held, int) or self.max_held < 1:
            raise ValueError(f"overload.max_held must be an integer >= 1, got {self.max_held!r}")


@dataclass
class LinkGuard:
    """One link's token bucket; not thread-safe (the relay's arrival thread owns it)."""

    limits: OverloadLimits
    _tokens: float = field(default=-1.0, repr=False)
    _last_s: float | None = field(default=None, repr=False)

    @property
    def burst(self) -> float:
        return max(1.0, self.limits.max_rate)

    def admit(self, now_s: float, held: int) -> str | None:
        """None if the packet arriving at ``now_s``, with ``held`` packets of the link held, may go on.

        Otherwise the reason it is dropped (one of :data:`OVERLOAD_REASONS`).
        """
        if self._last_s is None:
            self._tokens = self.burst
        elif now_s > self._last_s:
            self._tokens = min(self.burst, self._tokens + (now_s - self._last_s) * self.limits.max_rate)
        # A clock that went backwards refills nothing: the bucket just restarts from now.
        self._last_s = now_s
        if self._tokens < 1.0:
            return "rate_limit"
        self._tokens -= 1.0
        if held >= self.limits.max_held:
            return "queue_full"
        return None
