"""The registry of estimators: finds a method's factory by name (it imports no method).

An estimator (a delay compensation method) turns one UAV's delayed
observation into the state estimate the MPC starts from; its interface is
the leaf module :mod:`netuav_ground.estimator_api` (re-exported here for
plugins). The ground station builds one instance per UAV through a factory
found by name (the ``compensation`` parameter):

* the shipped methods (:data:`BUILTIN_ESTIMATORS`: ``none``, ``linear``,
  ``batch``, ``online``, ``oracle`` and the baselines ``model_predictor``
  and ``gp_residual``, each a module of :mod:`netuav_ground.methods`), then
* methods registered in this process with :func:`register_estimator`, then
* installed plugins.

Shipped methods and plugins load the same way: entry points of the group
:data:`ENTRY_POINT_GROUP` (``netuav.estimators``; the shipped ones are
declared in netuav_ground's setup.py), each naming a factory, usually an
:class:`Estimator` subclass. A factory has ``validate_parameters(params) ->
config`` (the method's own ``estimator.<key>`` parameters without the
prefix; raise ``ValueError`` naming ``estimator.<key>``) and is called as
``factory(config, context)``. The ground station never trusts an
instance's output: :class:`~netuav_ground.compensation.StateEstimator`
replaces an estimate that raises, is not finite or has the wrong shape by
the linear compensation ``y + gamma`` (eq. 4) and counts it.
"""

from __future__ import annotations

import functools
import importlib.metadata
from collections.abc import Mapping
from typing import Any

from netuav_common.errors import ConfigError

from .estimator_api import (
    ENTRY_POINT_GROUP,
    PARAMETER_PREFIX,
    Estimator,
    EstimatorContext,
    EstimatorFactory,
    EstimatorParameter,
    Observation,
    TrainingPair,
    check_declared,
    check_parameters,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "PARAMETER_PREFIX",
    "BUILTIN_ESTIMATORS",
    "Observation",
    "TrainingPair",
    "EstimatorContext",
    "Estimator",
    "EstimatorFactory",
    "EstimatorParameter",
    "check_parameters",
    "check_declared",
    "register_estimator",
    "unregister_estimator",
    "installed_estimators",
    "describe_estimators",
    "estimator_factory",
    "estimator_parameters",
    "own_parameters",
    "validate_estimator_parameters",
]

#: The shipped methods, in this order (the first five are the paper's modes); setup.py declares their entry points.
BUILTIN_ESTIMATORS = ("none", "linear", "batch", "online", "oracle", "model_predictor", "gp_residual")
#: Where the shipped methods' entry points point (a plugin's entry point of a shipped name is ignored).
SHIPPED_MODULES = "netuav_ground.methods."

_REGISTERED: dict[str, EstimatorFactory] = {}


def register_estimator(name: str, factory: EstimatorFactory) -> None:
    """Register ``factory`` under ``name`` in this process (a shipped name cannot be replaced)."""
    if name in BUILTIN_ESTIMATORS:
        raise ValueError(f"{name!r} is a shipped compensation method and cannot be replaced")
    _REGISTERED[name] = factory


def unregister_estimator(name: str) -> None:
    """Undo :func:`register_estimator` (no error if absent)."""
    _REGISTERED.pop(name, None)


@functools.lru_cache(maxsize=1)
def _entry_points() -> tuple[dict[str, importlib.metadata.EntryPoint], dict[str, importlib.metadata.EntryPoint]]:
    """The group's entry points: (shipped ones, plugins), first of each name."""
    shipped: dict[str, importlib.metadata.EntryPoint] = {}
    plugins: dict[str, importlib.metadata.EntryPoint] = {}
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        is_shipped = ep.name in BUILTIN_ESTIMATORS and ep.value.startswith(SHIPPED_MODULES)
        (shipped if is_shipped else plugins).setdefault(ep.name, ep)
    return shipped, plugins


def _plugin_entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    return _entry_points()[1]


@functools.cache
def _load(name: str) -> EstimatorFactory:
    """Load and check the factory of entry point ``name`` (shipped first); ``ValueError`` if it cannot."""
    shipped, plugins = _entry_points()
    ep = shipped.get(name) or plugins[name]
    what = "the shipped method" if name in shipped else "the plugin"
    try:
        factory = ep.load()
    except Exception as exc:  # noqa: BLE001 - whatever a broken plugin raises on import
        raise ValueError(f"compensation {name!r}: {what} {ep.value} failed to load "
                         f"({type(exc).__name__}: {exc})") from exc
    if not callable(factory) or not callable(getattr(factory, "validate_parameters", None)):
        raise ValueError(f"compensation {name!r}: {ep.value} is not an estimator factory "
                         "(needs validate_parameters(params) and a call (config, context))")
    return factory  # type: ignore[no-any-return]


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
    shipped, plugins = _entry_points()
    if name in BUILTIN_ESTIMATORS and name not in shipped:
        raise ValueError(f"compensation {name!r}: the shipped method's entry point ({ENTRY_POINT_GROUP}) is not "
                         "installed; install netuav_ground with its metadata (scripts/setup.sh)")
    if name in _REGISTERED and name not in BUILTIN_ESTIMATORS:
        return _REGISTERED[name]
    if name not in shipped and name not in plugins:
        raise ValueError(f"compensation must be one of {', '.join(installed_estimators())}; got {name!r}")
    return _load(name)


def estimator_parameters(name: str) -> Mapping[str, EstimatorParameter]:
    """The ``estimator.<key>`` parameters method ``name`` declares (empty if it declares none)."""
    return dict(getattr(estimator_factory(name), "PARAMETERS", {}))


def shipped_parameter_keys() -> frozenset[str]:
    """Every ``estimator.<key>`` some shipped method declares (keys without the prefix)."""
    return frozenset(key for name in BUILTIN_ESTIMATORS for key in estimator_parameters(name))


def own_parameters(name: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """What of ``params`` goes to method ``name``: all but the keys only other shipped methods declare.

    A parameters file written for ``online`` (``estimator.c``, ``estimator.budget``, ...) can so
    fly ``linear`` or switch to it live, as the former ``learner.*`` keys could; a key no shipped
    method declares still reaches the method, which refuses it if it is not its own (a typo).
    """
    declared = estimator_parameters(name)
    others = shipped_parameter_keys() - set(declared)
    return {k: v for k, v in params.items() if k not in others}


def validate_estimator_parameters(name: str, params: Mapping[str, Any]) -> Any:
    """Validate method ``name``'s own parameters (:func:`own_parameters`); any error becomes one ``ValueError`` line."""
    factory = estimator_factory(name)
    try:
        return factory.validate_parameters(own_parameters(name, params))
    except Exception as exc:  # noqa: BLE001 - a plugin may raise anything; report it as a configuration error
        detail = str(exc).replace("\n", " ")
        raise ConfigError(f"compensation {name!r}: invalid parameters: {detail}") from exc
