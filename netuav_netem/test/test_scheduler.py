"""Tests for netuav_netem.scheduler.ReleaseScheduler."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netuav_netem.scheduler import ReleaseScheduler


def test_empty() -> None:
    s: ReleaseScheduler[str] = ReleaseScheduler()
    assert len(s) == 0 and not s
    assert s.next_release_time() is None
    assert s.pop_due(1e9) == []


def test_ties_keep_push_order() -> None:
    s: ReleaseScheduler[str] = ReleaseScheduler()
    for name in ["a", "b", "c"]:
        s.push(1.0, name)
    s.push(0.5, "first")
    s.push(1.0, "d")
    assert s.pop_due(1.0) == ["first", "a", "b", "c", "d"]


def test_pop_due_boundaries() -> None:
    s: ReleaseScheduler[int] = ReleaseScheduler()
    s.push(2.0, 2)
    s.push(1.0, 1)
    s.push(3.0, 3)
    assert s.next_release_time() == 1.0
    assert s.pop_due(0.999) == []
    assert s.pop_due(1.0) == [1]  # release_time == now is due
    assert s.next_release_time() == 2.0 and len(s) == 2
    assert s.pop_due(2.9999) == [2]
    assert s.pop_due(math.inf) == [3]
    assert len(s) == 0


def test_interleaved_push_and_pop() -> None:
    s: ReleaseScheduler[str] = ReleaseScheduler()
    s.push(5.0, "late")
    s.push(1.0, "early")
    assert s.pop_due(2.0) == ["early"]
    s.push(1.5, "past")  # already overdue when pushed: released at the next pop
    s.push(4.0, "mid")
    assert s.next_release_time() == 1.5
    assert s.pop_due(2.0) == ["past"]
    assert s.pop_due(10.0) == ["mid", "late"]


def test_items_are_never_compared() -> None:
    class Opaque:
        def __lt__(self, other: object) -> bool:
            raise AssertionError("items must not be compared")

    s: ReleaseScheduler[Opaque] = ReleaseScheduler()
    items = [Opaque() for _ in range(10)]
    for it in items:
        s.push(1.0, it)
    assert s.pop_due(1.0) == items


def test_large_random_sequence_matches_sorted() -> None:
    rng = np.random.default_rng(123)
    # Coarse times so there are many ties; oracle: sort by (time, push index).
    pushed = [(float(t), i) for i, t in enumerate(np.round(rng.uniform(0.0, 100.0, 20_000), 1))]
    s: ReleaseScheduler[int] = ReleaseScheduler()
    for t, i in pushed:
        s.push(t, i)
    oracle = [i for _, i in sorted(pushed)]
    # Drain in random steps: the concatenation must equal the oracle and each
    # step must release exactly the items with time <= now.
    out: list[int] = []
    for now in np.sort(rng.uniform(0.0, 100.0, 50)):
        due = s.pop_due(float(now))
        assert len(due) == sum(1 for t, _ in pushed if t <= now) - len(out)
        out.extend(due)
    out.extend(s.pop_due(math.inf))
    assert out == oracle and len(s) == 0


def test_interleaved_random_pops_each_sorted() -> None:
    rng = np.random.default_rng(7)
    s: ReleaseScheduler[int] = ReleaseScheduler()
    pending: list[tuple[float, int]] = []
    now = 0.0
    counter = 0
    for _ in range(2000):
        for _ in range(int(rng.integers(0, 5))):
            t = float(np.round(now + rng.uniform(-0.5, 2.0), 1))  # some already overdue
            s.push(t, counter)
            pending.append((t, counter))
            counter += 1
        now += float(rng.uniform(0.0, 0.5))
        expected = sorted(p for p in pending if p[0] <= now)
        pending = [p for p in pending if p[0] > now]
        assert s.pop_due(now) == [i for _, i in expected]
        assert len(s) == len(pending)
        nxt = s.next_release_time()
        assert nxt == (min(p[0] for p in pending) if pending else None)


def test_validation_and_clear() -> None:
    s: ReleaseScheduler[int] = ReleaseScheduler()
    with pytest.raises(ValueError, match="release_time_s must be finite"):
        s.push(math.nan, 1)
    with pytest.raises(ValueError, match="release_time_s must be finite"):
        s.push(math.inf, 1)
    with pytest.raises(ValueError, match="now_s must not be NaN"):
        s.pop_due(math.nan)
    s.push(1.0, 1)
    s.clear()
    assert len(s) == 0 and s.next_release_time() is None


def test_items_lists_what_is_pending() -> None:
    from netuav_netem.scheduler import ReleaseScheduler

    s: ReleaseScheduler[str] = ReleaseScheduler()
    for t, name in ((100.5, "b"), (100.2, "a"), (100.5, "c"), (101.0, "d")):
        s.push(t, name)
    assert sorted(s.items()) == ["a", "b", "c", "d"]
    assert s.pop_due(100.5) == ["a", "b", "c"]
    assert s.items() == ["d"]
