"""Tests for netuav_netem.trace_delay: replay of a trace, given inline or read from a CSV file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from netuav_common.errors import TraceError
from netuav_netem.trace_delay import TraceDelay

# --------------------------------------------------------------------- trace


def test_trace_indexed_loop_and_hold() -> None:
    rng = np.random.default_rng(0)
    looped = TraceDelay([0.1, 0.2, 0.3])
    assert [looped.sample(0.0, rng) for _ in range(7)] == [0.1, 0.2, 0.3, 0.1, 0.2, 0.3, 0.1]
    held = TraceDelay([0.1, 0.2], loop=False)
    assert [held.sample(0.0, rng) for _ in range(4)] == [0.1, 0.2, 0.2, 0.2]
    assert held.exhausted
    held.reset()
    assert held.sample(0.0, rng) == 0.1 and not held.exhausted
    assert looped.mean_at(0.0) == pytest.approx(0.2)
    assert looped.std_at(0.0) == pytest.approx(float(np.std([0.1, 0.2, 0.3])))


def test_trace_timed_lookup_and_wrap() -> None:
    rng = np.random.default_rng(0)
    d = TraceDelay([0.5, 1.0, 2.0], times_s=[10.0, 11.0, 12.0])  # period 3 s by default
    at = [d.sample(t, rng) for t in (9.0, 10.0, 10.99, 11.0, 12.5, 12.999, 13.0, 14.2)]
    assert at == [0.5, 0.5, 0.5, 1.0, 2.0, 2.0, 0.5, 1.0]
    assert d.mean_at(11.5) == 1.0 and d.std_at(11.5) == 0.0
    nl = TraceDelay([0.5, 1.0], times_s=[0.0, 1.0], loop=False)
    assert nl.mean_at(100.0) == 1.0 and not nl.exhausted  # queries do not mutate
    assert nl.sample(100.0, rng) == 1.0 and nl.exhausted
    custom = TraceDelay([0.5, 1.0], times_s=[0.0, 1.0], period_s=5.0)
    assert custom.sample(4.9, rng) == 1.0 and custom.sample(5.0, rng) == 0.5


def test_trace_validation() -> None:
    with pytest.raises(ValueError, match="at least one"):
        TraceDelay([])
    with pytest.raises(ValueError, match=r"delays_s\[1\] must be >= 0"):
        TraceDelay([0.1, -0.1])
    with pytest.raises(ValueError, match="same length"):
        TraceDelay([0.1, 0.2], times_s=[0.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        TraceDelay([0.1, 0.2], times_s=[1.0, 1.0])
    with pytest.raises(ValueError, match="period_s must be > 0 and >= the trace span"):
        TraceDelay([0.1, 0.2], times_s=[0.0, 2.0], period_s=1.0)
    with pytest.raises(ValueError, match="period_s is only allowed"):
        TraceDelay([0.1], period_s=1.0)


def write(tmp_path: Path, text: str, name: str = "trace.csv") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_trace_from_csv_both_formats(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    single = write(tmp_path, "# measured\ndelay_s\n0.1\n\n0.2  # spike\n# end\n", "a.csv")
    d = TraceDelay.from_csv(single, loop=False)
    assert len(d) == 2 and [d.sample(0.0, rng) for _ in range(3)] == [0.1, 0.2, 0.2]
    assert d.describe()["file"] == str(single)
    timed = write(tmp_path, "time_s, delay_s\n0.0, 0.3\n0.5, 0.4\n", "b.csv")
    t = TraceDelay.from_csv(timed)
    assert t.sample(0.6, rng) == 0.4 and t.sample(0.1, rng) == 0.3


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("delay\n0.1\n", r"trace\.csv: line 1: bad header"),
        ("# c\ndelay_s\n0.1\n-0.2\n", r"trace\.csv: line 4: delay_s must be >= 0, got -0\.2"),
        ("delay_s\nnan\n", r"trace\.csv: line 2: delay_s must be finite"),
        ("delay_s\ninf\n", r"trace\.csv: line 2: delay_s must be finite"),
        ("delay_s\nabc\n", r"trace\.csv: line 2: delay_s 'abc' is not a number"),
        ("time_s,delay_s\n0,0.1\n0,0.2\n", r"trace\.csv: line 3: time_s must be strictly increasing"),
        ("time_s,delay_s\n0,0.1\n1\n", r"trace\.csv: line 3: expected 2 column"),
        ("delay_s\n", r"no data rows"),
        ("# only comments\n", r"no header"),
    ],
)
def test_trace_csv_errors_name_file_and_line(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        TraceDelay.from_csv(write(tmp_path, text))


def test_trace_csv_missing_file(tmp_path: Path) -> None:
    with pytest.raises(TraceError, match="nope.csv: delay trace file not found"):
        TraceDelay.from_csv(tmp_path / "nope.csv")
