"""Downlink delay compensation (paper eq. 4 and eq. 11, Sec. V).

* :func:`delay_steps` -- the "nearest integer" ``floor(f_l * tau + 0.5)``.
* :func:`linear_compensation` -- ``gamma`` of eq. 4.
* :class:`InputHistory` -- ring of the ground station's applied inputs.
* :class:`StateEstimator` -- ``x_hat = y + gamma + f(y, gamma)`` (eq. 11).
* :class:`TrainingPairCollector` -- forms training pairs from late
  observations without a side channel (Sec. V).
"""

from __future__ import annotations

import copy
import math
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from netuav_common.arrays import finite_array
from netuav_common.timing import delay_steps

from .lssvr import LSSVR, OnlineLSSVR
from .planning_model import PlanningModel

__all__ = [
    "delay_steps",
    "linear_compensation",
    "InputHistory",
    "StateEstimator",
    "TrainingPairCollector",
    "ESTIMATOR_MODES",
    "FEATURE_SETS",
    "EXTRA_DIM",
    "StandardizedLearner",
    "feature_vector",
]

#: Every compensation mode, the one list the ground station, the simulator and
#: the experiments use. ``oracle`` is the bound: the true current state.
ESTIMATOR_MODES = ("none", "linear", "batch", "online", "oracle")


def linear_compensation(
    input_history: np.ndarray, delay_s: float, model: PlanningModel
) -> np.ndarray:
    """Linear delay compensation ``gamma`` of eq. 4.

    ``gamma = sum_{j=0}^{n-1} A^j B u(k-1-j)`` with
    ``n = delay_steps(delay_s, model.control_period)``.

    Parameters
    ----------
    input_history : array_like, shape (H, 2) or (H, N, 2)
        Applied inputs, newest first: ``input_history[0] = u(k-1)``.
    delay_s : float
        Downlink delay ``tau_d`` in seconds (>= 0).
    model : PlanningModel

    Returns
    -------
    np.ndarray, shape (2,) or (N, 2)
        If the delay needs more steps than the history holds, only the
        available ``H`` inputs are summed (inputs before the history start are
        unknown and treated as zero).
    """
    hist = np.asarray(input_history, dtype=float)
    if hist.ndim not in (2, 3) or hist.shape[-1] != 2:
        raise ValueError(f"input_history must have shape (H, 2) or (H, N, 2), got {hist.shape}")
    if not np.isfinite(hist).all():
        raise ValueError("input_history must contain only finite values")
    n = min(delay_steps(delay_s, model.control_period), hist.shape[0])
    a, b = model.A, model.B
    gamma = np.zeros(hist.shape[1:])
    # Horner form from the oldest used input: gamma <- A gamma + B u(k-1-j).
    for j in range(n - 1, -1, -1):
        gamma = gamma @ a.T + hist[j] @ b.T
    return gamma


class InputHistory:
    """Ring buffer of the applied first inputs ``u(k)`` of N UAVs.

    Each entry is written twice (at ``p`` and ``p + length``) so that the
    newest-first window is always one contiguous slice.

    Parameters
    ----------
    n_uav : int
        Number of UAVs (>= 1).
    length : int
        Capacity in steps (>= 1).
    """

    def __init__(self, n_uav: int, length: int) -> None:
        for name, value in (("n_uav", n_uav), ("length", length)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        self.n_uav = n_uav
        self.length = length
        self._buf = np.zeros((2 * length, n_uav, 2))
        self._pos = length  # index of the newest entry in the lower copy (after a push)
        self._count = 0

    def __len__(self) -> int:
        return self._count

    def push(self, u: np.ndarray) -> None:
        """Append the newest inputs.

        Parameters
        ----------
        u : array_like, shape (N, 2)
        """
        arr = finite_array("u", u, (self.n_uav, 2))
        self._pos = (self._pos - 1) % self.length
        self._buf[self._pos] = arr
        self._buf[self._pos + self.length] = arr
        self._count = min(self._count + 1, self.length)

    def as_array(self) -> np.ndarray:
        """Stored inputs, newest first, shape (count, N, 2) with count <= length."""
        return self._buf[self._pos : self._pos + self._count].copy()

    def clear(self) -> None:
        """Drop all stored inputs."""
        self._count = 0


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


class StateEstimator:
    """Delay-compensated state estimate of one UAV (eq. 11).

    Modes
    -----
    ``"none"``
        ``x_hat = y``.
    ``"linear"``
        ``x_hat = y + gamma`` (eq. 4).
    ``"batch"``
        ``x_hat = y + gamma + f(features)``; :meth:`end_episode` refits a batch
        :class:`~netuav_ground.lssvr.LSSVR` on all pairs collected so far.
    ``"online"``
        Same estimate with an :class:`~netuav_ground.lssvr.OnlineLSSVR` of fixed
        budget. With ``train_every_step`` (the paper's online learning) every
        pair is queued by :meth:`add_training_pair` and learned at the next
        :meth:`train_pending` (incremental add, decremental prune at the
        budget); otherwise the episode's pairs are learned at :meth:`end_episode`.
    ``"oracle"``
        Not an estimator: the owner uses the true state. Here it behaves as
        ``linear`` (the owner's fallback when no true state is at hand).

    The learner's features are :func:`feature_vector` of ``feature_set``,
    standardised if ``standardize``; its target the residual
    ``x_true - (y + gamma)``. Before any training the learned term is 0.

    Parameters
    ----------
    mode : str
        One of ``ESTIMATOR_MODES``.
    model : PlanningModel
        Planning model (kept for the owner's ``gamma`` computation).
    c, length_scale : float
        LS-SVR hyper-parameters (ignored if ``learner_factory`` is given).
    budget : int
        Online sample budget.
    train_every_step : bool
        Online mode only (ignored otherwise): learn every pair as it comes.
    feature_set : str
        One of ``FEATURE_SETS``.
    standardize : bool
        Standardise the features (see :class:`StandardizedLearner`).
    learner_factory : callable, optional
        Zero-argument factory of the learner: must provide ``fit(X, Y)`` and
        ``predict`` (batch) or ``partial_fit(X, Y)`` and ``predict`` (online),
        plus ``n_samples``; ``get_state`` / ``from_state`` for checkpointing.
    """

    def __init__(
        self,
        mode: str,
        model: PlanningModel,
        learner_factory: LearnerFactory | None = None,
        *,
        c: float = 10.0,
        length_scale: float = 1.0,
        budget: int = 3000,
        train_every_step: bool = True,
        feature_set: str = "paper",
        standardize: bool = False,
    ) -> None:
        if mode not in ESTIMATOR_MODES:
            raise ValueError(f"mode must be one of {ESTIMATOR_MODES}, got {mode!r}")
        if not isinstance(model, PlanningModel):
            raise ValueError(f"model must be a PlanningModel, got {type(model).__name__}")
        if feature_set not in FEATURE_SETS:
            raise ValueError(f"learner.features must be one of {', '.join(FEATURE_SETS)}, got {feature_set!r}")
        self.mode = mode
        self.model = model
        self.train_every_step = bool(train_every_step) and mode == "online"
        self.feature_set = feature_set
        self.feature_dim = feature_dim(feature_set)
        self.standardize = bool(standardize)
        if learner_factory is None:
            learner_factory = _default_factory(mode, c, length_scale, budget, self.standardize)
        self._factory = learner_factory
        self._learner: Any = learner_factory() if mode == "online" else None
        self._features: list[np.ndarray] = []  # batch: all pairs; online: pending pairs
        self._targets: list[np.ndarray] = []
        self._last_update_time_s = 0.0
        self.pairs_seen = 0  # training pairs given to this estimator

    @property
    def uses_learner(self) -> bool:
        """Whether the mode has a learned term."""
        return self.mode in ("batch", "online")

    @property
    def sample_count(self) -> int:
        """Number of samples the learner currently holds (0 without learner)."""
        if self._learner is None:
            return 0
        return int(self._learner.n_samples)

    @property
    def pending_count(self) -> int:
        """Pairs stored but not yet given to the learner (batch: all pairs)."""
        return len(self._features)

    @property
    def last_update_time_s(self) -> float:
        """Wall time (duration, s) of the most recent learner update; 0 if none."""
        return self._last_update_time_s

    def _extra(self, extra: np.ndarray | None) -> np.ndarray:
        return np.zeros(EXTRA_DIM) if extra is None else finite_array("extra", extra, (EXTRA_DIM,))

    def estimate(self, y: np.ndarray, gamma: np.ndarray, extra: np.ndarray | None = None) -> np.ndarray:
        """State estimate ``x_hat(k)`` from the delayed observation.

        Parameters
        ----------
        y : array_like, shape (2,)
            Delayed observation ``y(k | k - tau_d)``.
        gamma : array_like, shape (2,)
            Linear compensation of eq. 4.
        extra : array_like, shape (4,), optional
            Observed velocity and applied input (``extended`` features; zeros if None).

        Returns
        -------
        np.ndarray, shape (2,)
        """
        ya = finite_array("y", y, (2,))
        if self.mode == "none":
            return ya.copy()
        ga = finite_array("gamma", gamma, (2,))
        x_hat = ya + ga
        if self._learner is not None and self._learner.n_samples > 0:
            feature = feature_vector(ya, ga, self._extra(extra), self.feature_set)
            x_hat += np.asarray(self._learner.predict(feature[None, :]))[0]
        return x_hat

    def add_training_pair(self, y: np.ndarray, gamma: np.ndarray, x_true: np.ndarray,
                          extra: np.ndarray | None = None) -> None:
        """Store one training pair (ignored in modes without a learner).

        Parameters
        ----------
        y, gamma, x_true : array_like, shape (2,)
            Delayed observation, linear compensation and the true state at
            the same control step.
        extra : array_like, shape (4,), optional
            Observed velocity and applied input that went with ``y``.
        """
        ya = finite_array("y", y, (2,))
        ga = finite_array("gamma", gamma, (2,))
        xa = finite_array("x_true", x_true, (2,))
        ea = self._extra(extra)
        if not self.uses_learner:
            return
        self._features.append(feature_vector(ya, ga, ea, self.feature_set))
        self._targets.append(xa - (ya + ga))
        self.pairs_seen += 1

    def train_pending(self) -> int:
        """Online, pair by pair: learn every queued pair now (eqs. 9-10); returns how many.

        A no-op (0) in the other modes and in the per-episode online variant.
        """
        if not self.train_every_step or not self._features:
            return 0
        x, z = np.array(self._features), np.array(self._targets)
        self._features.clear()
        self._targets.clear()
        t0 = time.perf_counter()
        for i in range(x.shape[0]):  # one incremental (and decremental) update per pair
            self._learner.partial_fit(x[i:i + 1], z[i:i + 1])
        self._last_update_time_s = (time.perf_counter() - t0) / x.shape[0]
        return int(x.shape[0])

    def end_episode(self) -> None:
        """Train on the collected pairs (batch: refit on all; online: add new)."""
        job = self.episode_job()
        if job is not None:
            self.install_learner(*job())

    def episode_job(self) -> Callable[[], tuple[Any, float]] | None:
        """Take the episode's pairs now; return the training as a job, or None if nothing to learn.

        The job builds a *new* learner (batch: refitted on every pair so far;
        online: a copy of the current one given the new pairs) and touches
        nothing of this estimator, so it may run in another thread while
        :meth:`estimate` goes on with the current learner. Install its result
        with :meth:`install_learner`. Pairs added meanwhile wait for the next
        episode. Online learning pair by pair has no episode job.

        Returns
        -------
        callable or None
            ``job() -> (learner, seconds it took)``.
        """
        if not self.uses_learner or not self._features or self.train_every_step:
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

        def job() -> tuple[Any, float]:
            t0 = time.perf_counter()
            learner = train()
            return learner, time.perf_counter() - t0

        return job

    def install_learner(self, learner: Any, update_time_s: float) -> None:
        """Make ``learner`` (from an :meth:`episode_job`) the one :meth:`estimate` uses."""
        self._learner = learner
        self._last_update_time_s = float(update_time_s)

    def get_state(self) -> dict[str, Any]:
        """Plain-array state for ``np.savez``; learner keys are prefixed ``learner.``.

        Batch mode stores all collected pairs (the learner is refitted on
        restore); online mode stores the learner state and pending pairs.
        """
        state: dict[str, Any] = {
            "mode": self.mode,
            "features": np.array(self._features, dtype=float).reshape(-1, self.feature_dim),
            "targets": np.array(self._targets, dtype=float).reshape(-1, 2),
            "trained_count": self.sample_count,
        }
        if self.mode == "online":
            for key, value in self._learner.get_state().items():
                state[f"learner.{key}"] = value
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore from :meth:`get_state` output (also an ``np.load`` archive)."""
        mode = str(state["mode"])
        if mode != self.mode:
            raise ValueError(f"state mode {mode!r} does not match estimator mode {self.mode!r}")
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
        elif self.mode == "batch":
            trained = int(state["trained_count"])
            if trained:
                learner = self._factory()
                learner.fit(feats[:trained], targs[:trained])
                self._learner = learner
            else:
                self._learner = None


class TrainingPairCollector:
    """Pairs recorded ``(y, gamma)`` with true states that arrive late (Sec. V).

    At every control step the ground station calls :meth:`record` with the
    step time ``t_k`` and the ``(y_k, gamma_k)`` it used.  When an observation
    stamped ``s`` arrives (the UAV's true state at time ``s``), :meth:`match`
    returns and removes every record with ``|t - s| <= tolerance_s``.  Records
    older than ``max_age_s`` relative to the newest time seen (recorded or
    matched) are discarded, and at most ``max_records`` are kept, so memory is
    bounded.

    Parameters
    ----------
    tolerance_s : float
        Matching tolerance in seconds (>= 0).
    max_age_s : float
        Maximum age of an unmatched record in seconds (> 0).
    max_records : int
        Hard cap on stored records (>= 1); the oldest are dropped first.
    """

    def __init__(
        self, tolerance_s: float, max_age_s: float = 10.0, max_records: int = 10000
    ) -> None:
        if not math.isfinite(tolerance_s) or tolerance_s < 0:
            raise ValueError(f"tolerance_s must be a finite number >= 0, got {tolerance_s!r}")
        if not math.isfinite(max_age_s) or max_age_s <= 0:
            raise ValueError(f"max_age_s must be a finite number > 0, got {max_age_s!r}")
        if not isinstance(max_records, int) or isinstance(max_records, bool) or max_records < 1:
            raise ValueError(f"max_records must be an integer >= 1, got {max_records!r}")
        self.tolerance_s = float(tolerance_s)
        self.max_age_s = float(max_age_s)
        self._records: deque[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = deque(maxlen=max_records)
        self._latest = -math.inf

    def __len__(self) -> int:
        return len(self._records)

    def _expire(self) -> None:
        horizon = self._latest - self.max_age_s
        # Records are kept in time order, so expired ones are at the front.
        while self._records and self._records[0][0] < horizon:
            self._records.popleft()

    def record(self, t: float, y: np.ndarray, gamma: np.ndarray, extra: np.ndarray | None = None) -> None:
        """Record the observation and compensation used at control time ``t``.

        Parameters
        ----------
        t : float
            Control-step time in seconds (finite).
        y, gamma : array_like, shape (2,)
        extra : array_like, shape (4,), optional
            Observed velocity and applied input that went with ``y`` (zeros if None).
        """
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        item = (
            float(t),
            finite_array("y", y, (2,)).copy(),
            finite_array("gamma", gamma, (2,)).copy(),
            np.zeros(EXTRA_DIM) if extra is None else finite_array("extra", extra, (EXTRA_DIM,)).copy(),
        )
        if self._records and t < self._records[-1][0]:
            # Out-of-order record: insert at its place to keep the deque sorted.
            idx = next(i for i, r in enumerate(self._records) if r[0] > t)
            self._records.insert(idx, item)
        else:
            self._records.append(item)
        self._latest = max(self._latest, float(t))
        self._expire()

    def match(self, stamp: float, x: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """Pair records near ``stamp`` with the true state ``x``.

        Parameters
        ----------
        stamp : float
            Measurement time of ``x`` in seconds.
        x : array_like, shape (2,)
            True state of the UAV at ``stamp``.

        Returns
        -------
        list of (y, gamma, extra, x)
            Matched items, in time order; they are removed from the collector.
        """
        if not math.isfinite(stamp):
            raise ValueError(f"stamp must be finite, got {stamp!r}")
        xa = finite_array("x", x, (2,)).copy()
        matched: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        kept: deque[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = deque(maxlen=self._records.maxlen)
        for rec in self._records:
            if abs(rec[0] - stamp) <= self.tolerance_s:
                matched.append((rec[1], rec[2], rec[3], xa))
            else:
                kept.append(rec)
        self._records = kept
        self._latest = max(self._latest, float(stamp))
        self._expire()
        return matched
