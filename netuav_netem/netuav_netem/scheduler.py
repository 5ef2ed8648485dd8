"""Release queue for delayed packets.

The relay core (:mod:`netuav_netem.relay_core`) pushes each held packet
with its release time and pops the due ones, for the relay node's single
release thread (no sleep or timer per message) and for the in-process
simulator on its simulated clock.
"""

from __future__ import annotations

import heapq
import itertools
import math
from typing import Generic, TypeVar

__all__ = ["ReleaseScheduler"]

T = TypeVar("T")


class ReleaseScheduler(Generic[T]):
    """Min-heap of items keyed by ``(release_time_s, insertion order)``.

    Items with equal release times come out in the order they were pushed
    (stable), and the items themselves are never compared.  Not thread-safe:
    guard it with a lock if pushes and pops run in different threads.
    """

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, T]] = []
        self._counter = itertools.count()

    def push(self, release_time_s: float, item: T) -> None:
        """Schedule ``item`` for release at ``release_time_s`` (finite, seconds)."""
        t = float(release_time_s)
        if not math.isfinite(t):
            raise ValueError(f"release_time_s must be finite, got {release_time_s!r}")
        heapq.heappush(self._heap, (t, next(self._counter), item))

    def pop_due(self, now_s: float) -> list[T]:
        """Remove and return all items with ``release_time_s <= now_s``.

        Parameters
        ----------
        now_s : float
            Current time, seconds; ``inf`` releases everything.

        Returns
        -------
        list
            The due items in release order (ties in push order).
        """
        now = float(now_s)
        if math.isnan(now):
            raise ValueError("now_s must not be NaN")
        out: list[T] = []
        heap = self._heap
        while heap and heap[0][0] <= now:
            out.append(heapq.heappop(heap)[2])
        return out

    def next_release_time(self) -> float | None:
        """Earliest pending release time, or ``None`` if empty."""
        return self._heap[0][0] if self._heap else None

    def items(self) -> list[T]:
        """The pending items, in no particular order."""
        return [item for _, _, item in self._heap]

    def clear(self) -> None:
        """Drop all pending items."""
        self._heap.clear()

    def __len__(self) -> int:
        return len(self._heap)

    def __bool__(self) -> bool:
        return bool(self._heap)
