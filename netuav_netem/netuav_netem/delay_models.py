"""One-way network delay models for emulated UAV links.

Every model draws randomness only from the ``numpy.random.Generator`` passed
to :meth:`DelayModel.sample`, so a run is reproducible from its seed.  All
times and delays are in seconds.

The paper (Sec. VI) writes delays as ``N(mean, variance)``: the uplink is
``N(0.7, 0.2)`` and the downlink ``N(2.5, 0.2)``, and one experiment switches
the downlink from ``N(1.5, 0.2)`` to ``N(2.5, 0.2)``.  The second number is a
*variance*, so the standard deviation is ``sqrt(0.2) ~= 0.447 s``; use
:meth:`GaussianDelay.from_variance` (or the ``"variance"`` spec key) for it.
"""

from __future__ import annotations

import bisect
import csv
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from netuav_common.errors import TraceError
from netuav_common.validation import check_keys, finite_float, nonneg_float, require_mapping, strict_bool

__all__ = [
    "PAPER_DOWNLINK",
    "PAPER_UPLINK",
    "ConstantDelay",
    "DelayModel",
    "GaussianDelay",
    "ScheduledDelay",
    "TraceDelay",
    "delay_model_from_spec",
    "paper_downlink_switch",
]


# ---------------------------------------------------------------------------
# Models
# ---------------------------------------------------------------------------


class DelayModel(ABC):
    """Interface of a one-way delay model.

    Implementations may be stateful (e.g. :class:`TraceDelay` without
    timestamps advances one value per packet), so use one instance per link
    direction.
    """

    @abstractmethod
    def sample(self, send_time_s: float, rng: np.random.Generator) -> float:
        """Draw the delay of a packet sent at ``send_time_s``.

        Parameters
        ----------
        send_time_s : float
            Send time of the packet in seconds (simulation or ROS time).
        rng : numpy.random.Generator
            The only source of randomness used.

        Returns
        -------
        float
            Delay in seconds, always finite and ``>= 0``.
        """

    @abstractmethod
    def mean_at(self, t: float) -> float:
        """Configured (not sampled) mean delay in force at time ``t``, seconds."""

    @abstractmethod
    def std_at(self, t: float) -> float:
        """Configured (not sampled) delay standard deviation at time ``t``, seconds."""

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """JSON-able description: ``{"type": ..., <parameters>}`` for reports."""


class ConstantDelay(DelayModel):
    """A fixed delay.

    Parameters
    ----------
    delay_s : float
        Delay in seconds, finite and ``>= 0``.
    """

    def __init__(self, delay_s: float) -> None:
        self.delay_s = nonneg_float(delay_s, "delay_s")

    def sample(self, send_time_s: float, rng: np.random.Generator) -> float:
        return self.delay_s

    def mean_at(self, t: float) -> float:
        return self.delay_s

    def std_at(self, t: float) -> float:
        return 0.0

    def describe(self) -> dict[str, Any]:
        return {"type": "constant", "value": self.delay_s}

    def __repr__(self) -> str:
        return f"ConstantDelay({self.delay_s!r})"


def _std_normal_tail(a: float, rng: np.random.Generator) -> float:
    """Draw ``z ~ N(0, 1)`` conditioned on ``z >= a`` for ``a >= 0``.

    Robert (1995) exponential rejection sampler: the acceptance probability is
    at least ~0.76 for every ``a >= 0`` and tends to 1 as ``a`` grows, so it
    stays cheap even when the truncation removes almost all of the mass.
    """
    lam = 0.5 * (a + math.sqrt(a * a + 4.0))
    for _ in range(10_000):
        z = a + rng.exponential(1.0 / lam)
        if rng.random() <= math.exp(-0.5 * (z - lam) ** 2):
            return z
    # Unreachable in practice (probability < 0.25**10000); never loop forever.
    raise RuntimeError("truncated-normal tail sampler failed to accept")  # pragma: no cover


def _std_normal_hazard_excess(a: float) -> float:
    """``h(a) - a`` where ``h = phi(a) / (1 - Phi(a))`` is the inverse Mills ratio.

    Returned as the excess over ``a`` because the truncated variance
    ``1 + a*h - h**2 = 1 - a*d - d**2`` cancels catastrophically when written
    with ``h`` itself for large ``a``.
    """
    if a < 5.0:
        upper = 0.5 * math.erfc(a / math.sqrt(2.0))
        return math.exp(-0.5 * a * a) / math.sqrt(2.0 * math.pi) / upper - a
    # Continued fraction h = a + 1/(a + 2/(a + 3/(a + ...))); erfc loses
    # relative precision out here, while the fraction converges fast.
    d = 0.0
    for k in range(200, 1, -1):
        d = k / (a + d)
    return 1.0 / (a + d)


class GaussianDelay(DelayModel):
    """Normal delay ``N(mean_s, std_s**2)`` truncated to ``[0, inf)``.

    Samples are drawn by rejection (a negative draw is redrawn, never clipped),
    so the output follows the true truncated normal distribution with no
    probability mass piled up at zero.  When the mean is below zero the
    acceptance rate of naive redrawing collapses, so an exponential-proposal
    rejection sampler (Robert 1995) is used instead; both have a bounded
    expected number of draws, and the loops are capped.

    Parameters
    ----------
    mean_s : float
        Mean of the *untruncated* normal, seconds (finite, may be negative).
    std_s : float
        Standard deviation of the untruncated normal, seconds, ``>= 0``.
        With ``std_s == 0`` the delay is ``max(mean_s, 0)``.

    Notes
    -----
    :meth:`mean_at` and :meth:`std_at` return the configured parameters of the
    untruncated normal (what the paper specifies); the moments of the actual
    output distribution are given by :meth:`truncated_moments`.  For the paper
    presets the difference is small (mean 0.71 s instead of 0.70 s for the
    uplink, negligible for the downlink).
    """

    def __init__(self, mean_s: float, std_s: float) -> None:
        self.mean_s = finite_float(mean_s, "mean_s")
        self.std_s = nonneg_float(std_s, "std_s")

    @classmethod
    def from_variance(cls, mean_s: float, variance_s2: float) -> GaussianDelay:
        """Build from mean and *variance*, as the paper writes ``N(2.5, 0.2)``.

        Parameters
        ----------
        mean_s : float
            Mean of the untruncated normal, seconds.
        variance_s2 : float
            Variance of the untruncated normal, s^2, ``>= 0``.
        """
        var = nonneg_float(variance_s2, "variance_s2")
        return cls(mean_s, math.sqrt(var))

    @property
    def variance_s2(self) -> float:
        """Variance of the untruncated normal, s^2."""
        return self.std_s**2

    def sample(self, send_time_s: float, rng: np.random.Generator) -> float:
        if self.std_s == 0.0:
            return max(self.mean_s, 0.0)
        a = -self.mean_s / self.std_s  # truncation point in standard units
        if a < 0.0:
            # Acceptance probability P(Z >= a) > 0.5 here: plain redrawing is cheap.
            for _ in range(10_000):
                z = rng.standard_normal()
                if z >= a:
                    return max(self.mean_s + self.std_s * float(z), 0.0)
        return max(self.mean_s + self.std_s * _std_normal_tail(a, rng), 0.0)

    def mean_at(self, t: float) -> float:
        return self.mean_s

    def std_at(self, t: float) -> float:
        return self.std_s

    def truncated_moments(self) -> tuple[float, float]:
        """Mean and standard deviation of the delay actually produced.

        Returns
        -------
        (float, float)
            ``(mean, std)`` in seconds of ``N(mean_s, std_s**2)`` truncated
            to ``[0, inf)``.
        """
        if self.std_s == 0.0:
            return max(self.mean_s, 0.0), 0.0
        a = -self.mean_s / self.std_s
        d = _std_normal_hazard_excess(a)
        mean = self.mean_s + self.std_s * (a + d)
        var = self.std_s**2 * max(1.0 - a * d - d * d, 0.0)
        return mean, math.sqrt(var)

    def describe(self) -> dict[str, Any]:
        return {
            "type": "gaussian",
            "mean": self.mean_s,
            "std": self.std_s,
            "variance": self.variance_s2,
            "truncation": "resample_below_zero",
        }

    def __repr__(self) -> str:
        return f"GaussianDelay(mean_s={self.mean_s!r}, std_s={self.std_s!r})"


class ScheduledDelay(DelayModel):
    """Piecewise-in-time delay: a different model from each start time on.

    The model in force for a packet is the last segment whose start time is
    ``<= send_time_s``.  Send times before the first start use the first
    segment (the first start must be ``<= 0`` so a run starting at 0 is
    covered anyway).

    Parameters
    ----------
    segments : list of (float, DelayModel)
        ``(start_time_s, model)`` pairs with strictly increasing start times.

    Examples
    --------
    The paper's adaptation experiment, switching at t = 60 s:

    >>> d = ScheduledDelay([(0.0, GaussianDelay.from_variance(1.5, 0.2)),
    ...                     (60.0, GaussianDelay.from_variance(2.5, 0.2))])
    >>> d.mean_at(59.9), d.mean_at(60.0)
    (1.5, 2.5)
    """

    def __init__(self, segments: Sequence[tuple[float, DelayModel]]) -> None:
        if len(segments) == 0:
            raise ValueError("segments must contain at least one (start_s, model) pair")
        starts: list[float] = []
        models: list[DelayModel] = []
        for i, seg in enumerate(segments):
            if not isinstance(seg, (tuple, list)) or len(seg) != 2:
                raise ValueError(f"segments[{i}] must be a (start_s, model) pair, got {seg!r}")
            start = finite_float(seg[0], f"segments[{i}].start")
            model = seg[1]
            if not isinstance(model, DelayModel):
                raise ValueError(f"segments[{i}].model must be a DelayModel, got {type(model).__name__}")
            if starts and start <= starts[-1]:
                raise ValueError(
                    f"segments[{i}].start must be > segments[{i - 1}].start "
                    f"(strictly increasing), got {start!r} after {starts[-1]!r}"
                )
            starts.append(start)
            models.append(model)
        if starts[0] > 0.0:
            raise ValueError(f"segments[0].start must be <= 0, got {starts[0]!r}")
        self._starts = starts
        self._models = models

    @property
    def segments(self) -> list[tuple[float, DelayModel]]:
        """The ``(start_time_s, model)`` pairs, in order."""
        return list(zip(self._starts, self._models))

    def model_at(self, t: float) -> DelayModel:
        """The segment model in force at time ``t``."""
        i = bisect.bisect_right(self._starts, t) - 1
        return self._models[max(i, 0)]

    def sample(self, send_time_s: float, rng: np.random.Generator) -> float:
        return self.model_at(send_time_s).sample(send_time_s, rng)

    def mean_at(self, t: float) -> float:
        return self.model_at(t).mean_at(t)

    def std_at(self, t: float) -> float:
        return self.model_at(t).std_at(t)

    def describe(self) -> dict[str, Any]:
        return {
            "type": "schedule",
            "segments": [{"start": s, "model": m.describe()} for s, m in zip(self._starts, self._models)],
        }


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


# ---------------------------------------------------------------------------
# Presets and spec parsing
# ---------------------------------------------------------------------------

#: Paper Sec. VI uplink: mean 0.7 s, variance 0.2 s^2 (std ~0.447 s).
PAPER_UPLINK: GaussianDelay = GaussianDelay.from_variance(0.7, 0.2)
#: Paper Sec. VI downlink: mean 2.5 s, variance 0.2 s^2 (std ~0.447 s).
PAPER_DOWNLINK: GaussianDelay = GaussianDelay.from_variance(2.5, 0.2)


def paper_downlink_switch(switch_time_s: float = 60.0) -> ScheduledDelay:
    """Paper Sec. VI adaptation experiment: ``N(1.5, 0.2)`` then ``N(2.5, 0.2)``.

    Parameters
    ----------
    switch_time_s : float, default 60.0
        Time at which the downlink distribution changes, seconds (> 0).
    """
    t = finite_float(switch_time_s, "switch_time_s")
    if t <= 0.0:
        raise ValueError(f"switch_time_s must be > 0, got {t!r}")
    return ScheduledDelay(
        [
            (0.0, GaussianDelay.from_variance(1.5, 0.2)),
            (t, GaussianDelay.from_variance(2.5, 0.2)),
        ]
    )


DELAY_TYPES = ("constant", "gaussian", "schedule", "trace")


def delay_model_from_spec(
    spec: Mapping[str, Any],
    where: str = "delay",
    base_dir: str | Path | None = None,
) -> DelayModel:
    """Build a delay model from a plain (JSON/YAML) dict.

    Accepted forms (times in seconds)::

        {"type": "constant", "value": 0.0}
        {"type": "gaussian", "mean": 2.5, "variance": 0.2}   # paper notation
        {"type": "gaussian", "mean": 2.5, "std": 0.447}
        {"type": "schedule", "segments": [{"start": 0.0, "model": {...}}, ...]}
        {"type": "trace", "file": "x.csv", "loop": true, "period": 10.0}
        {"type": "trace", "delays": [0.1, 0.2], "times": [0.0, 0.5]}

    For ``gaussian`` exactly one of ``variance`` / ``std`` must be given.  For
    ``trace`` exactly one of ``file`` / ``delays``; ``times`` and ``period``
    are optional, ``loop`` defaults to true.

    Parameters
    ----------
    spec : mapping
        The specification.
    where : str, default "delay"
        Location of ``spec`` in the configuration, used in error messages
        (e.g. ``"uav1.downlink.delay"``).
    base_dir : str or Path, optional
        Directory that relative trace ``file`` paths are resolved against.

    Raises
    ------
    ValueError
        On an unknown type or key, a missing key, or an invalid value; the
        message names ``where`` and the offending parameter.
    """
    spec = require_mapping(spec, where)
    kind = spec.get("type")
    if kind not in DELAY_TYPES:
        raise ValueError(f"{where}.type must be one of {list(DELAY_TYPES)}, got {kind!r}")

    if kind == "constant":
        check_keys(spec, where, ["type", "value"])
        return ConstantDelay(nonneg_float(spec["value"], f"{where}.value"))

    if kind == "gaussian":
        check_keys(spec, where, ["type", "mean"], ["variance", "std"])
        mean = finite_float(spec["mean"], f"{where}.mean")
        has_var, has_std = "variance" in spec, "std" in spec
        if has_var == has_std:
            raise ValueError(f"{where}: give exactly one of 'variance' or 'std'")
        if has_var:
            return GaussianDelay.from_variance(mean, nonneg_float(spec["variance"], f"{where}.variance"))
        return GaussianDelay(mean, nonneg_float(spec["std"], f"{where}.std"))

    if kind == "schedule":
        check_keys(spec, where, ["type", "segments"])
        raw = spec["segments"]
        if not isinstance(raw, (list, tuple)) or len(raw) == 0:
            raise ValueError(f"{where}.segments must be a non-empty list, got {raw!r}")
        segments: list[tuple[float, DelayModel]] = []
        for i, seg in enumerate(raw):
            w = f"{where}.segments[{i}]"
            seg = require_mapping(seg, w)
            check_keys(seg, w, ["start", "model"])
            start = finite_float(seg["start"], f"{w}.start")
            segments.append((start, delay_model_from_spec(seg["model"], f"{w}.model", base_dir)))
        try:
            return ScheduledDelay(segments)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None

    # kind == "trace"
    check_keys(spec, where, ["type"], ["file", "delays", "times", "loop", "period"])
    loop = strict_bool(spec.get("loop", True), f"{where}.loop")
    period = spec.get("period")
    if period is not None:
        period = finite_float(period, f"{where}.period")
    if ("file" in spec) == ("delays" in spec):
        raise ValueError(f"{where}: give exactly one of 'file' or 'delays'")
    try:
        if "file" in spec:
            if "times" in spec:
                raise ValueError("'times' is only allowed with 'delays' (a file has its own)")
            fname = spec["file"]
            if not isinstance(fname, (str, Path)):
                raise ValueError(f"file must be a path string, got {fname!r}")
            path = Path(fname)
            if base_dir is not None and not path.is_absolute():
                path = Path(base_dir) / path
            try:
                return TraceDelay.from_csv(path, loop=loop, period_s=period)
            except TraceError as exc:  # the trace's own file and line, and the key that named it
                raise TraceError(f"{exc.what} (delay model {where})", exc.file, exc.place) from exc
        delays, times = spec["delays"], spec.get("times")
        if not isinstance(delays, (list, tuple)):
            raise ValueError(f"delays must be a list of numbers, got {delays!r}")
        if times is not None and not isinstance(times, (list, tuple)):
            raise ValueError(f"times must be a list of numbers, got {times!r}")
        return TraceDelay(delays, times, loop=loop, period_s=period)
    except (ValueError, OSError) as exc:
        raise ValueError(f"{where}: {exc}") from exc
