"""Replay of measured one-way delays: :class:`TraceDelay` and its CSV reader.

A trace is deterministic (it ignores the random generator it is handed) and,
without time stamps, stateful: use one instance per link direction.  All
times and delays are in seconds.
"""

from __future__ import annotations

import bisect
import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from netuav_common.errors import TraceError
from netuav_common.validation import finite_float, nonneg_float, strict_bool

from .delay_models import DelayModel

__all__ = ["TraceDelay"]

#: A trace row is two numbers; a longer line is refused before more of it is read.
_MAX_TRACE_LINE = 4096


def _trace_row(cells: list[str], header: list[str], line: str, p: Path, lineno: int) -> tuple[float | None, float]:
    """One data row of a trace CSV: ``(time_s or None, delay_s)``, or a :class:`TraceError` naming the line."""
    if len(cells) != len(header):
        raise TraceError(f"expected {len(header)} column(s) {header!r}, got {len(cells)}: {line!r}", p,
                         f"line {lineno}")
    values: list[float] = []
    for name, cell in zip(header, cells):
        try:
            v = float(cell)
        except ValueError:
            raise TraceError(f"{name} {cell!r} is not a number", p, f"line {lineno}") from None
        if not math.isfinite(v):
            raise TraceError(f"{name} must be finite, got {cell!r}", p, f"line {lineno}")
        values.append(v)
    if values[-1] < 0.0:
        raise TraceError(f"delay_s must be >= 0, got {values[-1]!r}", p, f"line {lineno}")
    return (values[0] if len(values) == 2 else None), values[-1]


class TraceDelay(DelayModel):
    """Replay of measured one-way delays.

    Two modes:

    * ``times_s is None``: consecutive packets take consecutive trace values
      (the model is stateful; :meth:`reset` rewinds it).
    * with ``times_s``: the delay of a packet sent at ``t`` is the trace value
      at the last trace time ``<= t`` (sample-and-hold).  Send times before
      the first trace time use the first value.

    With ``loop=True`` the trace repeats: in indexed mode the index wraps; in
    timed mode time wraps with period ``period_s`` (default: trace span plus
    the mean sample spacing, so the last value is held for one typical
    interval).  With ``loop=False`` the last value is held once the trace is
    exhausted (:attr:`exhausted` tells whether that has happened).

    The randomness argument of :meth:`sample` is unused: a trace is
    deterministic.

    Parameters
    ----------
    delays_s : sequence of float
        Delays in seconds, finite and ``>= 0``; at least one value.
    times_s : sequence of float, optional
        Trace timestamps in seconds, finite and strictly increasing, same
        length as ``delays_s``.
    loop : bool, default True
        Repeat the trace when it runs out.
    period_s : float, optional
        Loop period for timed traces; must be ``>= times_s[-1] - times_s[0]``
        and ``> 0``.
    source : str, optional
        Where the trace came from (file name), reported by :meth:`describe`.
    """

    def __init__(
        self,
        delays_s: Sequence[float],
        times_s: Sequence[float] | None = None,
        loop: bool = True,
        period_s: float | None = None,
        source: str | None = None,
    ) -> None:
        delays = [nonneg_float(v, f"delays_s[{i}]") for i, v in enumerate(delays_s)]
        if not delays:
            raise ValueError("delays_s must contain at least one value")
        self._delays = delays
        self.loop = strict_bool(loop, "loop")
        self.source = source
        self._times: list[float] | None = None
        self._period: float | None = None
        if times_s is not None:
            times = [finite_float(v, f"times_s[{i}]") for i, v in enumerate(times_s)]
            if len(times) != len(delays):
                raise ValueError(f"times_s must have the same length as delays_s ({len(delays)}), got {len(times)}")
            for i in range(1, len(times)):
                if times[i] <= times[i - 1]:
                    raise ValueError(
                        f"times_s must be strictly increasing, got times_s[{i}]="
                        f"{times[i]!r} after times_s[{i - 1}]={times[i - 1]!r}"
                    )
            span = times[-1] - times[0]
            if period_s is None:
                period = span + (span / (len(times) - 1) if len(times) > 1 else 1.0)
            else:
                period = finite_float(period_s, "period_s")
                if period <= 0.0 or period < span:
                    raise ValueError(f"period_s must be > 0 and >= the trace span {span!r}, got {period!r}")
            self._times = times
            self._period = period
        elif period_s is not None:
            raise ValueError("period_s is only allowed together with times_s")
        self._index = 0
        self.exhausted = False
        arr = np.asarray(delays)
        self._mean = float(arr.mean())
        self._std = float(arr.std())

    @classmethod
    def from_csv(cls, path: str | Path, loop: bool = True, period_s: float | None = None) -> TraceDelay:
        """Load a trace from a CSV file.

        Format: optional ``#`` comment lines and blank lines anywhere; the first
        other line is the header, either ``delay_s`` or ``time_s,delay_s``;
        then one row per sample.  Text after ``#`` on a row is ignored.

        Raises
        ------
        TraceError
            No such file, a bad header, a malformed or overlong row, text that
            is not UTF-8, or a negative / non-finite value; the message names
            the file and line number.
        """
        p = Path(path)
        if not p.is_file():
            raise TraceError("delay trace file not found (expected a CSV file)", p)
        header: list[str] | None = None
        times: list[float] = []
        delays: list[float] = []
        lineno = 0
        try:
            with p.open(newline="", encoding="utf-8") as fh:
                while raw := fh.readline(_MAX_TRACE_LINE + 1):  # a line is read only up to the limit
                    lineno += 1
                    if len(raw) > _MAX_TRACE_LINE:
                        raise TraceError(f"line longer than {_MAX_TRACE_LINE} characters; expected "
                                         "'delay_s' or 'time_s,delay_s' rows", p, f"line {lineno}")
                    line = raw.split("#", 1)[0].strip()
                    if not line:
                        continue
                    cells = [c.strip() for c in next(csv.reader([line]))]
                    if header is None:
                        if cells not in (["delay_s"], ["time_s", "delay_s"]):
                            raise TraceError(f"bad header {cells!r}; expected 'delay_s' or 'time_s,delay_s'", p,
                                             f"line {lineno}")
                        header = cells
                        continue
                    times_row, delay = _trace_row(cells, header, line, p, lineno)
                    if times_row is not None:
                        if times and times_row <= times[-1]:
                            raise TraceError(f"time_s must be strictly increasing, got {times_row!r} after "
                                             f"{times[-1]!r}", p, f"line {lineno}")
                        times.append(times_row)
                    delays.append(delay)
        except UnicodeDecodeError as exc:
            raise TraceError("not UTF-8 text (expected a CSV file)", p, f"line {lineno + 1}") from exc
        except csv.Error as exc:
            raise TraceError(f"not a CSV row ({exc})", p, f"line {lineno}") from exc
        if header is None:
            raise TraceError("no header found; expected 'delay_s' or 'time_s,delay_s'", p, f"line {lineno}")
        if not delays:
            raise TraceError("trace has a header but no data rows; expected at least one", p, f"line {lineno}")
        return cls(
            delays,
            times if len(header) == 2 else None,
            loop=loop,
            period_s=period_s,
            source=str(p),
        )

    def __len__(self) -> int:
        return len(self._delays)

    def reset(self) -> None:
        """Rewind an indexed trace to its first value."""
        self._index = 0
        self.exhausted = False

    def _timed_index(self, t: float) -> int:
        assert self._times is not None and self._period is not None
        t0 = self._times[0]
        if t < t0:
            return 0
        if self.loop:
            t = t0 + math.fmod(t - t0, self._period)
        elif t > self._times[-1]:
            self.exhausted = True
        return bisect.bisect_right(self._times, t) - 1

    def sample(self, send_time_s: float, rng: np.random.Generator) -> float:
        if self._times is not None:
            return self._delays[self._timed_index(send_time_s)]
        n = len(self._delays)
        if self._index >= n:
            if self.loop:
                self._index = 0
            else:
                self.exhausted = True
                return self._delays[-1]
        value = self._delays[self._index]
        self._index += 1
        return value

    def mean_at(self, t: float) -> float:
        """Timed trace: the trace value at ``t`` (without consuming anything).
        Indexed trace: the mean of the whole trace."""
        if self._times is not None:
            exhausted = self.exhausted  # a query must not change state
            value = self._delays[self._timed_index(t)]
            self.exhausted = exhausted
            return value
        return self._mean

    def std_at(self, t: float) -> float:
        """Timed trace: 0 (the delay at ``t`` is deterministic).
        Indexed trace: the population std of the whole trace."""
        return 0.0 if self._times is not None else self._std

    def describe(self) -> dict[str, Any]:
        return {
            "type": "trace",
            "file": self.source,
            "loop": self.loop,
            "timed": self._times is not None,
            "period": self._period,
            "n_samples": len(self._delays),
            "mean": self._mean,
            "std": self._std,
        }
