"""Topic names every package agrees on (ROS-free).

Node topics are relative to the node's namespace, so ``-r __ns:=/fleet_a``
moves a whole graph; the standard topics the ROS tools expect are absolute.
"""

from __future__ import annotations

__all__ = ["DIAGNOSTICS_TOPIC", "TF_TOPIC", "GROUND_PREFIX", "uav_topic"]

#: diagnostic_msgs/DiagnosticArray of every node (absolute: the aggregator and the tools read it there).
DIAGNOSTICS_TOPIC = "/diagnostics"
#: tf2_msgs/TFMessage (absolute, as tf2 listeners expect).
TF_TOPIC = "/tf"
#: What the ground side of the relay is called, relative to the fleet's namespace.
GROUND_PREFIX = "ground"


def uav_topic(pattern: str, uav_id: int) -> str:
    """``pattern`` with ``{i}`` replaced by the UAV id (``uav{i}/state`` -> ``uav2/state``)."""
    return pattern.format(i=uav_id)
