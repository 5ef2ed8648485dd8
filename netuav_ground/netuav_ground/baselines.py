"""Two baselines beyond the paper, as shipped methods of the estimator interface.

* :class:`ModelPredictor` (``model_predictor``): rolls the planning model
  ``x(k+1) = A x + B u`` (eq. 3, the MPC's integrator model) forward from the
  delayed observation over its age, with the elements of the plans the
  station sent that the vehicle applied (uplink delay estimated from the
  input the vehicle reports applying) and, before any, that input.
* :class:`GPResidual` (``gp_residual``): a Gaussian-process regressor (exact,
  numpy, RBF kernel) of the residual ``x_true - (y + gamma)`` on the LS-SVR's
  features, on at most ``estimator.budget`` of the newest pairs, refitted at
  each episode's end. Cost: O(B^3) per refit (one Cholesky factorisation of
  B x B), O(B d) per estimate.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from netuav_common.timing import delay_steps
from netuav_common.validation import int_at_least, nonneg_float, positive_float, strict_bool

from .compensation import FEATURE_SETS, feature_dim, feature_vector
from .estimators import Estimator, EstimatorContext, Observation, TrainingPair, check_parameters

__all__ = ["ModelPredictor", "ModelPredictorConfig", "GPResidual", "GPConfig", "rbf_kernel"]


@dataclass(frozen=True)
class ModelPredictorConfig:
    """See :class:`ModelPredictor` (defaults: ``ModelPredictor.DEFAULTS``)."""

    uplink_delay_s: float
    estimate_uplink_delay: bool
    use_applied_input: bool


#: Plan ages (s) the predictor's uplink estimate is the median of.
UPLINK_WINDOW = 50


class ModelPredictor(Estimator):
    """``model_predictor``: the planning model rolled over the observation's age with what the vehicle applied.

    A vehicle applies, at each tick ``tau``, element ``round((tau - t_j) / T)``
    of the newest plan it holds (sent at ``t_j``, arrived after the uplink
    delay ``d``) and moves its setpoint by ``B u`` (eq. 3). The predictor
    replays that over the ticks ``stamp, stamp + T, ... < now`` with the plans
    the station sent (``Observation.plans``): the plan in effect at ``tau`` is
    the newest with ``t_j + d <= tau``; the last tick is scaled by its fraction
    of the period. Before any sent plan is in effect it uses the input the
    vehicle reported applying at the stamp (``estimator.use_applied_input``,
    else zero).

    ``d``: the median age, over the last :data:`UPLINK_WINDOW` observations,
    of the plan whose element equals the input the vehicle reported applying
    at its stamp (``estimator.estimate_uplink_delay``); until one matched, or
    without estimation, ``estimator.uplink_delay`` (s). With ``d = 0`` and
    stamps on the station's ticks this is eq. 4 (each plan's first element).
    """

    DEFAULTS: Mapping[str, Any] = {"uplink_delay": 0.0, "estimate_uplink_delay": True, "use_applied_input": True}

    def __init__(self, config: ModelPredictorConfig, context: EstimatorContext) -> None:
        super().__init__(config, context)
        self.model = context.model
        self._plan_ages: deque[float] = deque(maxlen=UPLINK_WINDOW)
        self._learned_stamp = -math.inf  # an observation is used once, however many steps it serves

    @classmethod
    def validate_parameters(cls, params: Mapping[str, Any]) -> ModelPredictorConfig:
        p = check_parameters(params, cls.DEFAULTS)
        return ModelPredictorConfig(nonneg_float(p["uplink_delay"], "estimator.uplink_delay"),
                                    strict_bool(p["estimate_uplink_delay"], "estimator.estimate_uplink_delay"),
                                    strict_bool(p["use_applied_input"], "estimator.use_applied_input"))

    @property
    def uplink_delay_s(self) -> float:
        """The uplink delay the predictor assumes now, s."""
        if self.config.estimate_uplink_delay and self._plan_ages:
            return float(np.median(self._plan_ages))
        return float(self.config.uplink_delay_s)

    @staticmethod
    def _plans(obs: Observation) -> np.ndarray:
        return np.asarray(obs.inputs)[:, None, :] if obs.plans is None else np.asarray(obs.plans)

    def _learn_delay(self, obs: Observation, plans: np.ndarray, times: np.ndarray) -> None:
        """The age at the stamp of the newest sent plan whose element then equals the applied input."""
        applied = obs.extra[2:4]
        if not np.any(applied) or obs.stamp_s == self._learned_stamp:  # hold / failsafe: zero matches any idle plan
            return
        self._learned_stamp = obs.stamp_s
        for j in np.flatnonzero(times <= obs.stamp_s + 1e-9):  # newest first
            m = delay_steps(max(0.0, obs.stamp_s - times[j]), obs.control_period)
            if m < plans.shape[1] and np.array_equal(plans[j, m], applied):
                self._plan_ages.append(float(obs.stamp_s - times[j]))
                return

    def applied_inputs(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """The inputs replayed over ``[stamp, now]`` and each one's duration, s (oldest first)."""
        plans, times = self._plans(obs), np.asarray(obs.input_times_s, dtype=float)
        if self.config.estimate_uplink_delay:
            self._learn_delay(obs, plans, times)
        d, period = self.uplink_delay_s, obs.control_period
        fill = obs.extra[2:4] if self.config.use_applied_input else np.zeros(2)
        n = math.ceil(obs.age_s / period - 1e-9)
        inputs, durations = np.zeros((n, 2)), np.zeros(n)
        for i in range(n):
            tau = obs.stamp_s + i * period
            durations[i] = min(period, obs.age_s - i * period)
            in_effect = np.flatnonzero(times + d <= tau + 1e-9)
            if in_effect.size == 0:
                inputs[i] = fill
                continue
            j = int(in_effect[0])  # newest first: the newest plan that had arrived
            m = delay_steps(max(0.0, tau - times[j]), period)
            inputs[i] = plans[j, m] if m < plans.shape[1] else 0.0  # past its end the vehicle holds
        return inputs, durations

    def estimate(self, obs: Observation) -> np.ndarray:
        x = np.array(obs.y, dtype=float)
        for u, dt in zip(*self.applied_inputs(obs), strict=True):
            x = self.model.step(x, u * (dt / obs.control_period))
        return x


def rbf_kernel(a: np.ndarray, b: np.ndarray, length_scale: float, variance: float) -> np.ndarray:
    """``variance * exp(-|a_i - b_j|^2 / (2 length_scale^2))``, shape (len(a), len(b))."""
    d2 = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    return variance * np.exp(-np.maximum(d2, 0.0) / (2.0 * length_scale ** 2))


@dataclass(frozen=True)
class GPConfig:
    """GP hyper-parameters (fixed, not optimised) and the sample budget (defaults: ``GPResidual.DEFAULTS``)."""

    budget: int
    length_scale: float
    signal_variance: float
    noise_variance: float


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
        return GPConfig(int_at_least(p["budget"], "estimator.budget", 1),
                        *(positive_float(p[key], f"estimator.{key}")
                          for key in ("length_scale", "signal_variance", "noise_variance")))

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
