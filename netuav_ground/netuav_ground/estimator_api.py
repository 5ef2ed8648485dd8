"""The estimator interface: what every method, shipped or plugin, imports (a leaf: it imports no method).

An estimator turns one UAV's delayed observation into the state estimate the
MPC starts from, once per control step. It implements :class:`Estimator`;
its factory (usually the class itself) validates the method's own
``estimator.<key>`` parameters once (:meth:`Estimator.validate_parameters`,
from :attr:`Estimator.PARAMETERS`) and is called as ``factory(config, context)``.
The registry that finds a factory by name is :mod:`netuav_ground.estimators`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

from netuav_common.typed_params import with_defaults
from netuav_common.validation import finite_float, int_at_least, strict_bool

from .planning_model import PlanningModel

__all__ = [
    "ENTRY_POINT_GROUP",
    "PARAMETER_PREFIX",
    "EstimatorParameter",
    "Observation",
    "TrainingPair",
    "EstimatorContext",
    "Estimator",
    "EstimatorFactory",
    "check_parameters",
    "check_declared",
]

#: The entry point group plugins register their factories in.
ENTRY_POINT_GROUP = "netuav.estimators"
#: Prefix of a method's own parameters among the ground station's.
PARAMETER_PREFIX = "estimator."


@dataclass(frozen=True)
class EstimatorParameter:
    """One ``estimator.<key>`` parameter a method owns: default, description and range (docs, sweeps).

    ``lo``/``hi`` bound a number (inclusive; None: unbounded); ``choices`` lists a string's values.
    """

    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    #: ``lo`` itself is refused (``> lo``, e.g. a weight that must be positive).
    lo_open: bool = False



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
    """What the ground station tells a factory besides the method's own parameters."""

    model: PlanningModel
    uav_index: int


class Estimator(ABC):
    """One compensation method for one UAV.

    Subclasses implement :meth:`estimate`; everything else has a default for
    a method that does not learn. A learning method sets ``learns = True``
    and takes pairs incrementally (:meth:`add_training_pair`, then
    :meth:`train_pending` after each step's plans are out) and/or per episode
    (:meth:`episode_job`, whose result :meth:`install` makes current).
    :meth:`get_state` / :meth:`set_state` carry a checkpoint as plain arrays
    (``np.savez``).

    To be registered (shipped methods and plugins alike, through the entry
    point group ``netuav.estimators``) the class is its own factory: it takes
    ``(config, context)`` and validates its parameters in the class method
    :meth:`validate_parameters`, by default :attr:`PARAMETERS` checked by
    :func:`check_declared`.
    """

    #: The method's own ``estimator.<key>`` parameters (key without the prefix).
    PARAMETERS: ClassVar[Mapping[str, EstimatorParameter]] = {}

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

        The default: :attr:`PARAMETERS` over the given keys, checked
        (:func:`check_declared`), as a dict. Raise ``ValueError`` naming ``estimator.<key>``.
        """
        return check_declared(params, cls.PARAMETERS)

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


def _checked(key: str, value: Any, spec: EstimatorParameter) -> Any:
    name = PARAMETER_PREFIX + key
    if isinstance(spec.default, bool):
        return strict_bool(value, name)
    if isinstance(spec.default, str):
        if not isinstance(value, str) or (spec.choices and value not in spec.choices):
            raise ValueError(f"{name} must be one of {', '.join(spec.choices)}, got {value!r}")
        return value
    if isinstance(spec.default, int):
        number: float = int_at_least(value, name, int(spec.lo) if spec.lo is not None else -(2 ** 63))
    else:
        number = finite_float(value, name)
    low_ok = spec.lo is None or (number > spec.lo if spec.lo_open else number >= spec.lo)
    if not low_ok or (spec.hi is not None and number > spec.hi):
        bounds = [f"{'>' if spec.lo_open else '>='} {spec.lo:g}"] if spec.lo is not None else []
        bounds += [f"<= {spec.hi:g}"] if spec.hi is not None else []
        raise ValueError(f"{name} must be a number {' and '.join(bounds)}, got {value!r}")
    return number


def check_declared(params: Mapping[str, Any], declared: Mapping[str, EstimatorParameter]) -> dict[str, Any]:
    """``params`` over the declared defaults, each checked for its type and range (errors name ``estimator.<key>``)."""
    merged = check_parameters(params, {k: spec.default for k, spec in declared.items()})
    return {k: _checked(k, merged[k], declared[k]) for k in declared}
