"""ROS 2 executable ``fleet``: N vehicle nodes in one process on one executor (the composition idiom).

Usage::

    ros2 run netuav_vehicle fleet --n-uav 50 [--namespace /fleet_a] --ros-args --params-file scenario.yaml

Each UAV ``i`` is a full :class:`~netuav_vehicle.vehicle_node.VehicleNode` on a
node ``vehicle`` in namespace ``<namespace>/uav<i>`` with ``uav_id`` ``i``
(a node-level override, so one parameters file serves all); topics,
parameters and services are each node's own, exactly as N ``vehicle``
processes would have them. What is shared: the process, one executor
(rclpy's EventsExecutor: with 50 nodes the SingleThreadedExecutor's wait-set
rebuilds alone took most of a core), one ``/tf`` publisher whose TFMessage carries
every vehicle's transform once a period (:class:`~netuav_vehicle.vehicle_messages.TransformBatch`:
one publish instead of N, for every ``/tf`` subscriber too), in lockstep one
participant for all (:class:`~netuav_vehicle.vehicle_lockstep.VehicleLockstep`), and the stop order (every
vehicle's timers and worlds, then the nodes, then the context).

Options come before ``--ros-args`` (a ``-r __ns:=`` there would move every
node of the process to one namespace). An invalid configuration of any UAV
prints one line and exits with code 2 before any topic is created.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from rclpy.node import Node
from rclpy.parameter import Parameter
from tf2_msgs.msg import TFMessage

from netuav_common.errors import ConfigError, report_configuration
from netuav_common.ros.lifecycle import NodeInstance, run_nodes
from netuav_common.topics import TF_TOPIC

from .parameters import VEHICLE_PARAMETERS, VehicleConfig, vehicle_config_from_parameters
from .vehicle_lockstep import VehicleLockstep
from .vehicle_messages import TransformBatch
from .vehicle_node import TF_QOS, VehicleNode

__all__ = ["main"]


def _options(argv: Sequence[str]) -> tuple[argparse.Namespace, list[str]]:
    own = list(argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:])
    parser = argparse.ArgumentParser(prog="fleet", description=__doc__.splitlines()[0])
    parser.add_argument("--n-uav", type=int, required=True, help="vehicles in this process (uav1..uavN)")
    parser.add_argument("--namespace", default="/", help="the fleet's namespace (default /)")
    return parser.parse_args(own), [argv[0], *argv[len(own) + 1:]]


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``fleet``."""
    opts, ros_argv = _options(list(sys.argv if args is None else args))
    if opts.n_uav < 1:
        return report_configuration("fleet", ConfigError(f"--n-uav must be >= 1, got {opts.n_uav}"))
    base = "/" + opts.namespace.strip("/") if opts.namespace.strip("/") else ""
    instances = [NodeInstance("vehicle", f"{base}/uav{i}", (Parameter("uav_id", value=i),), f"uav{i}")
                 for i in range(1, opts.n_uav + 1)]
    transforms: list[TransformBatch] = []  # one /tf publisher for the process, on the first vehicle's node
    started: list[VehicleNode] = []
    participants: list[VehicleLockstep] = []  # lockstep: one for the process, on the first vehicle's node

    def start(node: Node, config: VehicleConfig) -> VehicleNode:
        if not transforms:
            transforms.append(TransformBatch(opts.n_uav, node.create_publisher(TFMessage, TF_TOPIC, TF_QOS).publish))
        started.append(VehicleNode(node, config, tf_out=transforms[0].add))
        if len(started) == opts.n_uav and started[0].lockstep:
            participants.append(VehicleLockstep(started[0].node, started))
        return started[-1]

    def stop(vehicles: list[VehicleNode]) -> str:
        ticks = sum(vehicle.core.tick_count for vehicle in vehicles)
        for vehicle in vehicles:
            vehicle.close()
        return f"{len(vehicles)} vehicles, {ticks} ticks"

    return run_nodes("fleet", ros_argv, instances, vehicle_config_from_parameters, start, stop, VEHICLE_PARAMETERS,
                     live=VehicleNode.retune, lockstep=True)


if __name__ == "__main__":
    sys.exit(main())
