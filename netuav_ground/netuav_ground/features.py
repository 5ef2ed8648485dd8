"""The learners' features and their scaling, shared by the learning methods (imports no method).

* :data:`FEATURE_SETS`, :func:`feature_vector`, :func:`feature_dim` -- what a learner sees.
* :class:`StandardizedLearner` -- a learner behind a fixed per-feature standardisation.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["LearnerFactory", "FEATURE_SETS", "EXTRA_DIM", "SCALER_WARMUP_PAIRS", "feature_vector", "feature_dim",
           "StandardizedLearner"]

LearnerFactory = Callable[[], Any]

#: What the learner sees: the paper's {y, gamma} (4-D), or that plus the
#: observed velocity and the input the UAV applied when it was measured (8-D;
#: beyond the paper).
FEATURE_SETS = ("paper", "extended")
#: Observation fields beyond the position that the ``extended`` set uses:
#: velocity (vx, vy) m/s and applied input (ux, uy), both from the same message.
EXTRA_DIM = 4
#: Pairs an online learner with standardised features waits for before it
#: fixes the feature scale (the scale of a kernel model cannot change later).
SCALER_WARMUP_PAIRS = 100


def feature_vector(y: np.ndarray, gamma: np.ndarray, extra: np.ndarray, feature_set: str) -> np.ndarray:
    """The learner's input for one step: ``[y, gamma]`` or ``[y, gamma, extra]``."""
    if feature_set == "paper":
        return np.concatenate([y, gamma])
    return np.concatenate([y, gamma, extra])


def feature_dim(feature_set: str) -> int:
    """Length of :func:`feature_vector` for ``feature_set``."""
    return 4 if feature_set == "paper" else 4 + EXTRA_DIM


class StandardizedLearner:
    """A learner behind a fixed per-feature standardisation ``(x - mean) / std``.

    ``fit`` (batch) sets the scale from its data every time; ``partial_fit``
    (online) holds the first :data:`SCALER_WARMUP_PAIRS` rows back, fixes the
    scale on them and from then on passes every row through, because the
    kernel matrix of an online learner is only valid for one scale.
    """

    def __init__(self, inner: Any, warmup: int = SCALER_WARMUP_PAIRS) -> None:
        self.inner = inner
        self.warmup = int(warmup)
        self.mean: np.ndarray | None = None
        self.scale: np.ndarray | None = None
        self._held_x: list[np.ndarray] = []
        self._held_y: list[np.ndarray] = []

    @property
    def n_samples(self) -> int:
        return int(self.inner.n_samples) if self.mean is not None else 0

    def _set_scale(self, x: np.ndarray) -> None:
        std = x.std(axis=0)
        self.mean = x.mean(axis=0)
        self.scale = np.where(std > 1e-9, std, 1.0)  # a constant feature keeps its unit

    def _transform(self, x: np.ndarray) -> np.ndarray:
        assert self.mean is not None and self.scale is not None
        return (x - self.mean) / self.scale

    def fit(self, x: np.ndarray, z: np.ndarray) -> StandardizedLearner:
        self._set_scale(np.asarray(x, dtype=float))
        self.inner.fit(self._transform(x), z)
        return self

    def partial_fit(self, x: np.ndarray, z: np.ndarray) -> StandardizedLearner:
        if self.mean is None:
            self._held_x.extend(np.atleast_2d(x))
            self._held_y.extend(np.atleast_2d(z))
            if len(self._held_x) < self.warmup:
                return self
            x, z = np.array(self._held_x), np.array(self._held_y)
            self._held_x, self._held_y = [], []
            self._set_scale(x)
        self.inner.partial_fit(self._transform(np.atleast_2d(x)), np.atleast_2d(z))
        return self

    def predict(self, x: np.ndarray) -> np.ndarray:
        if self.mean is None:
            return np.zeros((np.atleast_2d(x).shape[0], 2))
        return np.asarray(self.inner.predict(self._transform(np.atleast_2d(x))))

    def get_state(self) -> dict[str, Any]:
        state = {f"inner.{k}": v for k, v in self.inner.get_state().items()} if self.mean is not None else {}
        state["scaler_mean"] = np.zeros(0) if self.mean is None else self.mean
        state["scaler_scale"] = np.zeros(0) if self.scale is None else self.scale
        state["held_x"] = np.array(self._held_x, dtype=float)
        state["held_y"] = np.array(self._held_y, dtype=float)
        return state

    def set_state(self, state: dict[str, Any], inner_type: Any) -> None:
        mean = np.asarray(state["scaler_mean"], dtype=float)
        if mean.size:
            self.mean = mean
            self.scale = np.asarray(state["scaler_scale"], dtype=float)
            self.inner = inner_type.from_state({k[len("inner."):]: state[k] for k in state if k.startswith("inner.")})
        self._held_x = list(np.asarray(state["held_x"], dtype=float))
        self._held_y = list(np.asarray(state["held_y"], dtype=float))
