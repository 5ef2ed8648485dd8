"""A seeded horizontal wind: a constant mean plus first-order Gauss-Markov gusts.

Per axis the gust ``g`` is an Ornstein-Uhlenbeck process with standard
deviation ``sigma`` and time constant ``tau``, discretised exactly over any
step ``dt``::

    a = exp(-dt / tau);   g <- a g + sqrt(1 - a^2) sigma xi,   xi ~ N(0, 1)

It starts stationary (``g0 ~ N(0, sigma^2)``), so its mean, standard deviation
and lag-``dt`` autocorrelation ``a`` hold from the first sample on.  The wind
is ``mean + g``; the quadrotor's drag acts on the air-relative velocity.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["WindConfig", "WindModel"]


@dataclass(frozen=True)
class WindConfig:
    """Wind parameters.

    Parameters
    ----------
    mean_xy : tuple of 2 float
        Constant wind velocity (east, north) [m/s], finite.
    gust_std : float
        Standard deviation of the gust per axis [m/s], >= 0.
    gust_time_constant : float
        Correlation time of the gust [s], > 0.
    """

    mean_xy: tuple[float, float] = (0.0, 0.0)
    gust_std: float = 0.0
    gust_time_constant: float = 2.0

    def __post_init__(self) -> None:
        try:
            wx, wy = (float(v) for v in self.mean_xy)
        except (TypeError, ValueError):
            raise ValueError(f"wind.mean must be two finite numbers [wx, wy] m/s, got {self.mean_xy!r}") from None
        if not (math.isfinite(wx) and math.isfinite(wy)):
            raise ValueError(f"wind.mean must be finite, got {self.mean_xy!r}")
        object.__setattr__(self, "mean_xy", (wx, wy))
        for name, value, ok, rule in (
            ("wind.gust_std", self.gust_std, lambda f: f >= 0.0, ">= 0 m/s"),
            ("wind.gust_time_constant", self.gust_time_constant, lambda f: f > 0.0, "> 0 s"),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or not ok(float(value)):
                raise ValueError(f"{name} must be a finite number {rule}, got {value!r}")
        object.__setattr__(self, "gust_std", float(self.gust_std))
        object.__setattr__(self, "gust_time_constant", float(self.gust_time_constant))

    @property
    def enabled(self) -> bool:
        """False for still air (zero mean and no gusts)."""
        return self.mean_xy != (0.0, 0.0) or self.gust_std > 0.0


class WindModel:
    """The wind one vehicle feels, advanced by successive :meth:`velocity` calls.

    Parameters
    ----------
    config : WindConfig
        Mean and gust parameters.
    seed_entropy : sequence of int
        Non-negative integers for ``np.random.SeedSequence`` (e.g.
        ``[episode_seed, uav_id]``); equal entropy gives equal wind.
    """

    def __init__(self, config: WindConfig, seed_entropy: Sequence[int]) -> None:
        if not isinstance(config, WindConfig):
            raise ValueError(f"config must be a WindConfig, got {type(config).__name__}")
        entropy = list(seed_entropy)
        if not entropy or any(isinstance(e, bool) or not isinstance(e, (int, np.integer)) or e < 0
                              for e in entropy):
            raise ValueError(f"seed_entropy must be non-negative integers, got {seed_entropy!r}")
        self._config = config
        self._mx, self._my = config.mean_xy
        self._sigma = config.gust_std
        self._tau = config.gust_time_constant
        self._rng = np.random.default_rng(np.random.SeedSequence([int(e) for e in entropy]))
        self._gx = self._gy = 0.0
        self._t: float | None = None

    @property
    def config(self) -> WindConfig:
        """The wind parameters."""
        return self._config

    def shift_time(self, delta_s: float) -> None:
        """The clock jumped by ``delta_s``: the gust goes on from the new time, as if no time had passed."""
        if self._t is not None and math.isfinite(delta_s):
            self._t += float(delta_s)

    def velocity(self, t: float) -> tuple[float, float]:
        """Wind velocity (wx, wy) [m/s] at time ``t``.

        The first call draws the stationary start; later calls advance the
        gust by ``t - previous t`` (the same ``t`` again returns the same
        wind).  Without gusts no random number is drawn.

        Raises
        ------
        ValueError
            If ``t`` is not finite or earlier than the previous call's.
        """
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        sigma = self._sigma
        if self._t is None:
            if sigma > 0.0:
                gx, gy = self._rng.standard_normal(2)
                self._gx, self._gy = sigma * float(gx), sigma * float(gy)
        elif t < self._t:
            raise ValueError(f"t must not go back, got {t!r} after {self._t!r}")
        elif t > self._t and sigma > 0.0:
            a = math.exp(-(t - self._t) / self._tau)
            b = math.sqrt(1.0 - a * a) * sigma
            xi, eta = self._rng.standard_normal(2)
            self._gx = a * self._gx + b * float(xi)
            self._gy = a * self._gy + b * float(eta)
        self._t = t
        return self._mx + self._gx, self._my + self._gy
