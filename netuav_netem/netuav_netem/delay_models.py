"""One-way network delay models for emulated UAV links: the interface and the parametric models.

Every model draws randomness only from the ``numpy.random.Generator`` passed
to :meth:`DelayModel.sample`, so a run is reproducible from its seed.  All
times and delays are in seconds.  Measured delays are replayed by
:class:`~netuav_netem.trace_delay.TraceDelay`; plain (YAML/JSON) specs are
turned into models by :func:`~netuav_netem.delay_spec.delay_model_from_spec`.

The paper (Sec. VI) writes delays as ``N(mean, variance)``: the uplink is
``N(0.7, 0.2)`` and the downlink ``N(2.5, 0.2)``, and one experiment switches
the downlink from ``N(1.5, 0.2)`` to ``N(2.5, 0.2)``.  The second number is a
*variance*, so the standard deviation is ``sqrt(0.2) ~= 0.447 s``; use
:meth:`GaussianDelay.from_variance` (or the ``"variance"`` spec key) for it.
"""

from __future__ import annotations

import bisect
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np

from netuav_common.validation import finite_float, nonneg_float

__all__ = [
    "PAPER_DOWNLINK",
    "PAPER_UPLINK",
    "ConstantDelay",
    "DelayModel",
    "GaussianDelay",
    "ScheduledDelay",
    "paper_downlink_switch",
]


# ---------------------------------------------------------------------------
# Models
# ---------------------------------------------------------------------------


class DelayModel(ABC):
    """Interface of a one-way delay model.

    Implementations may be stateful (e.g. :class:`~netuav_netem.trace_delay.TraceDelay` without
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


# ---------------------------------------------------------------------------
# Paper presets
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
