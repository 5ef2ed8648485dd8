"""ROS 2 launch file of one run: ``ros2 launch netuav_sim graph.launch.py config:=F n_uav:=N``.

The nodes come from :func:`netuav_sim.graph.graph_description`, the description
``scripts/run_graph.sh`` and the tests start too. Arguments: ``config``
(scenario file, default the package's step.yaml), ``n_uav`` (default: the
scenario's), ``mode`` (compensation), ``out`` (run directory; the bag is
``<out>/bag`` and keeps the run's ``<out>/experiment.yaml``), ``namespace``
(the fleet's, default ``/``), ``lockstep`` (``true``: on simulated time,
every tick acknowledged; the launch ends when the lockstep clock does) and
``duration`` (simulated seconds of a lockstep run, default 30). Needs launch
and launch_ros (a system ROS 2 install; they are not on PyPI).
"""

from __future__ import annotations

import time
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from netuav_sim.experiment import write_experiment
from netuav_sim.graph import graph_description


def _nodes(context, *_args, **_kwargs):
    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    config = arg("config") or str(Path(__file__).resolve().parents[1] / "config" / "step.yaml")
    out = arg("out") or str(Path.cwd() / "bags" / time.strftime("run-%Y%m%d-%H%M%S"))
    n_uav, mode = (int(arg("n_uav")) if arg("n_uav") else None), (arg("mode") or None)
    lockstep = arg("lockstep").lower() in ("true", "1", "yes")
    duration = float(arg("duration"))
    # Real time runs until stopped; lockstep for its simulated duration.
    experiment = write_experiment(config, Path(out), n_uav, mode, duration if lockstep else None,
                                  clock="lockstep" if lockstep else "realtime")
    nodes = graph_description(config, out, n_uav, mode, arg("namespace") or "/", experiment=experiment,
                              lockstep=lockstep, duration=duration)
    # A launch Node's parameter dict is that node's own and comes after the files: the command
    # line's node prefix ("ground_station:compensation") is not needed here.
    # No name for the fleet process: a name rule would rename each of its vehicle nodes.
    return [Node(package=n.package, executable=n.executable, name=None if n.arguments else n.executable,
                 namespace=n.namespace,
                 parameters=[*n.params_files, {k.rsplit(":", 1)[-1]: v for k, v in n.overrides}],
                 remappings=list(n.remaps), arguments=list(n.arguments), output="screen",
                 # the lockstep clock ends the run: its last tick, or a node it named
                 on_exit=[Shutdown(reason="lockstep clock exited")] if n.executable == "lockstep_clock" else None)
            for n in nodes]


def generate_launch_description() -> LaunchDescription:
    """The run's nodes, built when the arguments are known."""
    return LaunchDescription([
        DeclareLaunchArgument("config", default_value="", description="scenario parameters file"),
        DeclareLaunchArgument("n_uav", default_value="", description="fleet size (default: the scenario's)"),
        DeclareLaunchArgument("mode", default_value="", description="compensation mode (default: the scenario's)"),
        DeclareLaunchArgument("out", default_value="", description="run directory; the bag is <out>/bag"),
        DeclareLaunchArgument("namespace", default_value="/", description="the fleet's namespace"),
        DeclareLaunchArgument("lockstep", default_value="false", description="run on simulated time, in lockstep"),
        DeclareLaunchArgument("duration", default_value="30.0", description="simulated seconds of a lockstep run"),
        OpaqueFunction(function=_nodes),
    ])
