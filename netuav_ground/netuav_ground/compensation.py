"""Downlink delay compensation (paper eq. 4 and eq. 11, Sec. V).

* :func:`delay_steps` -- the "nearest integer" ``floor(f_l * tau + 0.5)``.
* :func:`linear_compensation` -- ``gamma`` of eq. 4.
* :class:`InputHistory` -- ring of the ground station's applied inputs.
* :class:`StateEstimator` -- one UAV's estimator (a method of
  :mod:`netuav_ground.methods` or a plugin), behind the fallback to linear
  compensation.
* :class:`TrainingPairCollector` -- forms training pairs from late
  observations without a side channel (Sec. V).
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from netuav_common.arrays import finite_array
from netuav_common.timing import delay_steps
from netuav_common.validation import int_at_least

from .estimator_api import Estimator, EstimatorContext, Observation, TrainingPair
from .estimators import estimator_factory, validate_estimator_parameters
from .features import EXTRA_DIM
from .planning_model import PlanningModel

__all__ = [
    "delay_steps",
    "linear_compensation",
    "InputHistory",
    "StateEstimator",
    "TrainingPairCollector",
]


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
    """Ring buffer of the applied first inputs ``u(k)`` of N UAVs (or, with ``steps``, whole plans).

    Each entry is written twice (at ``p`` and ``p + length``) so that the
    newest-first window is always one contiguous slice.

    Parameters
    ----------
    n_uav : int
        Number of UAVs (>= 1).
    length : int
        Capacity in steps (>= 1).
    steps : int, optional
        Entries are plans of shape (steps, N, 2) instead of inputs (N, 2).
    """

    def __init__(self, n_uav: int, length: int, steps: int | None = None) -> None:
        for name, value in (("n_uav", n_uav), ("length", length), ("steps", 1 if steps is None else steps)):
            int_at_least(value, name, 1)
        self.n_uav = n_uav
        self.length = length
        self._entry: tuple[int, ...] = (n_uav, 2) if steps is None else (steps, n_uav, 2)
        self._buf = np.zeros((2 * length, *self._entry))
        self._pos = length  # index of the newest entry in the lower copy (after a push)
        self._count = 0

    def __len__(self) -> int:
        return self._count

    def push(self, u: np.ndarray) -> None:
        """Append the newest inputs.

        Parameters
        ----------
        u : array_like, shape (N, 2) (or (steps, N, 2))
        """
        arr = finite_array("u", u, self._entry)
        self._pos = (self._pos - 1) % self.length
        self._buf[self._pos] = arr
        self._buf[self._pos + self.length] = arr
        self._count = min(self._count + 1, self.length)

    def as_array(self) -> np.ndarray:
        """Stored inputs, newest first, shape (count, N, 2) with count <= length."""
        return self._buf[self._pos : self._pos + self._count].copy()

    def view(self) -> np.ndarray:
        """As :meth:`as_array`, without a copy: a read-only view, valid until the next push."""
        out = self._buf[self._pos : self._pos + self._count].view()
        out.flags.writeable = False
        return out

    def clear(self) -> None:
        """Drop all stored inputs."""
        self._count = 0


# -- what the ground station holds per UAV -------------------------------------------------
_UNVALIDATED: Any = object()  # StateEstimator's config not given (None may be a method's config)
#: At most one warning per UAV about a failing method per this many seconds.
FAILURE_LOG_PERIOD_S = 10.0
_log = logging.getLogger(__name__)


class StateEstimator:
    """One UAV's estimator, found by name, behind the documented fallback.

    The method comes from :func:`~netuav_ground.estimators.estimator_factory`
    (``mode``) with its own parameters: ``config``, already validated (the
    ground configuration validates once for the whole fleet), or else
    ``params`` (the ``estimator.*`` keys without the prefix), validated here.
    Whatever it does, the station goes on: an estimate that raises, is not
    finite or is not of shape (2,) is replaced by the linear compensation
    ``y + gamma`` (eq. 4) and counted in :attr:`fallbacks`; a training call
    that raises is counted in :attr:`training_errors`. Both are logged, at
    most once per :data:`FAILURE_LOG_PERIOD_S` per UAV. Other attributes
    (``pending_count``, ``train_every_step``, ...) are the method's.

    Parameters
    ----------
    mode : str
        An installed method (:func:`~netuav_ground.estimators.installed_estimators`).
    model : PlanningModel
        Planning model (kept for the owner's ``gamma`` computation).
    params : mapping, optional
        The method's own parameters, if ``config`` is not given.
    uav_index : int
        0-based UAV index (for the method and the log).
    config : optional
        The method's validated config (``validate_parameters``' result).
    """

    def __init__(
        self,
        mode: str,
        model: PlanningModel,
        params: Mapping[str, Any] | None = None,
        *,
        uav_index: int = 0,
        config: Any = _UNVALIDATED,
    ) -> None:
        if not isinstance(model, PlanningModel):
            raise ValueError(f"model must be a PlanningModel, got {type(model).__name__}")
        factory = estimator_factory(mode)
        if config is _UNVALIDATED:
            config = validate_estimator_parameters(mode, params or {})
        context = EstimatorContext(model=model, uav_index=uav_index)
        self.mode = mode
        self.model = model
        self.uav_index = uav_index
        self.context = context
        self.method: Estimator = factory(config, context)
        self.fallbacks = 0  # estimates replaced by y + gamma
        self.training_errors = 0  # training calls that raised
        self.last_failure = ""
        self._last_update_time_s = 0.0
        self._logged_at = -math.inf

    def __getattr__(self, name: str) -> Any:
        if name == "method":  # not yet set (during construction)
            raise AttributeError(name)
        return getattr(self.method, name)

    @property
    def needs_truth(self) -> bool:
        """Whether the owner must hand the true current state (the oracle)."""
        return bool(self.method.needs_truth)

    @property
    def uses_learner(self) -> bool:
        """Whether the method learns from training pairs."""
        return bool(self.method.learns)

    @property
    def sample_count(self) -> int:
        """Samples the method holds now (0 without learning)."""
        return int(self.method.sample_count)

    @property
    def pairs_seen(self) -> int:
        """Training pairs given to the method."""
        return int(self.method.pairs_seen)

    @property
    def last_update_time_s(self) -> float:
        """Wall time (duration, s) of the most recent learner update; 0 if none."""
        return float(getattr(self.method, "last_update_time_s", self._last_update_time_s))

    def _failed(self, what: str, exc_text: str) -> None:
        self.last_failure = f"{what}: {exc_text}"
        now = time.monotonic()
        if now - self._logged_at >= FAILURE_LOG_PERIOD_S:
            self._logged_at = now
            _log.warning("compensation %r, UAV %d: %s (fallbacks so far %d, training errors %d); "
                         "using linear compensation for failed estimates", self.mode, self.uav_index + 1,
                         self.last_failure, self.fallbacks, self.training_errors)

    def estimate_observation(self, obs: Observation) -> np.ndarray:
        """The method's estimate of ``obs``, or ``obs.y + obs.gamma`` if it failed."""
        try:
            x_hat = np.asarray(self.method.estimate(obs), dtype=float)
            if x_hat.shape == (2,) and np.isfinite(x_hat).all():
                return x_hat
            problem = f"returned shape {x_hat.shape}" if x_hat.shape != (2,) else "returned a non-finite value"
        except Exception as exc:  # noqa: BLE001 - a plugin may raise anything; the station goes on
            problem = f"raised {type(exc).__name__}: {exc}"
        self.fallbacks += 1
        self._failed("estimate", problem)
        return obs.y + obs.gamma

    def estimate(self, y: np.ndarray, gamma: np.ndarray, extra: np.ndarray | None = None, *,
                 age_s: float = 0.0) -> np.ndarray:
        """Estimate from ``y`` and ``gamma`` alone (no input history, stamp = now); see :meth:`estimate_observation`."""
        ya = finite_array("y", y, (2,))
        ga = finite_array("gamma", gamma, (2,))
        ea = np.zeros(EXTRA_DIM) if extra is None else finite_array("extra", extra, (EXTRA_DIM,))
        empty = np.zeros((0, 2))
        return self.estimate_observation(Observation(
            y=ya, stamp_s=-age_s, age_s=age_s, now_s=0.0, gamma=ga, extra=ea, inputs=empty,
            input_times_s=np.zeros(0), control_period=self.model.control_period))

    def add_training_pair(self, y: np.ndarray, gamma: np.ndarray, x_true: np.ndarray,
                          extra: np.ndarray | None = None) -> None:
        """Hand one training pair to a learning method (ignored by the others).

        Parameters
        ----------
        y, gamma, x_true : array_like, shape (2,)
            Delayed observation, linear compensation and the true state at
            the same control step.
        extra : array_like, shape (4,), optional
            Observed velocity and applied input that went with ``y``.
        """
        pair = TrainingPair(y=finite_array("y", y, (2,)), gamma=finite_array("gamma", gamma, (2,)),
                            extra=np.zeros(EXTRA_DIM) if extra is None else finite_array("extra", extra, (EXTRA_DIM,)),
                            x_true=finite_array("x_true", x_true, (2,)))
        if not self.method.learns:
            return
        try:
            self.method.add_training_pair(pair)
        except Exception as exc:  # noqa: BLE001 - see estimate_observation
            self.training_errors += 1
            self._failed("add_training_pair", f"raised {type(exc).__name__}: {exc}")

    def train_pending(self) -> int:
        """Let the method learn the pairs given since the last call; returns how many."""
        try:
            return int(self.method.train_pending())
        except Exception as exc:  # noqa: BLE001 - see estimate_observation
            self.training_errors += 1
            self._failed("train_pending", f"raised {type(exc).__name__}: {exc}")
            return 0

    def end_episode(self) -> None:
        """Run the method's episode training now (batch: refit on all; online: add new)."""
        job = self.episode_job()
        if job is not None:
            self.install_learner(*job())

    def episode_job(self) -> Callable[[], tuple[Any, float]] | None:
        """Take the episode's pairs now; return the training as a job, or None if nothing to learn.

        The job touches nothing of this estimator, so it may run in another
        thread while estimates go on; install its result with
        :meth:`install_learner`. A job that raises yields ``None`` (counted
        in :attr:`training_errors` when installed).

        Returns
        -------
        callable or None
            ``job() -> (result, seconds it took)``.
        """
        try:
            train = self.method.episode_job() if self.method.learns else None
        except Exception as exc:  # noqa: BLE001 - see estimate_observation
            self.training_errors += 1
            self._failed("episode_job", f"raised {type(exc).__name__}: {exc}")
            return None
        if train is None:
            return None

        def job() -> tuple[Any, float]:
            t0 = time.perf_counter()
            try:
                result = train()
            except Exception as exc:  # noqa: BLE001 - reported when installed, on the owner's thread
                result = _FailedJob(f"raised {type(exc).__name__}: {exc}")
            return result, time.perf_counter() - t0

        return job

    def install_learner(self, result: Any, update_time_s: float) -> None:
        """Make the result of an :meth:`episode_job` the one estimates use."""
        if isinstance(result, _FailedJob):
            self.training_errors += 1
            self._failed("episode training", result.message)
            return
        try:
            self.method.install(result)
        except Exception as exc:  # noqa: BLE001 - see estimate_observation
            self.training_errors += 1
            self._failed("install", f"raised {type(exc).__name__}: {exc}")
            return
        if hasattr(self.method, "last_update_time_s"):
            self.method.last_update_time_s = float(update_time_s)
        else:
            self._last_update_time_s = float(update_time_s)

    def get_state(self) -> dict[str, Any]:
        """Plain-array state for ``np.savez``: ``mode`` and the method's own keys."""
        return {"mode": self.mode, **self.method.get_state()}

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Restore from :meth:`get_state` output (also an ``np.load`` archive)."""
        mode = str(state["mode"])
        if mode != self.mode:
            raise ValueError(f"state mode {mode!r} does not match estimator mode {self.mode!r}")
        self.method.set_state({k: state[k] for k in state if k != "mode"})


@dataclass(frozen=True)
class _FailedJob:
    message: str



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
