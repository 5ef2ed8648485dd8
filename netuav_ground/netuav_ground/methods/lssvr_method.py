"""What the paper's learned estimators ``batch`` and ``online`` share: ``x_hat = y + gamma + f(features)`` (eq. 11).

``f`` is an LS-SVR (:mod:`netuav_ground.lssvr`) of the residual
``x_true - (y + gamma)`` on :func:`~netuav_ground.features.feature_vector`.
The methods themselves, each with its own ``estimator.<key>`` parameters,
are :mod:`netuav_ground.methods.batch` and :mod:`netuav_ground.methods.online`.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..estimator_api import Estimator, EstimatorContext, EstimatorParameter, Observation, TrainingPair
from ..features import FEATURE_SETS, LearnerFactory, StandardizedLearner, feature_dim, feature_vector
from ..lssvr import LSSVR, OnlineLSSVR

__all__ = ["LSSVRConfig", "LSSVR_PARAMETERS", "LSSVRCompensation"]

#: The settings ``batch`` and ``online`` both own (``online`` adds ``budget`` and ``train_every_step``).
LSSVR_PARAMETERS: Mapping[str, EstimatorParameter] = {
    "c": EstimatorParameter(10.0, "LS-SVR regularisation weight c", 0.0, lo_open=True),
    "length_scale": EstimatorParameter(1.0, "LS-SVR RBF length scale (m for the paper's features)", 0.0,
                                       lo_open=True),
    "features": EstimatorParameter("paper", "paper ({y, gamma}) | extended (+ observed velocity and applied input)",
                                   choices=FEATURE_SETS),
    "standardize": EstimatorParameter(False, "standardise the learner's features"),
}


@dataclass(frozen=True)
class LSSVRConfig:
    """A learned estimator's validated settings (``budget`` and ``train_every_step``: ``online`` only)."""

    c: float
    length_scale: float
    features: str
    standardize: bool
    budget: int = 0
    train_every_step: bool = False


def _default_factory(mode: str, c: float, length_scale: float, budget: int, standardize: bool) -> LearnerFactory:
    """LS-SVR factory for ``mode``.

    The batch learner is built once here to validate its parameters early; the
    online learner is built (and validated) by the estimator's constructor.
    """
    if mode == "batch":
        LSSVR(c, length_scale)
        if standardize:
            return lambda: StandardizedLearner(LSSVR(c, length_scale))
        return lambda: LSSVR(c, length_scale)
    if standardize:
        return lambda: StandardizedLearner(OnlineLSSVR(c, length_scale, budget))
    return lambda: OnlineLSSVR(c, length_scale, budget)


class LSSVRCompensation(Estimator):
    """``batch`` / ``online``: ``x_hat = y + gamma + f(features)`` (eq. 11), f an LS-SVR.

    ``batch``: :meth:`episode_job` refits a batch
    :class:`~netuav_ground.lssvr.LSSVR` on all pairs collected so far.
    ``online``: an :class:`~netuav_ground.lssvr.OnlineLSSVR` of fixed budget;
    with ``train_every_step`` (the paper's online learning) every pair is
    queued and learned at the next :meth:`train_pending` (incremental add,
    decremental prune at the budget); otherwise the episode's pairs are
    learned by :meth:`episode_job`.

    Features are :func:`feature_vector` of ``estimator.features``,
    standardised if ``estimator.standardize``; the target is the residual
    ``x_true - (y + gamma)``. Before any training the learned term is 0.
    """

    learns = True
    mode: ClassVar[str] = "batch"

    @classmethod
    def validate_parameters(cls, params: Mapping[str, Any]) -> LSSVRConfig:
        return LSSVRConfig(**super().validate_parameters(params))

    def __init__(self, config: LSSVRConfig, context: EstimatorContext) -> None:
        super().__init__(config, context)
        mode = self.mode
        self.train_every_step = config.train_every_step
        self.feature_set = config.features
        self.feature_dim = feature_dim(self.feature_set)
        self.standardize = config.standardize
        factory = _default_factory(mode, config.c, config.length_scale, config.budget, self.standardize)
        self._factory = factory
        self._learner: Any = factory() if mode == "online" else None
        self._features: list[np.ndarray] = []  # batch: all pairs; online: pending pairs
        self._targets: list[np.ndarray] = []
        self.last_update_time_s = 0.0
        self._pairs_seen = 0

    @property
    def sample_count(self) -> int:
        return 0 if self._learner is None else int(self._learner.n_samples)

    @property
    def pairs_seen(self) -> int:
        return self._pairs_seen

    @property
    def pending_count(self) -> int:
        """Pairs stored but not yet given to the learner (batch: all pairs)."""
        return len(self._features)

    def estimate(self, obs: Observation) -> np.ndarray:
        x_hat = obs.y + obs.gamma
        if self._learner is not None and self._learner.n_samples > 0:
            feature = feature_vector(obs.y, obs.gamma, obs.extra, self.feature_set)
            x_hat += np.asarray(self._learner.predict(feature[None, :]))[0]
        return x_hat

    def add_training_pair(self, pair: TrainingPair) -> None:
        self._features.append(feature_vector(pair.y, pair.gamma, pair.extra, self.feature_set))
        self._targets.append(pair.x_true - (pair.y + pair.gamma))
        self._pairs_seen += 1

    def train_pending(self) -> int:
        """Online, pair by pair: learn every queued pair now (eqs. 9-10); a no-op (0) otherwise."""
        if not self.train_every_step or not self._features:
            return 0
        x, z = np.array(self._features), np.array(self._targets)
        self._features.clear()
        self._targets.clear()
        t0 = time.perf_counter()
        for i in range(x.shape[0]):  # one incremental (and decremental) update per pair
            self._learner.partial_fit(x[i:i + 1], z[i:i + 1])
        self.last_update_time_s = (time.perf_counter() - t0) / x.shape[0]
        return int(x.shape[0])

    def episode_job(self) -> Callable[[], Any] | None:
        """A *new* learner (batch: refitted on every pair so far; online: a copy given the new pairs).

        Pairs added meanwhile wait for the next episode. Online learning pair
        by pair has no episode job.
        """
        if not self._features or self.train_every_step:
            return None
        x = np.array(self._features)
        z = np.array(self._targets)
        if self.mode == "batch":
            factory = self._factory

            def train() -> Any:
                learner = factory()
                learner.fit(x, z)
                return learner
        else:
            current = self._learner
            self._features.clear()
            self._targets.clear()

            def train() -> Any:
                learner = copy.deepcopy(current)  # the live one keeps serving estimate()
                learner.partial_fit(x, z)
                return learner

        return train

    def install(self, result: Any) -> None:
        self._learner = result

    def get_state(self) -> dict[str, Any]:
        """Batch: all collected pairs (refitted on restore); online: the learner state and pending pairs."""
        state: dict[str, Any] = {
            "features": np.array(self._features, dtype=float).reshape(-1, self.feature_dim),
            "targets": np.array(self._targets, dtype=float).reshape(-1, 2),
            "trained_count": self.sample_count,
        }
        if self.mode == "online":
            for key, value in self._learner.get_state().items():
                state[f"learner.{key}"] = value
        return state

    def set_state(self, state: Mapping[str, Any]) -> None:
        feats = np.asarray(state["features"], dtype=float)
        if feats.size and (feats.ndim != 2 or feats.shape[1] != self.feature_dim):
            raise ValueError(f"state features have shape {feats.shape}, not (n, {self.feature_dim}) of "
                             f"feature set {self.feature_set!r}")
        feats = feats.reshape(-1, self.feature_dim)
        targs = np.asarray(state["targets"], dtype=float).reshape(-1, 2)
        if feats.shape[0] != targs.shape[0] or not (
            np.isfinite(feats).all() and np.isfinite(targs).all()
        ):
            raise ValueError("state features/targets must be finite and of equal length")
        self._features = list(feats)
        self._targets = list(targs)
        if self.mode == "online":
            learner_state = {
                k[len("learner.") :]: state[k] for k in state if k.startswith("learner.")
            }
            if isinstance(self._learner, StandardizedLearner):
                self._learner.set_state(learner_state, type(self._learner.inner))
            else:
                self._learner = type(self._learner).from_state(learner_state)
        else:
            trained = int(state["trained_count"])
            if trained:
                learner = self._factory()
                learner.fit(feats[:trained], targs[:trained])
                self._learner = learner
            else:
                self._learner = None
