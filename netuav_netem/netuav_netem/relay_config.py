"""The delay relay's configuration from flat ROS-style parameters.

ROS parameters cannot hold lists of dicts, so a scenario file writes link
models with flat keys that this module turns into the nested specs of
:func:`netuav_netem.link.link_from_spec`::

    uplink.delay.type: gaussian          # constant | gaussian | schedule | trace
    uplink.delay.mean: 0.7               # s
    uplink.delay.variance: 0.2           # s^2 (the paper's notation), or .std
    uplink.loss.type: none               # none | bernoulli | gilbert_elliott
    uplink.cut_windows: [10.0, 15.0]     # flat [start, end, start, end, ...], s
    uplink.order: independent            # independent (packets may overtake) | fifo
    downlink.delay.type: schedule        # Gaussian segments:
    downlink.delay.start: [0.0, 60.0]    #   segment start times, s
    downlink.delay.mean: [1.5, 2.5]
    downlink.delay.variance: [0.2, 0.2]
    uav2.downlink.delay.mean: 3.0        # per-UAV override of any key above
    uplink.delay.type: ns3               # this link goes through the ns-3 802.11 channel,
    ns3.ground_position: [-30.0, 0, 2]   #   configured by ns3.* (netuav_netem.ns3_channel)

The routes (which topic goes through which direction) are parameters too,
``{i}`` standing for the UAV id, relative to the relay's namespace::

    routes.uplink.input: ground/uav{i}/control      # the ground station's plans in
    routes.uplink.output: uav{i}/control            # to the vehicle
    routes.downlink.input: uav{i}/state             # the vehicle's state in
    routes.downlink.output: ground/uav{i}/state     # to the ground station

Per-UAV keys override the fleet-wide key of the same name; an override of
``delay.type`` replaces that UAV's whole delay spec. An ``ns3`` link takes no
other delay, loss or cut-window keys: ns-3 decides delays and losses, and all
``ns3`` links share one channel.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from netuav_common.errors import ConfigError, config_errors
from netuav_common.param_specs import ParamSpec
from netuav_common.param_tree import nest_parameters
from netuav_common.validation import finite_float

from .link import DIRECTIONS, LinkModel, link_from_spec
from .ns3_channel import Ns3ChannelConfig, ns3_config_from_parameters
from .overload import OverloadLimits

__all__ = ["ROUTE_DEFAULTS", "RelayConfig", "relay_config_from_parameters", "link_spec_from_parameters",
           "RELAY_PARAMETERS", "relay_extra_parameter"]

_UAV_KEY = re.compile(r"^uav(\d+)\.(uplink|downlink)\.(.+)$")
_LINK_KEY = re.compile(r"^(uplink|downlink)\.(.+)$")
_TOP_LEVEL = {"n_uav", "seed", "control_period", "planning_gain", "use_sim_time", "overload.max_rate",
              "overload.max_held", "initial_positions"}
_NS3_PREFIX = "ns3."
#: Default routes: direction -> (input topic pattern, output topic pattern), relative names.
ROUTE_DEFAULTS: dict[str, tuple[str, str]] = {
    "uplink": ("ground/uav{i}/control", "uav{i}/control"),
    "downlink": ("uav{i}/state", "ground/uav{i}/state"),
}
_ROUTE_KEY = re.compile(r"^routes\.(uplink|downlink)\.(input|output)$")


#: The relay's fixed parameters (the link keys are declared as given: :func:`relay_extra_parameter`).
RELAY_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("n_uav", 2, "fleet size: one uplink and one downlink per UAV", 1, 1000),
    ParamSpec("seed", 0, "seed of every link's random stream (each drawn from [seed, uav, direction])", 0),
    ParamSpec("initial_positions", [0.0, 0.0], "the fleet's start positions (the vehicles' and the ground "
              "station's; the relay does not use it)"),
    *(ParamSpec(f"routes.{d}.{end}", pattern, f"{d} {end} topic, {{i}}: the UAV id; relative to the namespace")
      for d, pair in ROUTE_DEFAULTS.items() for end, pattern in zip(("input", "output"), pair)),
    ParamSpec("overload.max_rate", OverloadLimits.max_rate, "per link: packets/s taken in (token bucket, burst "
              "one second's worth); the excess is dropped and counted as rate_limit", 1e-6),
    ParamSpec("overload.max_held", OverloadLimits.max_held, "per link: packets held for delayed release at most; "
              "a packet beyond it is dropped and counted as queue_full", 1),
)


def relay_extra_parameter(name: str, value: Any) -> ParamSpec | None:
    """The spec of a given link key (live, except ``ns3.*``), of a fleet-wide key the relay does not use, or None."""
    if name in ("control_period", "planning_gain"):
        return ParamSpec(name, value, "fleet-wide scenario key; not used by the relay")
    if _LINK_KEY.match(name) or _UAV_KEY.match(name):
        return ParamSpec(name, value, "link model key (netuav_netem.relay_config); changes take effect "
                         "on the next packet", live=True)
    if name.startswith(_NS3_PREFIX):
        return ParamSpec(name, value, "ns-3 channel key (netuav_netem.ns3_channel)")
    return None


def _routes(params: Mapping[str, Any], n_uav: int) -> dict[str, tuple[str, str]]:
    routes = {}
    for direction, (src, dst) in ROUTE_DEFAULTS.items():
        pair = (params.get(f"routes.{direction}.input", src), params.get(f"routes.{direction}.output", dst))
        for end, pattern in zip(("input", "output"), pair):
            key = f"routes.{direction}.{end}"
            if not isinstance(pattern, str) or not pattern:
                raise ConfigError(f"{key} must be a topic name pattern, got {pattern!r}")
            if n_uav > 1 and "{i}" not in pattern:
                raise ConfigError(f"{key} must contain {{i}} (the UAV id) for {n_uav} UAVs, got {pattern!r}")
            try:
                pattern.format(i=1)
            except (KeyError, IndexError, ValueError) as exc:
                raise ConfigError(f"{key}: only {{i}} may be substituted, got {pattern!r}") from exc
        routes[direction] = pair
    names = [p for pair in routes.values() for p in pair]
    if len(set(names)) != len(names):
        raise ConfigError(f"routes must name four different topics, got {routes}")
    return routes
NS3_DELAY = {"type": "ns3"}


def _schedule_segments(delay: dict[str, Any], where: str) -> dict[str, Any]:
    delay.pop("type", None)
    starts = list(delay.pop("start", []))
    stds = delay.pop("std", None)
    variances = delay.pop("variance", None)
    means = list(delay.pop("mean", []))
    spreads = stds if stds is not None else variances
    key = "std" if stds is not None else "variance"
    if delay:
        raise ConfigError(f"{where}.delay: unknown keys {sorted(delay)} for a schedule "
                         "(allowed: type, start, mean, variance or std)")
    if spreads is None or not starts or not (len(starts) == len(means) == len(spreads)):
        raise ConfigError(f"{where}.delay: a schedule needs start, mean and variance (or std) lists "
                         f"of one length, got start={starts}, mean={means}, {key}={spreads}")
    return {"type": "schedule", "segments": [
        {"start": float(s), "model": {"type": "gaussian", "mean": float(m), key: float(v)}}
        for s, m, v in zip(starts, means, spreads)]}


def link_spec_from_parameters(fleet: Mapping[str, Any], own: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Nested link spec for one direction of one UAV from its flat keys.

    Parameters
    ----------
    fleet : mapping
        The direction's fleet-wide keys without the direction prefix
        (``delay.type``, ``loss.p``, ``cut_windows``, ...).
    own : mapping
        This UAV's overrides, same key names.
    where : str
        Location for error messages, e.g. ``uav2.downlink``.
    """
    merged = dict(fleet)
    if "delay.type" in own:  # a new delay type replaces the whole delay spec
        merged = {k: v for k, v in merged.items() if not k.startswith("delay.")}
    if "loss.type" in own:
        merged = {k: v for k, v in merged.items() if not k.startswith("loss.")}
    merged.update(own)
    spec = nest_parameters(merged)
    if "delay" not in spec:
        raise ConfigError(f"{where}.delay.type is required (constant, gaussian, schedule, trace or ns3)")
    if spec["delay"].get("type") == "schedule":
        spec["delay"] = _schedule_segments(dict(spec["delay"]), where)
    if spec["delay"].get("type") == "ns3":
        extra = sorted(f"delay.{k}" for k in spec["delay"] if k != "type") + sorted(k for k in spec if k != "delay")
        if extra:
            raise ConfigError(f"{where}: an ns3 link takes no other keys (ns-3 decides delays and losses), got {extra}")
        return {"delay": dict(NS3_DELAY)}
    windows = list(spec.pop("cut_windows", []) or [])
    if len(windows) % 2:
        raise ConfigError(f"{where}.cut_windows must be a flat list of [start, end] pairs, got {windows}")
    if windows:
        spec["cut_windows"] = [[float(windows[i]), float(windows[i + 1])] for i in range(0, len(windows), 2)]
    return spec


@dataclass(frozen=True)
class RelayConfig:
    """Link specs of every (UAV, direction), plus the seed they draw from."""

    n_uav: int
    seed: int
    specs: dict[tuple[int, str], dict[str, Any]]
    base_dir: Path | None = None
    ns3: Ns3ChannelConfig | None = None  # the shared channel, when a link is an ns3 link
    routes: dict[str, tuple[str, str]] = field(default_factory=lambda: dict(ROUTE_DEFAULTS))
    limits: OverloadLimits = field(default_factory=OverloadLimits)

    def uses_ns3(self, uav_id: int, direction: str) -> bool:
        """True if this (UAV, direction) goes through the ns-3 channel."""
        return self.specs[(uav_id, direction)]["delay"] == NS3_DELAY

    def link(self, uav_id: int, direction: str) -> LinkModel:
        """A fresh :class:`LinkModel` with its own seeded stream (not for an ns3 link)."""
        if self.uses_ns3(uav_id, direction):
            raise ConfigError(f"uav{uav_id}.{direction} is an ns3 link: it has no LinkModel")
        return link_from_spec(self.specs[(uav_id, direction)], self.seed, uav_id, direction,
                              where=f"uav{uav_id}.{direction}", base_dir=self.base_dir)

    def describe(self) -> dict[str, Any]:
        """JSON-able description of every link, for reports."""
        return {f"uav{u}.{d}": {"delay": self.ns3.describe()} if self.ns3 and self.uses_ns3(u, d)
                else self.link(u, d).describe() for (u, d) in sorted(self.specs)}


def relay_config_from_parameters(params: Mapping[str, Any], base_dir: str | Path | None = None) -> RelayConfig:
    """Validate flat parameters and build every link once, so errors surface at start-up.

    Raises
    ------
    ConfigError
        For an unknown parameter name or an invalid model, naming the key.
    """
    with config_errors():  # the delay, loss and ns-3 models check their own values
        return _relay_config(params, base_dir)


def _relay_config(params: Mapping[str, Any], base_dir: str | Path | None) -> RelayConfig:
    n_uav = int(params.get("n_uav", 2))
    seed = int(params.get("seed", 0))
    if n_uav < 1:
        raise ConfigError(f"n_uav must be >= 1, got {n_uav}")
    fleet: dict[str, dict[str, Any]] = {d: {} for d in DIRECTIONS}
    own: dict[tuple[int, str], dict[str, Any]] = {}
    ns3: dict[str, Any] = {}
    for key, value in params.items():
        if key in _TOP_LEVEL or _ROUTE_KEY.match(key):
            continue
        if key.startswith(_NS3_PREFIX):
            ns3[key[len(_NS3_PREFIX):]] = value
            continue
        if m := _UAV_KEY.match(key):
            uav = int(m.group(1))
            if not 1 <= uav <= n_uav:
                raise ConfigError(f"parameter {key}: uav id must be in 1..{n_uav}")
            own.setdefault((uav, m.group(2)), {})[m.group(3)] = value
        elif m := _LINK_KEY.match(key):
            fleet[m.group(1)][m.group(2)] = value
        else:
            raise ConfigError(f"unknown parameter {key!r}; allowed: {', '.join(sorted(_TOP_LEVEL))}, "
                             "routes.{uplink,downlink}.{input,output}, uplink.*, downlink.*, uav<N>.uplink.*, "
                             "uav<N>.downlink.*, ns3.*")
    specs = {(u, d): link_spec_from_parameters(fleet[d], own.get((u, d), {}), f"uav{u}.{d}")
             for u in range(1, n_uav + 1) for d in DIRECTIONS}
    channel = ns3_config_from_parameters(ns3)  # validates the ns3.* keys
    used = any(spec["delay"] == NS3_DELAY for spec in specs.values())
    if ns3 and not used:
        raise ConfigError(f"parameter(s) {sorted(_NS3_PREFIX + k for k in ns3)} given, but no link has delay.type ns3")
    limits = OverloadLimits(finite_float(params.get("overload.max_rate", OverloadLimits.max_rate),
                                         "overload.max_rate"),
                            params.get("overload.max_held", OverloadLimits.max_held))
    config = RelayConfig(n_uav, seed, specs, Path(base_dir) if base_dir else None, channel if used else None,
                         _routes(params, n_uav), limits)
    config.describe()  # builds every model: invalid values fail here, before anything runs
    return config
