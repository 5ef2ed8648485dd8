"""Serialized (CDR) sizes of the messages the simulated links carry, as the graph sends them.

The in-process simulator has no ROS messages; an ns-3 link needs each
packet's real size. It is the size of the message serialized from the
installed ``.msg`` definitions (mcap's ROS 2 serializer, no rclpy), with the
fields the nodes fill: frame ``world``, the plan and reference lengths, and
padded to a multiple of 4 bytes as the DDS payload is (the relay measures
the same bytes: a UavState is 168, not mcap's unpadded 165).
"""

from __future__ import annotations

from functools import cache
from typing import Any

from netuav_bag.msg_definitions import message_definition

__all__ = ["STATE_TYPE", "CONTROL_TYPE", "control_sequence_size", "uav_state_size"]

STATE_TYPE = "netuav_msgs/msg/UavState"
CONTROL_TYPE = "netuav_msgs/msg/ControlSequence"
_HEADER = {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "world"}


def _serialized_size(type_name: str, message: dict[str, Any]) -> int:
    """Bytes on the wire: the CDR encapsulation and body, padded to a multiple of 4 as DDS sends it."""
    from mcap_ros2._dynamic import serialize_dynamic

    size = len(serialize_dynamic(type_name, message_definition(type_name))[type_name](message))
    return size + (-size % 4)


@cache
def uav_state_size() -> int:
    """Bytes of one ``UavState`` (fixed size)."""
    return _serialized_size(STATE_TYPE, {"header": _HEADER})


@cache
def control_sequence_size(inputs: int, references: int) -> int:
    """Bytes of one ``ControlSequence`` with ``inputs`` planned inputs and ``references`` references per axis."""
    if inputs < 0 or references < 0:
        raise ValueError(f"lengths must be >= 0, got {inputs}, {references}")
    u, r = [0.0] * inputs, [0.0] * references
    return _serialized_size(CONTROL_TYPE, {"header": _HEADER, "inputs_x": u, "inputs_y": u,
                                           "reference_x": r, "reference_y": r})
