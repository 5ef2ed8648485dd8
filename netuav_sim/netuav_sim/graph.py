"""The node graph of one run, described once (ROS-free).

:func:`graph_description` turns a scenario file and the run's options into
the nodes to start, in start order: package, executable, namespace,
parameter files, overrides and remaps. Three things consume it: the
launcher behind ``scripts/run_graph.sh`` (:mod:`netuav_sim.launcher`), the
ROS 2 launch file ``netuav_sim/launch/graph.launch.py``, and the tests'
process helpers. Stop order is the reverse of the start order, so the
recorder (first) stops last.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from netuav_bag.recording import DEFAULT_TOPIC_PREFIXES

__all__ = ["NodeLaunch", "control_period", "graph_description", "fleet_size", "join_namespace"]


def join_namespace(*parts: str) -> str:
    """``/fleet_a`` + ``uav1`` -> ``/fleet_a/uav1``; empty parts and ``/`` drop out."""
    inner = [p.strip("/") for p in parts if p.strip("/")]
    return "/" + "/".join(inner)


def _value_text(value: Any) -> str:
    """A ``-p name:=value`` value as the ROS command line reads it (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return value
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


@dataclass(frozen=True)
class NodeLaunch:
    """One node of the graph."""

    name: str  # unique in the graph: the log file's name
    package: str
    executable: str
    namespace: str = "/"
    params_files: tuple[str, ...] = ()
    overrides: tuple[tuple[str, Any], ...] = ()
    remaps: tuple[tuple[str, str], ...] = ()
    ready_log: str | None = None  # a log line that says the node is ready for the next one
    arguments: tuple[str, ...] = ()  # the executable's own, before --ros-args
    env: dict[str, str] = field(default_factory=dict)

    def ros_args(self) -> list[str]:
        """``--ros-args`` and this node's namespace, parameter files, overrides and remaps."""
        args = ["--ros-args"]
        if self.namespace != "/":
            args += ["-r", f"__ns:={self.namespace}"]
        for src, dst in self.remaps:
            args += ["-r", f"{src}:={dst}"]
        for path in self.params_files:
            args += ["--params-file", path]
        for name, value in self.overrides:
            args += ["-p", f"{name}:={_value_text(value)}"]
        return args


def fleet_size(config: str | Path) -> int:
    """``n_uav`` of a scenario file's ``/**`` section (2 when it does not say)."""
    doc = yaml.safe_load(Path(config).read_text()) or {}
    return int((doc.get("/**") or {}).get("ros__parameters", {}).get("n_uav", 2))


def graph_description(config: str | Path, out: str | Path, n_uav: int | None = None, mode: str | None = None,
                      namespace: str = "/", foxglove_port: int | None = None,
                      recorder_params: Sequence[tuple[str, Any]] = (), fleet: bool = False,
                      experiment: str | Path | None = None, lockstep: bool = False,
                      duration: float = 30.0) -> list[NodeLaunch]:
    """The nodes of one run, in start order.

    Parameters
    ----------
    config : path
        The scenario (a ROS 2 parameters file every node gets).
    out : path
        The run directory: the recorder writes ``<out>/bag``.
    n_uav : int, optional
        Fleet size (default: the scenario's).
    mode : str, optional
        Compensation mode of the ground station (default: the scenario's).
    namespace : str
        The fleet's namespace (``/``, or e.g. ``/fleet_a``).
    foxglove_port : int, optional
        Also start the Foxglove bridge on this port.
    recorder_params : pairs, optional
        Extra recorder overrides (e.g. ``("keep_all", True)``).
    fleet : bool
        All vehicles in one process (``netuav_vehicle fleet``: one node per
        UAV on one executor) instead of one ``vehicle`` process each.
    experiment : path, optional
        The run's experiment file (:mod:`netuav_sim.experiment`), kept in the bag by the recorder.
    lockstep : bool
        Run on simulated time: every node with ``use_sim_time`` (and the
        relay, vehicles and ground station with ``lockstep``), and the
        lockstep clock last, for ``duration`` simulated seconds; it writes
        its timing to ``<out>/lockstep.json``.
    duration : float
        Simulated seconds of a lockstep run (a real-time run's length is the launcher's).
    """
    config = str(Path(config).resolve())
    n = fleet_size(config) if n_uav is None else int(n_uav)
    if n < 1:
        raise ValueError(f"n_uav must be >= 1, got {n}")
    ns = join_namespace(namespace)
    sim_time: tuple[tuple[str, Any], ...] = (("use_sim_time", True),) if lockstep else ()
    shared = ((config,), (("n_uav", n), *sim_time, *((("lockstep", True),) if lockstep else ())))
    kept = (("experiment", str(Path(experiment).resolve())),) if experiment is not None else ()
    # Lockstep: tick 0 waits until the recorder records every participant, and /clock is recorded too.
    observed = (("lockstep", True), ("topic_prefixes", [*DEFAULT_TOPIC_PREFIXES, "/clock"])) if lockstep else ()
    nodes = [NodeLaunch("recorder", "netuav_bag", "recorder", ns,
                        overrides=(("output", str(Path(out) / "bag")), *kept, *sim_time, *observed,
                                   *recorder_params),
                        ready_log="recorder ready")]
    if foxglove_port is not None:
        nodes.append(NodeLaunch("foxglove_bridge", "netuav_bag", "foxglove_bridge", ns,
                                overrides=(("port", int(foxglove_port)), *sim_time)))
    # An ns3 link first imports ns-3 (10-30 s): the vehicles wait for the relay's "relaying".
    nodes.append(NodeLaunch("delay_relay", "netuav_netem", "delay_relay", ns, *shared, ready_log="relaying"))
    if fleet:  # its nodes are <ns>/uav<i>/vehicle; a process-wide __ns would put them all in one
        nodes.append(NodeLaunch("vehicles", "netuav_vehicle", "fleet", "/", shared[0], shared[1],
                                arguments=("--n-uav", str(n), "--namespace", ns)))
    else:
        nodes += [NodeLaunch(f"vehicle_uav{i}", "netuav_vehicle", "vehicle", join_namespace(ns, f"uav{i}"),
                             shared[0], (*shared[1], ("uav_id", i))) for i in range(1, n + 1)]
    # A node-specific rule (the node's name, full in a namespace): a plain -p would lose to the
    # file's ground_station section.
    target = "ground_station" if ns == "/" else f"{ns}/ground_station"
    ground = shared[1] + (((f"{target}:compensation", mode),) if mode else ())
    nodes.append(NodeLaunch("ground_station", "netuav_ground", "ground_station", ns, shared[0], ground))
    if lockstep:
        nodes.append(NodeLaunch("lockstep_clock", "netuav_sim", "lockstep_clock", ns, (), (
            ("n_uav", n), ("control_period", control_period(config)), ("duration", float(duration)),
            ("stats", str(Path(out).resolve() / "lockstep.json")), ("observers", [join_namespace(ns, "recorder")]))))
    return nodes


def control_period(config: str | Path) -> float:
    """The ground station's control period in a scenario file (its section, else ``/**``, else the default)."""
    from netuav_ground.parameters import GROUND_DEFAULTS

    from .scenario import Scenario

    return float(Scenario.from_file(config).node_parameters("ground").get(
        "control_period", GROUND_DEFAULTS["control_period"]))
