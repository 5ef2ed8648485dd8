"""Tests of the uplink input buffer (paper Sec. II-B).

Expected values are computed by hand: index = floor(tau / T + 1/2) + 1 with
halves rounding up, T = 0.1 s unless stated.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from netuav_vehicle.input_buffer import BufferOutput, InputBuffer, delay_steps

# Row j (1-based) of the test sequence is (j / 10, -j / 10): the applied value
# tells which element was used independently of the reported index.
SEQ5 = np.array([[0.1, -0.1], [0.2, -0.2], [0.3, -0.3], [0.4, -0.4], [0.5, -0.5]])


# (delay [s], period [s], expected delay_steps) -- hand-computed nearest integer.
DELAY_TABLE = [
    (0.0, 0.1, 0),
    (0.04, 0.1, 0),
    (0.049, 0.1, 0),
    (0.05, 0.1, 1),  # exact half rounds up (Python's round(0.5) would give 0)
    (0.149, 0.1, 1),
    (0.15, 0.1, 2),  # 0.15 / 0.1 == 1.4999999999999998 in binary
    (0.25, 0.1, 3),  # round(2.5) == 2 (banker's); we want 3
    (0.35, 0.1, 4),  # 0.35 / 0.1 == 3.4999999999999996
    (0.7, 0.1, 7),
    (1.5, 0.1, 15),
    (0.024, 0.05, 0),
    (0.025, 0.05, 1),
    (0.075, 0.05, 2),
    (1.0, 0.25, 4),
    (1.125, 0.25, 5),
]


@pytest.mark.parametrize(("delay", "period", "expected"), DELAY_TABLE)
def test_delay_steps_table(delay: float, period: float, expected: int) -> None:
    assert delay_steps(delay, period) == expected


@pytest.mark.parametrize(
    ("delay", "period", "word"),
    [
        (-0.01, 0.1, "delay_s"),
        (math.nan, 0.1, "delay_s"),
        (math.inf, 0.1, "delay_s"),
        (0.1, 0.0, "control_period"),
        (0.1, -0.1, "control_period"),
        (0.1, math.nan, "control_period"),
    ],
)
def test_delay_steps_rejects_bad_arguments(delay: float, period: float, word: str) -> None:
    with pytest.raises(ValueError, match=word):
        delay_steps(delay, period)


# (sequence stamp, now, expected 1-based index); 0 means failsafe.
SELECT_TABLE = [
    (0.0, 0.0, 1),
    (0.0, 0.04, 1),
    (0.0, 0.05, 2),
    (0.0, 0.149, 2),
    (0.0, 0.15, 3),
    (0.2, 0.35, 3),  # now - stamp == 0.14999999999999997
    (10.0, 10.15, 3),  # now - stamp == 0.15000000000000036
    (0.0, 0.249, 3),
    (0.0, 0.25, 4),
    (0.0, 0.3, 4),
    (0.0, 0.449, 5),
    (0.0, 0.4, 5),
    (0.0, 0.45, 0),  # would be element 6 of 5: ran past the end
    (0.0, 2.0, 0),
    (1.0, 0.9995, 1),  # 0.5 ms in the future: within clock tolerance
    (1.0, 0.99, 0),  # 10 ms in the future: failsafe
]


@pytest.mark.parametrize(("stamp", "now", "expected"), SELECT_TABLE)
def test_select_table(stamp: float, now: float, expected: int) -> None:
    buf = InputBuffer(control_period=0.1)
    assert buf.offer(stamp, SEQ5, seq=7)
    out = buf.select(now)
    assert isinstance(out, BufferOutput)
    assert out.index == expected
    if expected == 0:
        assert out.failsafe
        assert out.input == (0.0, 0.0)
    else:
        assert not out.failsafe
        assert out.input == pytest.approx((expected / 10, -expected / 10))
        assert out.seq == 7
        assert out.reason == "ok"
    assert out.sequence_stamp == stamp
    assert out.uplink_delay_s == pytest.approx(now - stamp)


def test_failsafe_reasons() -> None:
    buf = InputBuffer()
    out = buf.select(3.0)
    assert out.failsafe and out.index == 0 and out.input == (0.0, 0.0)
    assert out.reason == "no_sequence"
    assert math.isnan(out.uplink_delay_s) and math.isnan(out.sequence_stamp)
    buf.offer(3.0, SEQ5)
    assert buf.select(3.6).reason == "exhausted"
    assert buf.select(2.5).reason == "future_stamp"
    assert buf.failsafe_count == 3


def test_running_past_end_walks_the_sequence_then_fails_safe() -> None:
    buf = InputBuffer(control_period=0.1)
    buf.offer(5.0, SEQ5)
    indices = [buf.select(5.0 + 0.1 * k).index for k in range(8)]
    # Ticks at exact multiples of the period: elements 1..5, then failsafe.
    assert indices == [1, 2, 3, 4, 5, 0, 0, 0]


def test_newest_stamp_wins_with_reordered_arrivals() -> None:
    buf = InputBuffer()
    a = np.full((5, 2), 0.1)
    b = np.full((5, 2), 0.2)
    c = np.full((5, 2), 0.3)
    # Sent at 1.0, 1.1, 1.2; arrive in the order 1.1, 1.0, 1.2, 1.1.
    assert buf.offer(1.1, b, seq=2) is True
    assert buf.offer(1.0, a, seq=1) is False  # older, arrived late
    assert buf.select(1.1).input == (0.2, 0.2)
    assert buf.offer(1.2, c, seq=3) is True
    assert buf.offer(1.1, b, seq=2) is False
    out = buf.select(1.2)
    assert out.input == (0.3, 0.3) and out.seq == 3 and out.sequence_stamp == 1.2
    assert buf.accepted_count == 2
    assert buf.rejected_stale_count == 2
    assert buf.rejected_count == 2


def test_equal_stamp_duplicate_rejected() -> None:
    buf = InputBuffer()
    assert buf.offer(2.0, SEQ5, seq=1)
    other = np.zeros((5, 2))
    assert buf.offer(2.0, other, seq=1) is False
    assert buf.select(2.0).input == (0.1, -0.1)  # still the first copy
    assert buf.accepted_count == 1 and buf.rejected_stale_count == 1


def test_held_sequence_is_a_copy() -> None:
    buf = InputBuffer()
    seq = SEQ5.copy()
    buf.offer(0.0, seq)
    seq[:] = 9.0  # the sender reuses its array
    assert buf.select(0.0).input == (0.1, -0.1)
    np.testing.assert_array_equal(buf.sequence, SEQ5)


@pytest.mark.parametrize(
    ("stamp", "inputs"),
    [
        (0.0, np.array([[0.1, math.nan]])),
        (0.0, np.array([[math.inf, 0.0]])),
        (math.nan, SEQ5),
        (math.inf, SEQ5),
        (0.0, np.zeros(2)),
        (0.0, np.zeros((3, 3))),
        (0.0, np.zeros((0, 2))),
        (0.0, "abc"),
    ],
)
def test_invalid_offers_raise_and_keep_state(stamp: float, inputs: object) -> None:
    buf = InputBuffer()
    buf.offer(-1.0, SEQ5)
    with pytest.raises(ValueError):
        buf.offer(stamp, inputs)  # type: ignore[arg-type]
    assert buf.latest_stamp == -1.0
    assert buf.rejected_invalid_count == 1
    assert buf.accepted_count == 1


def test_expected_length_enforced() -> None:
    buf = InputBuffer(expected_length=5)
    with pytest.raises(ValueError, match="expected_length"):
        buf.offer(0.0, np.zeros((4, 2)))
    assert buf.offer(0.0, SEQ5)
    assert buf.sequence_length == 5


@pytest.mark.parametrize(
    "kwargs",
    [
        {"control_period": 0.0},
        {"control_period": math.nan},
        {"expected_length": 0},
        {"expected_length": 2.5},
        {"clock_tolerance_s": -1.0},
    ],
)
def test_constructor_validation(kwargs: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        InputBuffer(**kwargs)  # type: ignore[arg-type]


def test_select_rejects_non_finite_now() -> None:
    buf = InputBuffer()
    buf.offer(0.0, SEQ5)
    with pytest.raises(ValueError, match="now_s"):
        buf.select(math.nan)


def test_other_period_indexing() -> None:
    # 20 Hz buffer: tau = 0.125 s = 2.5 periods -> element 4 (half rounds up).
    buf = InputBuffer(control_period=0.05)
    buf.offer(0.0, SEQ5)
    assert buf.select(0.125).index == 4
    assert buf.select(0.124).index == 3
