"""Scenario files: ROS 2 parameter files that also drive the simulator.

A scenario is one ROS 2 parameters YAML file. ``scripts/run_graph.sh`` hands
it to every node with ``--params-file``; :class:`Scenario` reads the same
sections for the in-process simulator, so a live graph and a simulated run
of one file are configured identically:

``/**``            parameters every node shares (n_uav, control_period,
                   seed, planning_gain, initial_positions: the ground
                   station starts from the vehicles' start positions)
``/ground_station`` the ground station (:mod:`netuav_ground.parameters`)
``/**/vehicle``    every vehicle (:mod:`netuav_vehicle.parameters`)
``/delay_relay``   the links (:mod:`netuav_netem.relay_config`)
``/simulation``    read only by the simulator: ``duration`` (s) and
                   ``episodes``
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from netuav_common.errors import ConfigError
from netuav_common.param_tree import flatten_parameters, nest_parameters
from netuav_common.yaml_files import load_yaml_file
from netuav_ground.estimator_api import PARAMETER_PREFIX as ESTIMATOR_PREFIX

__all__ = ["Scenario", "SIMULATION_DEFAULTS", "SHARED_KEYS"]

SHARED_KEYS = ("n_uav", "control_period", "seed", "planning_gain", "initial_positions")
SIMULATION_DEFAULTS: dict[str, Any] = {"duration": 60.0, "episodes": 1}
# The first name of each is what files are written with: ``/**/<node>`` matches the node in any
# namespace (a fleet under ``-r __ns:=/fleet_a``); ``/<node>`` only at the root.
_SECTIONS = {"ground": ("/**/ground_station", "/ground_station", "ground_station"),
             "vehicle": ("/**/vehicle", "vehicle"),
             "relay": ("/**/delay_relay", "/delay_relay", "delay_relay"),
             "simulation": ("/simulation", "simulation"),
             "shared": ("/**",)}


@dataclass
class Scenario:
    """The parameter sections of one scenario file, flattened.

    Parameters
    ----------
    shared, ground, vehicle, relay, simulation : dict
        Flat parameters of each section; ``shared`` applies to every node.
    path : Path or None
        The file it came from (relative trace/reference files resolve
        against its directory).
    """

    shared: dict[str, Any] = field(default_factory=dict)
    ground: dict[str, Any] = field(default_factory=dict)
    vehicle: dict[str, Any] = field(default_factory=dict)
    relay: dict[str, Any] = field(default_factory=dict)
    simulation: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    @classmethod
    def from_file(cls, path: str | Path) -> Scenario:
        """Read a scenario file; unknown top-level sections are an error.

        Raises
        ------
        ConfigError
            Naming the file and the section or key (:mod:`netuav_common.errors`).
        """
        path = Path(path)
        return cls.from_document(load_yaml_file(path, ConfigError, "scenario file") or {}, path)

    @classmethod
    def from_document(cls, doc: Any, path: Path | None = None) -> Scenario:
        """A scenario from a parsed scenario file (``path``: where it came from, for errors and relative files).

        Raises
        ------
        ConfigError
            Naming the section or key.
        """
        if not isinstance(doc, Mapping):
            raise ConfigError("the top level must map node names to ros__parameters", path, "top level")
        sections: dict[str, dict[str, Any]] = {}
        known = {name: section for section, names in _SECTIONS.items() for name in names}
        for node, body in doc.items():
            if node not in known:
                raise ConfigError(f"unknown section {node!r}; allowed: {', '.join(sorted(known))}", path,
                                  f"key {node}")
            if not isinstance(body, Mapping) or set(body) != {"ros__parameters"}:
                raise ConfigError(f"section {node!r} must hold exactly 'ros__parameters'", path, f"key {node}")
            params = body["ros__parameters"] or {}
            if not isinstance(params, Mapping):
                raise ConfigError(f"expected a mapping of parameters, got {type(params).__name__}", path,
                                  f"key {node}.ros__parameters")
            flat = flatten_parameters(params)
            bad = next((k for k in flat if not isinstance(k, str) or "" in k.split(".")), None)
            if bad is not None:
                raise ConfigError(f"parameter name {bad!r} is not a dotted name", path, f"key {node}.ros__parameters")
            sections[known[node]] = flat
        unknown_sim = set(sections.get("simulation", {})) - set(SIMULATION_DEFAULTS)
        if unknown_sim:
            raise ConfigError(f"unknown /simulation parameter(s) {sorted(unknown_sim)}; "
                              f"allowed: {sorted(SIMULATION_DEFAULTS)}", path, "key /simulation")
        return cls(path=path, **sections)

    def node_parameters(self, section: str) -> dict[str, Any]:
        """What node ``section`` (ground, vehicle, relay) sees: shared, then its own."""
        own = getattr(self, section)
        return {**self.shared, **own}

    @property
    def duration_s(self) -> float:
        return float(self.simulation.get("duration", SIMULATION_DEFAULTS["duration"]))

    @property
    def episodes(self) -> int:
        return int(self.simulation.get("episodes", SIMULATION_DEFAULTS["episodes"]))

    @property
    def base_dir(self) -> Path | None:
        return self.path.parent if self.path else None

    def with_overrides(self, **sections: Mapping[str, Any]) -> Scenario:
        """A copy with some flat parameters replaced, e.g. ``ground={"compensation": "none"}``.

        Setting ``<group>.type`` replaces the whole group: the other keys of
        ``<group>`` belonged to the old type. Likewise a ground ``compensation``
        other than the scenario's drops its ``estimator.*`` keys: they were the
        old method's own.
        """
        new = copy.deepcopy(self)
        for section, values in sections.items():
            if section not in _SECTIONS:
                raise ValueError(f"unknown scenario section {section!r}")
            target = getattr(new, section)
            for key in values:
                group = key[: -len("type")] if key.endswith(".type") else None
                if section == "ground" and key == "compensation" and values[key] != target.get(key):
                    group = ESTIMATOR_PREFIX
                if group is not None:
                    for old in [k for k in target if k.startswith(group)]:
                        del target[old]
            target.update(values)
        return new

    def to_yaml(self) -> str:
        """The scenario as a ROS 2 parameters file, nested as ROS writes them."""
        doc: dict[str, Any] = {}
        for section, names in _SECTIONS.items():
            values = getattr(self, section)
            if values:
                doc[names[0]] = {"ros__parameters": nest_parameters(values)}
        return yaml.safe_dump(doc, sort_keys=False)
