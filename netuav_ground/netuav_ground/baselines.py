"""Two baselines beyond the paper, as shipped methods of the estimator interface.

* :class:`ModelPredictor` (``model_predictor``): rolls the planning model
  ``x(k+1) = A x + B u`` (eq. 3, the MPC's integrator model) forward from the
  delayed observation over its exact age, with the inputs the station sent
  and, where none covers the time, the input the vehicle reported applying.
* :class:`GPResidual` (``gp_residual``): a Gaussian-process regressor (exact,
  numpy, RBF kernel) of the residual ``x_true - (y + gamma)`` on the LS-SVR's
  features, on at most ``estimator.budget`` of the newest pairs, refitted at
  each episode's end. Cost: O(B^3) per refit (one Cholesky factorisation of
  B x B), O(B d) per estimate.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from .compensation import FEATURE_SETS, feature_dim, feature_vector
from .estimators import Estimator, EstimatorContext, Observation, TrainingPair, check_parameters

__all__ = ["ModelPredictor", "ModelPredictorConfig", "GPResidual", "GPConfig", "rbf_kernel"]


def _positive(params: Mapping[str, Any], key: str, allow_zero: bool = False) -> float:
    value = params[key]
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) \
        and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ValueError(f"estimator.{key} must be a finite number {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class ModelPredictorConfig:
    """``uplink_delay_s``: how long a sent input takes to act (>= 0); ``use_applied_input``: fill gaps with it."""

    uplink_delay_s: float = 0.0
    use_applied_input: bool = True


class ModelPredictor(Estimator):
    """``model_predictor``: the planning model rolled over the observation's age.

    Input ``u_j`` sent at ``t_j`` acts on the vehicle over
    ``[t_j + d, t_{j-1} + d)`` (``d`` = ``estimator.uplink_delay``, the
    newest until now); the part of ``[stamp, now]`` no sent input covers
    (history too short, or before the first input took effect) uses the
    input the vehicle reported applying at the stamp
    (``estimator.use_applied_input``, else zero). Each piece is one planning
    step scaled by its fraction of the period: exact for ``A = I`` (eq. 3).
    Differs from ``linear`` (eq. 4) in using the exact age and send times,
    not ``round(age / T)`` whole steps.
    """

    DEFAULTS: Mapping[str, Any] = {"uplink_delay": 0.0, "use_applied_input": True}

    def __init__(self, config: ModelPredictorConfig, context: EstimatorContext) -> None:
        super().__init__(config, context)
        self.model = context.model

    @classmethod
    def validate_parameters(cls, params: Mapping[str, Any]) -> ModelPredictorConfig:
        p = check_parameters(params, cls.DEFAULTS)
        if not isinstance(p["use_applied_input"], bool):
            raise ValueError(f"estimator.use_applied_input must be true or false, got {p['use_applied_input']!r}")
        return ModelPredictorConfig(_positive(p, "uplink_delay", allow_zero=True), p["use_applied_input"])

    def pieces(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """The inputs acting over ``[stamp, now]`` and their durations (s), oldest first."""
        d = self.config.uplink_delay_s
        start, end = obs.stamp_s, obs.stamp_s + obs.age_s
        times = np.asarray(obs.input_times_s, dtype=float) + d
        starts = times
        ends = np.concatenate([[math.inf], times[:-1]]) if times.size else times
        cover = np.clip(np.minimum(ends, end) - np.maximum(starts, start), 0.0, None)
        gap = max(0.0, obs.age_s - float(cover.sum()))
        fill = obs.extra[2:4] if self.config.use_applied_input else np.zeros(2)
        inputs = np.concatenate([[fill], np.asarray(obs.inputs)[::-1]])
        durations = np.concatenate([[gap], cover[::-1]])
        return inputs, durations

    def estimate(self, obs: Observation) -> np.ndarray:
        x = np.array(obs.y, dtype=float)
        inputs, durations = self.pieces(obs)
        for u, dt in zip(inputs, durations, strict=True):
            if dt > 0:
                x = self.model.step(x, u * (dt / obs.control_period))
        return x


def rbf_kernel(a: np.ndarray, b: np.ndarray, length_scale: float, variance: float) -> np.ndarray:
    """``variance * exp(-|a_i - b_j|^2 / (2 length_scale^2))``, shape (len(a), len(b))."""
    d2 = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    return variance * np.exp(-np.maximum(d2, 0.0) / (2.0 * length_scale ** 2))


@dataclass(frozen=True)
class GPConfig:
    """GP hyper-parameters (fixed, not optimised) and the sample budget."""

    budget: int = 300
    length_scale: float = 1.0
    signal_variance: float = 0.1
    noise_variance: float = 0.01


@dataclass(frozen=True)
class _GPFit:
    x: np.ndarray
    alpha: np.ndarray


class GPResidual(Estimator):
    """``gp_residual``: ``x_hat = y + gamma + m(features)``, m the GP posterior mean of the residual.

    Zero-mean prior, kernel :func:`rbf_kernel`, Gaussian noise; both output
    axes share the kernel. The features are the LS-SVR's
    (``learner.features``). At each episode's end the GP is refitted on the
    newest ``estimator.budget`` pairs (the older ones are dropped).
    """

    learns = True
    DEFAULTS: Mapping[str, Any] = {"budget": 300, "length_scale": 1.0, "signal_variance": 0.1,
                                   "noise_variance": 0.01}

    def __init__(self, config: GPConfig, context: EstimatorContext) -> None:
        super().__init__(config, context)
        if context.learner_features not in FEATURE_SETS:
            raise ValueError(f"learner.features must be one of {', '.join(FEATURE_SETS)}, "
                             f"got {context.learner_features!r}")
        self.feature_set = context.learner_features
        self.feature_dim = feature_dim(self.feature_set)
        self._x: list[np.ndarray] = []
        self._z: list[np.ndarray] = []
        self._fit: _GPFit | None = None
        self._pairs_seen = 0
        self.last_update_time_s = 0.0

    @classmethod
    def validate_parameters(cls, params: Mapping[str, Any]) -> GPConfig:
        p = check_parameters(params, cls.DEFAULTS)
        budget = p["budget"]
        if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
            raise ValueError(f"estimator.budget must be an integer >= 1, got {budget!r}")
        return GPConfig(budget, _positive(p, "length_scale"), _positive(p, "signal_variance"),
                        _positive(p, "noise_variance"))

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
