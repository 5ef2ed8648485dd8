"""``gp_residual``, a baseline beyond the paper: a Gaussian process of the residual of linear compensation.

:class:`GPResidual` is a Gaussian-process regressor (exact, numpy, RBF
kernel) of the residual ``x_true - (y + gamma)`` on the learners' features
(:mod:`netuav_ground.features`), on at most ``estimator.budget`` of the
newest pairs, refitted at each episode's end. Cost: O(B^3) per refit (one
Cholesky factorisation of B x B), O(B d) per estimate.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from ..estimator_api import Estimator, EstimatorContext, EstimatorParameter, Observation, TrainingPair
from ..features import FEATURE_SETS, feature_dim, feature_vector

__all__ = ["GPResidual", "GPConfig", "rbf_kernel"]


def rbf_kernel(a: np.ndarray, b: np.ndarray, length_scale: float, variance: float) -> np.ndarray:
    """``variance * exp(-|a_i - b_j|^2 / (2 length_scale^2))``, shape (len(a), len(b))."""
    d2 = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    return variance * np.exp(-np.maximum(d2, 0.0) / (2.0 * length_scale ** 2))


@dataclass(frozen=True)
class GPConfig:
    """GP hyper-parameters (fixed, not optimised), the sample budget and the features (``GPResidual.PARAMETERS``)."""

    budget: int
    length_scale: float
    signal_variance: float
    noise_variance: float
    features: str


@dataclass(frozen=True)
class _GPFit:
    x: np.ndarray
    alpha: np.ndarray


class GPResidual(Estimator):
    """``gp_residual``: ``x_hat = y + gamma + m(features)``, m the GP posterior mean of the residual.

    Zero-mean prior, kernel :func:`rbf_kernel`, Gaussian noise; both output
    axes share the kernel. The features are ``estimator.features`` (as the
    LS-SVR's). At each episode's end the GP is refitted on the
    newest ``estimator.budget`` pairs (the older ones are dropped).
    """

    learns = True
    PARAMETERS = {
        "budget": EstimatorParameter(300, "newest pairs the GP is fitted on", 1),
        "length_scale": EstimatorParameter(1.0, "RBF length scale", 0.0, lo_open=True),
        "signal_variance": EstimatorParameter(0.1, "RBF signal variance", 0.0, lo_open=True),
        "noise_variance": EstimatorParameter(0.01, "observation noise variance", 0.0, lo_open=True),
        "features": EstimatorParameter("paper", "paper ({y, gamma}) | extended (+ observed velocity and applied "
                                                "input)", choices=FEATURE_SETS),
    }

    def __init__(self, config: GPConfig, context: EstimatorContext) -> None:
        super().__init__(config, context)
        self.feature_set = config.features
        self.feature_dim = feature_dim(self.feature_set)
        self._x: list[np.ndarray] = []
        self._z: list[np.ndarray] = []
        self._fit: _GPFit | None = None
        self._pairs_seen = 0
        self.last_update_time_s = 0.0

    @classmethod
    def validate_parameters(cls, params: Mapping[str, Any]) -> GPConfig:
        return GPConfig(**super().validate_parameters(params))

    @property
    def sample_count(self) -> int:
        return 0 if self._fit is None else int(self._fit.x.shape[0])

    @property
    def pairs_seen(self) -> int:
        return self._pairs_seen

    @staticmethod
    def fit(x: np.ndarray, z: np.ndarray, config: GPConfig) -> _GPFit:
        """Posterior weights ``alpha = (K + noise I)^-1 Z`` by Cholesky."""
        k = rbf_kernel(x, x, config.length_scale, config.signal_variance)
        k[np.diag_indices_from(k)] += config.noise_variance
        return _GPFit(x=x, alpha=cho_solve(cho_factor(k, lower=True), z))

    def estimate(self, obs: Observation) -> np.ndarray:
        x_hat = obs.y + obs.gamma
        if self._fit is not None:
            f = feature_vector(obs.y, obs.gamma, obs.extra, self.feature_set)[None, :]
            x_hat = x_hat + (rbf_kernel(f, self._fit.x, self.config.length_scale,
                                        self.config.signal_variance) @ self._fit.alpha)[0]
        return x_hat

    def add_training_pair(self, pair: TrainingPair) -> None:
        self._x.append(feature_vector(pair.y, pair.gamma, pair.extra, self.feature_set))
        self._z.append(pair.x_true - (pair.y + pair.gamma))
        self._pairs_seen += 1
        if len(self._x) > self.config.budget:  # only the newest budget pairs are ever used
            del self._x[0], self._z[0]

    def episode_job(self) -> Callable[[], Any] | None:
        if not self._x:
            return None
        x, z, config = np.array(self._x), np.array(self._z), self.config
        return lambda: self.fit(x, z, config)

    def install(self, result: Any) -> None:
        self._fit = result

    def get_state(self) -> dict[str, Any]:
        return {"features": np.array(self._x, dtype=float).reshape(-1, self.feature_dim),
                "targets": np.array(self._z, dtype=float).reshape(-1, 2),
                "fit_features": np.zeros((0, self.feature_dim)) if self._fit is None else self._fit.x,
                "fit_alpha": np.zeros((0, 2)) if self._fit is None else self._fit.alpha}

    def set_state(self, state: Mapping[str, Any]) -> None:
        x = np.asarray(state["features"], dtype=float).reshape(-1, self.feature_dim)
        z = np.asarray(state["targets"], dtype=float).reshape(-1, 2)
        fx = np.asarray(state["fit_features"], dtype=float).reshape(-1, self.feature_dim)
        fa = np.asarray(state["fit_alpha"], dtype=float).reshape(-1, 2)
        if x.shape[0] != z.shape[0] or fx.shape[0] != fa.shape[0] or not all(
                np.isfinite(a).all() for a in (x, z, fx, fa)):
            raise ValueError("gp_residual state: features/targets must be finite and of equal length")
        self._x, self._z = list(x), list(z)
        self._fit = _GPFit(fx, fa) if fx.shape[0] else None
