"""The relay's per-link overload guard: rate bound and held-packet bound."""

from __future__ import annotations

import pytest

from netuav_netem.overload import LinkGuard, OverloadLimits


def test_rate_bound_admits_burst_then_the_rate() -> None:
    guard = LinkGuard(OverloadLimits(max_rate=100.0, max_held=10_000))
    # 5,000 packets/s for 2 s: 100 (the burst) + 100/s * 2 s pass, the rest is rate_limit.
    reasons = [guard.admit(i / 5000.0, held=0) for i in range(10_000)]
    admitted = reasons.count(None)
    assert 295 <= admitted <= 301
    assert reasons.count("rate_limit") == 10_000 - admitted


def test_normal_traffic_never_dropped() -> None:
    guard = LinkGuard(OverloadLimits(max_rate=200.0, max_held=500))
    assert all(guard.admit(0.1 * i, held=0) is None for i in range(1000))  # 10 Hz for 100 s


def test_held_bound_is_tail_drop() -> None:
    guard = LinkGuard(OverloadLimits(max_rate=1e6, max_held=3))
    results = []
    held = 0
    for i in range(5):
        reason = guard.admit(i * 1e-3, held)
        results.append(reason)
        if reason is None:
            held += 1  # the relay core counts a packet held until its release
    assert results == [None, None, None, "queue_full", "queue_full"]
    assert guard.admit(0.01, held - 1) is None  # one released: the next one fits again


def test_clock_going_backwards_refills_nothing() -> None:
    guard = LinkGuard(OverloadLimits(max_rate=2.0, max_held=100))
    assert [guard.admit(10.0, 0) for _ in range(3)] == [None, None, "rate_limit"]
    assert guard.admit(5.0, 0) == "rate_limit"  # jumped back: no tokens from the jump
    assert guard.admit(5.6, 0) is None  # then the rate from the new time on


@pytest.mark.parametrize("kwargs", [{"max_rate": 0.0}, {"max_rate": float("nan")}, {"max_rate": float("inf")},
                                    {"max_held": 0}, {"max_held": 2.5}, {"max_held": True}])
def test_invalid_limits_name_the_parameter(kwargs) -> None:
    with pytest.raises(ValueError, match="overload.max_"):
        OverloadLimits(**kwargs)
