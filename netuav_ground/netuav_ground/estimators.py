"""The estimator interface and the registry of compensation methods.

A compensation method turns one UAV's delayed observation into the state
estimate the MPC starts from, once per control step. It implements
:class:`Estimator`; the ground station builds one instance per UAV through
a factory found by name (the ``compensation`` parameter):

* the shipped methods (:data:`BUILTIN_ESTIMATORS`: ``none``, ``linear``,
  ``batch``, ``online``, ``oracle`` and the baselines ``model_predictor``
  and ``gp_residual``), then
* methods registered in this process with :func:`register_estimator`, then
* installed plugins: entry points of the group :data:`ENTRY_POINT_GROUP`
  (``netuav.estimators``), each naming a factory, usually an
  :class:`Estimator` subclass.

A factory has ``validate_parameters(params) -> config`` (the method's own
parameters, the ground station's ``estimator.<key>`` keys without the
prefix; raise ``ValueError`` naming ``estimator.<key>``) and is called as
``factory(config, context)`` with the validated config and an
:class:`EstimatorContext`. The ground station never trusts an instance's
output: :class:`~netuav_ground.compensation.StateEstimator` replaces an
estimate that raises, is not finite or has the wrong shape by the linear
compensation ``y + gamma`` (eq. 4) and counts it.
"""

from __future__ import annotations

import functools
import importlib.metadata
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

from netuav_common.errors import ConfigError
from netuav_common.typed_params import with_defaults

from .planning_model import PlanningModel

__all__ = [
    "ENTRY_POINT_GROUP",
    "BUILTIN_ESTIMATORS",
    "Observation",
    "TrainingPair",
    "EstimatorContext",
    "Estimator",
    "EstimatorFactory",
    "check_parameters",
    "register_estimator",
    "unregister_estimator",
    "installed_estimators",
    "describe_estimators",
    "estimator_factory",
    "validate_estimator_parameters",
]

#: The entry point group plugins register their factories in.
ENTRY_POINT_GROUP = "netuav.estimators"
#: The shipped methods, in this order (the first five are the paper's modes).
BUILTIN_ESTIMATORS = ("none", "linear", "batch", "online", "oracle", "model_predictor", "gp_residual")
#: Prefix of a method's own parameters among the ground station's.
PARAMETER_PREFIX = "estimator."


@dataclass(frozen=True)
class Observation:
    """What a method sees of one UAV at one control step (arrays are read-only).

    Attributes
    ----------
    y : np.ndarray, shape (2,)
        The newest delayed observation ``y(k | k - tau_d)`` of the planner state, x-y, m: the UAV's
        trajectory reference x* (``planner_state: reference``) or its measured position.
    stamp_s, age_s, now_s : float
        Its measurement stamp, its age ``now - stamp`` (>= 0) and the step time, s.
    gamma : np.ndarray, shape (2,)
        The linear compensation of eq. 4 over that age (the fallback is ``y + gamma``).
    extra : np.ndarray, shape (4,)
        Observed velocity (vx, vy), m/s, and the input the UAV applied (ux, uy), same message.
    inputs : np.ndarray, shape (H, 2)
        First inputs the station sent this UAV, newest first: ``inputs[0] = u(k-1)``.
    input_times_s : np.ndarray, shape (H,)
        When each of ``inputs`` was sent (the step time), s.
    control_period : float
        Control period T, s.
    plans : np.ndarray, shape (H, Nu, 2)
        The whole planned sequences sent with ``inputs`` (``plans[:, 0] == inputs``),
        newest first; a vehicle applies element ``round(age of the plan / T)`` of the
        newest one it holds.
    truth : np.ndarray or None
        The true current planner state, only for a method with ``needs_truth``.
    """

    y: np.ndarray
    stamp_s: float
    age_s: float
    now_s: float
    gamma: np.ndarray
    extra: np.ndarray
    inputs: np.ndarray
    input_times_s: np.ndarray
    control_period: float
    plans: np.ndarray | None = None
    truth: np.ndarray | None = None

    def inputs_since_stamp(self) -> tuple[np.ndarray, np.ndarray]:
        """The inputs sent at or after the stamp (newest first) and their send times."""
        keep = self.input_times_s >= self.stamp_s - 1e-9
        return self.inputs[keep], self.input_times_s[keep]


@dataclass(frozen=True)
class TrainingPair:
    """One training pair: what a step used, and the true state at that step (arrived later).

    ``y``, ``gamma`` and ``extra`` are as in :class:`Observation`; ``x_true``
    is the UAV's own position measured at that step's time, m.
    """

    y: np.ndarray
    gamma: np.ndarray
    extra: np.ndarray
    x_true: np.ndarray


@dataclass(frozen=True)
class EstimatorContext:
    """What the ground station tells a factory besides the method's own parameters.

    ``learner_*`` are the ground station's ``learner.*`` parameters (the
    LS-SVR's; a method may use ``learner_features`` to share its features).
    ``learner_factory`` overrides the LS-SVR learner (tests). Built by
    :class:`~netuav_ground.compensation.StateEstimator` (its ``context``).
    """

    model: PlanningModel
    uav_index: int
    learner_c: float
    learner_length_scale: float
    learner_budget: int
    train_every_step: bool
    learner_features: str
    learner_standardize: bool
    learner_factory: Callable[[], Any] | None = None


class Estimator(ABC):
    """One compensation method for one UAV.

    Subclasses implement :meth:`estimate`; everything else has a default for
    a method that does not learn. A learning method sets ``learns = True``
    and takes pairs incrementally (:meth:`add_training_pair`, then
    :meth:`train_pending` after each step's plans are out) and/or per episode
    (:meth:`episode_job`, whose result :meth:`install` makes current).
    :meth:`get_state` / :meth:`set_state` carry a checkpoint as plain arrays
    (``np.savez``).

    To be registered as a plugin the class is its own factory: it takes
    ``(config, context)`` and validates its parameters in the class method
    :meth:`validate_parameters`.
    """

    #: The owner must hand the true current state (``Observation.truth``): the oracle bound.
    needs_truth: ClassVar[bool] = False
    #: The method learns from training pairs (the harness trains it before its test).
    learns: ClassVar[bool] = False

    def __init__(self, config: Any = None, context: EstimatorContext | None = None) -> None:
        self.config = config
        self.context = context

    @classmethod
    def validate_parameters(cls, params: Mapping[str, Any]) -> Any:
        """Check the method's own parameters (keys without ``estimator.``); return its config.

        The default takes none. Raise ``ValueError`` naming ``estimator.<key>``.
        """
        return check_parameters(params, {})

    @abstractmethod
    def estimate(self, obs: Observation) -> np.ndarray:
        """The state estimate ``x_hat(k)``, shape (2,), from one delayed observation."""

    def add_training_pair(self, pair: TrainingPair) -> None:  # noqa: B027 - optional hook
        """Take one training pair (default: ignored)."""

    def train_pending(self) -> int:
        """Learn the pairs taken since the last call; return how many (default 0)."""
        return 0

    def episode_job(self) -> Callable[[], Any] | None:
        """The episode's training as a job that touches nothing of ``self``, or None.

        It may run in another thread while :meth:`estimate` goes on; its
        return value goes to :meth:`install`.
        """
        return None

    def install(self, result: Any) -> None:  # noqa: B027 - optional hook
        """Make the result of an :meth:`episode_job` current (default: ignored)."""

    def get_state(self) -> dict[str, Any]:
        """Plain arrays for a checkpoint (default: none)."""
        return {}

    def set_state(self, state: Mapping[str, Any]) -> None:  # noqa: B027 - optional hook
        """Restore from :meth:`get_state` output (default: nothing to restore)."""

    @property
    def sample_count(self) -> int:
        """Samples the method holds (0 if it does not learn)."""
        return 0

    @property
    def pairs_seen(self) -> int:
        """Training pairs it was given."""
        return 0


class EstimatorFactory(Protocol):
    """What the registry holds per name: a validator and a constructor."""

    def validate_parameters(self, params: Mapping[str, Any]) -> Any: ...

    def __call__(self, config: Any, context: EstimatorContext) -> Estimator: ...


def check_parameters(params: Mapping[str, Any], defaults: Mapping[str, Any]) -> dict[str, Any]:
    """``params`` over ``defaults``; a key ``defaults`` lacks is a ``ValueError`` naming ``estimator.<key>``."""
    return with_defaults(params, defaults, prefix=PARAMETER_PREFIX, always_allowed=())


_REGISTERED: dict[str, EstimatorFactory] = {}


def register_estimator(name: str, factory: EstimatorFactory) -> None:
    """Register ``factory`` under ``name`` in this process (a shipped name cannot be replaced)."""
    if name in BUILTIN_ESTIMATORS:
        raise ValueError(f"{name!r} is a shipped compensation method and cannot be replaced")
    _REGISTERED[name] = factory


def unregister_estimator(name: str) -> None:
    """Undo :func:`register_estimator` (no error if absent)."""
    _REGISTERED.pop(name, None)


def _builtin(name: str) -> EstimatorFactory:
    from . import baselines, compensation, lssvr_compensation  # the shipped methods import this module

    table: dict[str, EstimatorFactory] = {
        "none": compensation.NoCompensation, "linear": compensation.LinearCompensation,
        "batch": lssvr_compensation.BatchLSSVRCompensation, "online": lssvr_compensation.OnlineLSSVRCompensation,
        "oracle": compensation.OracleCompensation, "model_predictor": baselines.ModelPredictor,
        "gp_residual": baselines.GPResidual}
    return table[name]


@functools.lru_cache(maxsize=1)
def _plugin_entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    found: dict[str, importlib.metadata.EntryPoint] = {}
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        found.setdefault(ep.name, ep)
    return found


def installed_estimators() -> tuple[str, ...]:
    """Every selectable name: shipped, then registered, then plugins (sorted)."""
    extra = sorted((set(_REGISTERED) | set(_plugin_entry_points())) - set(BUILTIN_ESTIMATORS))
    return (*BUILTIN_ESTIMATORS, *extra)


def describe_estimators() -> list[tuple[str, str]]:
    """``(name, where it comes from)`` for every installed method (``check_scenario --list-estimators``)."""
    eps = _plugin_entry_points()
    rows = []
    for name in installed_estimators():
        if name in BUILTIN_ESTIMATORS:
            where = "shipped" + (f" (plugin {eps[name].value} ignored: name taken)" if name in eps else "")
        elif name in _REGISTERED:
            where = "registered in this process"
        else:
            ep = eps[name]
            dist = getattr(ep, "dist", None)
            where = f"plugin {ep.value}" + (f" ({dist.name} {dist.version})" if dist is not None else "")
        rows.append((name, where))
    return rows


def estimator_factory(name: str) -> EstimatorFactory:
    """The factory of ``name``; ``ValueError`` listing the installed ones if unknown or unloadable."""
    if name in BUILTIN_ESTIMATORS:
        return _builtin(name)
    if name in _REGISTERED:
        return _REGISTERED[name]
    eps = _plugin_entry_points()
    if name not in eps:
        raise ValueError(f"compensation must be one of {', '.join(installed_estimators())}; got {name!r}")
    try:
        factory = eps[name].load()
    except Exception as exc:  # noqa: BLE001 - whatever a broken plugin raises on import
        raise ValueError(f"compensation {name!r}: the plugin {eps[name].value} failed to load "
                         f"({type(exc).__name__}: {exc})") from exc
    if not callable(factory) or not callable(getattr(factory, "validate_parameters", None)):
        raise ValueError(f"compensation {name!r}: {eps[name].value} is not an estimator factory "
                         "(needs validate_parameters(params) and a call (config, context))")
    return factory  # type: ignore[no-any-return]


def validate_estimator_parameters(name: str, params: Mapping[str, Any]) -> Any:
    """Validate method ``name``'s own parameters; any error becomes one ``ValueError`` line."""
    factory = estimator_factory(name)
    try:
        return factory.validate_parameters(dict(params))
    except Exception as exc:  # noqa: BLE001 - a plugin may raise anything; report it as a configuration error
        detail = str(exc).replace("\n", " ")
        raise ConfigError(f"compensation {name!r}: invalid parameters: {detail}") from exc
