"""The ground station's configuration from flat ROS-style parameters.

The ROS node and the in-process simulator both call
:func:`ground_config_from_parameters`, so one scenario file configures both
the same way. Keys (dotted, as ROS flattens nested YAML):

=============================  =========================================
``n_uav``                      fleet size N (>= 1)
``control_period``             1/f_l, s (default 0.1)
``compensation``               an installed method: none | linear |
                               batch | online | oracle | model_predictor
                               | gp_residual | a plugin's name
                               (``check_scenario --list-estimators``;
                               oracle: the true state, the bound; the
                               node reads /uav<i>/ground_truth for it)
``estimator.<key>``            the method's own parameters, validated
                               by the method (``<key>`` as it names them;
                               batch / online: ``estimator.c``,
                               ``estimator.length_scale``,
                               ``estimator.features``,
                               ``estimator.standardize``; online also
                               ``estimator.budget`` and
                               ``estimator.train_every_step``; see
                               :mod:`netuav_ground.methods`)
``mpc.horizon``                Np (>= 1, default 20)
``mpc.control_horizon``        Nu (1..Np, default 20)
``mpc.q_weight``, ``mpc.r_weight``   Q = q I, R = r I (2, 10)
``mpc.state_bound``            |x|,|y| bound, m (10)
``mpc.input_bound``            |u| bound (1)
``mpc.increment_bound``        |delta u| bound; 0 disables (default 0)
``planning_gain``              v of the planning model B = v I (0.05)
``learner.episode_length``     s between learner updates in a live run
                               (the paper's iterations; 0: never)
``learner.checkpoint``         .npz to restore from and save to ("" none)
``stale_timeout``              s without observations before a UAV is
                               held out of the MPC (default 5)
``planner_state``              what the planner feeds back: reference (the
                               UAVs' trajectory reference x*, what eqs. 2-3
                               model; default) | position (measured)
``initial_positions``          flat [x1, y1, x2, y2, ...] start positions,
                               m: the state every UAV is known to start
                               in, used until its first observation arrives
``initial_state_known``        true (default): the UAVs are at their start
                               positions when the station starts; false
                               (a restart mid-flight): wait for observations
``reference.type``             step | waypoints | file
``reference.target``           [x, y] of a step, m
``reference.times``            waypoint start times, s
``reference.points``           waypoints flattened [x0, y0, x1, y1, ...]
``reference.file``             CSV with header time_s,x,y
=============================  =========================================
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from netuav_common.errors import ConfigError, config_errors
from netuav_common.param_specs import ParamSpec, defaults_of
from netuav_common.typed_params import as_bool, as_float, as_int, as_list, as_str, as_xy_pairs, with_defaults

from .compensation import StateEstimator
from .estimator_api import PARAMETER_PREFIX as ESTIMATOR_PREFIX
from .ground_config import GroundConfig
from .mpc import MPCConfig
from .planning_model import PlanningModel
from .reference import reference_from_spec

__all__ = ["GROUND_DEFAULTS", "GROUND_PARAMETERS", "ground_extra_parameter", "GroundNodeSettings",
           "ground_config_from_parameters", "RENAMED_PARAMETERS", "default_ground_config",
           "default_state_estimator"]

#: Every fixed parameter of the ground station: default, description, range, and which ones change live
#: (the rest are read-only). The ``estimator.*`` keys are the method's own: :func:`ground_extra_parameter`.
GROUND_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("n_uav", 2, "fleet size N", 1, 1000),
    ParamSpec("control_period", 0.1, "1/f_l: control period, s", 1e-3, 10.0),
    ParamSpec("seed", 0, "random seed", 0),
    ParamSpec("compensation", "linear", "delay compensation: an installed method (check_scenario --list-estimators)",
              live=True),
    ParamSpec("mpc.horizon", 20, "Np: prediction horizon, steps", 1, 1000),
    ParamSpec("mpc.control_horizon", 20, "Nu: control horizon, steps (1..Np)", 1, 1000),
    ParamSpec("mpc.q_weight", 2.0, "Q = q I: tracking weight", 0.0, None, live=True),
    ParamSpec("mpc.r_weight", 10.0, "R = r I: input weight", 0.0, None, live=True),
    ParamSpec("mpc.state_bound", 10.0, "|x|, |y| bound, m", 0.0, None, live=True),
    ParamSpec("mpc.input_bound", 1.0, "|u| bound", 0.0, None, live=True),
    ParamSpec("mpc.increment_bound", 0.0, "|delta u| bound per step; 0 disables it", 0.0, None, live=True),
    ParamSpec("planning_gain", 0.05, "v of the planning model B = v I, m", 1e-6, 10.0),
    ParamSpec("learner.episode_length", 30.0, "s between learner updates in a live run (0: never)", 0.0),
    ParamSpec("learner.checkpoint", "", ".npz the learner is restored from and saved to ('': none)"),
    ParamSpec("stale_timeout", 5.0, "s without observations before a UAV is held out of the MPC", 0.0, None,
              live=True),
    ParamSpec("planner_state", "reference", "the state the planner feeds back: reference (the UAVs' trajectory "
              "reference x*, what the planning model describes) | position (the measured position)"),
    ParamSpec("initial_positions", [0.0, 0.0], "flat [x1, y1, x2, y2, ...] start positions per UAV, m (world "
              "frame); the planner starts from them, before any observation arrives"),
    ParamSpec("initial_state_known", True, "the UAVs are at initial_positions when the station starts (take-off: "
              "they hold their start until a first plan); false for a station joining a flight in progress (a "
              "restart), which waits for every UAV's first observation"),
    ParamSpec("reference.type", "step", "step | waypoints | file"),
    ParamSpec("reference.target", [2.0, -2.0], "[x, y] of a step, m"),
    ParamSpec("reference.times", [0.0], "waypoint start times, s"),
    ParamSpec("reference.points", [2.0, -2.0], "waypoints flattened [x0, y0, x1, y1, ...], m"),
    ParamSpec("reference.file", "", "CSV with header time_s,x,y"),
)
GROUND_DEFAULTS: dict[str, Any] = defaults_of(GROUND_PARAMETERS)

#: Former ground parameters that are now a method's own (``online``'s and ``batch``'s): old name -> new name.
RENAMED_PARAMETERS: dict[str, str] = {f"learner.{key}": f"{ESTIMATOR_PREFIX}{key}" for key in (
    "c", "length_scale", "budget", "features", "standardize", "train_every_step")}


def refuse_renamed(params: Mapping[str, Any]) -> None:
    """A :class:`ConfigError` naming the new name of the first former parameter in ``params``."""
    for old in sorted(set(params) & set(RENAMED_PARAMETERS)):
        raise ConfigError(f"ground parameter {old} is now {RENAMED_PARAMETERS[old]} (the estimator's own "
                          "parameter); rename it")


def ground_extra_parameter(name: str, value: Any) -> ParamSpec | None:
    """The spec of a given ``estimator.*`` key, or None.

    Such a key is a compensation method's own: declared as given (live, like
    ``compensation``) and left to the method's validator to accept or refuse.
    A former name of one (``learner.c``, ...) is a :class:`ConfigError` naming the new one.
    """
    refuse_renamed({name: value})
    if name.startswith(ESTIMATOR_PREFIX):
        return ParamSpec(name, value, "the compensation method's own parameter (validated by the method)", live=True)
    return None


@dataclass(frozen=True)
class GroundNodeSettings:
    """What only a live ground station needs besides :class:`GroundConfig`."""

    episode_length_s: float
    checkpoint: str
    seed: int


def ground_config_from_parameters(params: Mapping[str, Any]) -> tuple[GroundConfig, GroundNodeSettings]:
    """Validate flat parameters (defaults filled in) and build the configuration.

    Raises
    ------
    ConfigError
        For an unknown parameter name or a value out of range, naming it
        (a former ``learner.*`` name is refused naming its new name).
    """
    refuse_renamed(params)
    with config_errors():  # the MPC, the reference, the estimator registry and GroundConfig check their own values
        return _ground_config(params)


def _ground_config(params: Mapping[str, Any]) -> tuple[GroundConfig, GroundNodeSettings]:
    own = {k: v for k, v in params.items() if not k.startswith(ESTIMATOR_PREFIX)}
    estimator_params = {k[len(ESTIMATOR_PREFIX):]: v for k, v in params.items() if k.startswith(ESTIMATOR_PREFIX)}
    p = with_defaults(own, GROUND_DEFAULTS)
    if as_int(p, "n_uav") < 1:
        raise ConfigError(f"n_uav must be >= 1, got {p['n_uav']}")
    horizon, control_horizon = as_int(p, "mpc.horizon"), as_int(p, "mpc.control_horizon")
    if horizon < 1:
        raise ConfigError(f"mpc.horizon (Np) must be >= 1, got {horizon}")
    if not 1 <= control_horizon <= horizon:
        raise ConfigError(f"mpc.control_horizon (Nu) must be in [1, mpc.horizon={horizon}], got {control_horizon}")
    increment = as_float(p, "mpc.increment_bound")
    if increment < 0:
        raise ConfigError(f"mpc.increment_bound must be >= 0 (0 disables it), got {increment}")
    if as_float(p, "learner.episode_length") < 0:
        raise ConfigError(f"learner.episode_length must be >= 0 s (0: never update), got {p['learner.episode_length']}")
    model = PlanningModel(v=as_float(p, "planning_gain"), control_period=as_float(p, "control_period"))
    mpc = MPCConfig(
        n_uav=as_int(p, "n_uav"), horizon=horizon, control_horizon=control_horizon,
        q_weight=as_float(p, "mpc.q_weight"), r_weight=as_float(p, "mpc.r_weight"),
        state_bound=as_float(p, "mpc.state_bound"), input_bound=as_float(p, "mpc.input_bound"),
        increment_bound=increment if increment > 0 else None, model=model)
    reference = reference_from_spec(
        as_str(p, "reference.type"), target=as_list(p, "reference.target"), times=as_list(p, "reference.times"),
        points=as_list(p, "reference.points"), file=as_str(p, "reference.file"))
    config = GroundConfig(
        mpc=mpc, compensation=as_str(p, "compensation"), stale_timeout_s=as_float(p, "stale_timeout"),
        reference=reference, estimator_params=estimator_params, planner_state=as_str(p, "planner_state"),
        initial_positions=as_xy_pairs(p, "initial_positions", as_int(p, "n_uav")),
        initial_state_known=as_bool(p, "initial_state_known"))
    settings = GroundNodeSettings(as_float(p, "learner.episode_length"), as_str(p, "learner.checkpoint"),
                                  as_int(p, "seed"))
    return config, settings


def default_ground_config(**changes: Any) -> GroundConfig:
    """The ground configuration at the declared defaults, with ``changes`` to its fields.

    The default start, every UAV at (0, 0), is written ``()`` so that it fits any ``mpc.n_uav`` changed to.
    """
    return replace(ground_config_from_parameters({})[0], **{"initial_positions": (), **changes})


def default_state_estimator(mode: str, model: PlanningModel, *, uav_index: int = 0,
                            **params: Any) -> StateEstimator:
    """One UAV's :class:`~netuav_ground.compensation.StateEstimator`: the method's defaults but ``params``.

    ``params`` are the method's own ``estimator.<key>`` parameters, without the prefix.
    """
    return StateEstimator(mode, model, params, uav_index=uav_index)
