"""Counting dropped messages per reason, with a rate-limited warning per reason.

rclpy's ``throttle_duration_sec`` throttles per call site, so one frequent
reason would hide every other; this throttles each reason on its own.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable

__all__ = ["RejectLog"]


class RejectLog:
    """Counts per reason; warns at most once per reason per ``period_s``.

    Parameters
    ----------
    warn : callable
        ``warn(text)``, e.g. a node logger's ``warning``.
    period_s : float
        Least time between two warnings about the same reason, s (of the
        clock the caller passes to :meth:`reject`).
    """

    def __init__(self, warn: Callable[[str], object], period_s: float) -> None:
        self.counts: Counter[str] = Counter()
        self._warn = warn
        self._period_s = period_s
        self._warned_at: dict[str, float] = {}

    def reject(self, reason: str, now_s: float, text: Callable[[], str]) -> None:
        """Count one drop for ``reason``; warn with ``text()`` unless that reason warned recently."""
        self.counts[reason] += 1
        if now_s - self._warned_at.get(reason, -math.inf) >= self._period_s:
            self._warned_at[reason] = now_s
            self._warn(text())

    def total(self, excluding: tuple[str, ...] = ()) -> int:
        """Drops over every reason but ``excluding``."""
        return int(sum(v for k, v in self.counts.items() if k not in excluding))

    def nonzero(self) -> dict[str, int]:
        """Reasons with drops, sorted by name."""
        return {k: v for k, v in sorted(self.counts.items()) if v}
