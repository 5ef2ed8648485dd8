"""Sample bags and message encoders shared by the rosbag2 tests (mcap_ros2 encodes, our writer writes)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from mcap_ros2._dynamic import serialize_dynamic

from netuav_bag import msg_definitions as md
from netuav_bag.rosbag2 import Rosbag2McapWriter, offered_qos_yaml


def ros_prefix() -> str | None:
    candidates = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    candidates += [sys.prefix, "/tmp/probe/venv"]
    for prefix in candidates:
        if Path(prefix, "share/ament_index/resource_index/packages/geometry_msgs").exists():
            return prefix
    return None


ROS_PREFIX = ros_prefix()


STRING = "std_msgs/msg/String"


POSE = "geometry_msgs/msg/PoseStamped"


T0 = 1_700_000_000_000_000_000


EXPECTED_KEYS = [
    "version",
    "storage_identifier",
    "duration",
    "starting_time",
    "message_count",
    "topics_with_message_count",
    "compression_format",
    "compression_mode",
    "relative_file_paths",
    "files",
    "custom_data",
    "ros_distro",
]


def encoder(type_name: str) -> Any:
    return serialize_dynamic(type_name, md.message_definition(type_name))[type_name]


def pose(i: int) -> dict[str, Any]:
    return {
        "header": {"stamp": {"sec": i, "nanosec": 1000 * i}, "frame_id": f"uav{i % 3}"},
        "pose": {
            "position": {"x": float(i), "y": -0.5 * i, "z": 10.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
        },
    }


def add_topics(w: Rosbag2McapWriter) -> None:
    w.add_topic("/chatter", STRING, md.message_definition(STRING), md.type_hash(STRING), offered_qos_yaml())
    w.add_topic(
        "/uav1/pose",
        POSE,
        md.message_definition(POSE),
        md.type_hash(POSE),
        offered_qos_yaml("best_effort", "volatile", "keep_last", 5),
    )


def write_sample_bag(bag: Path, n_str: int = 50, n_pose: int = 30, **kwargs: Any) -> None:
    enc_s, enc_p = encoder(STRING), encoder(POSE)
    with Rosbag2McapWriter(bag, **kwargs) as w:
        add_topics(w)
        for i in range(max(n_str, n_pose)):
            if i < n_str:
                w.write("/chatter", enc_s({"data": f"msg {i}"}), T0 + 2 * i * 1000, T0 + 2 * i * 1000 - 7)
            if i < n_pose:
                w.write("/uav1/pose", enc_p(pose(i)), T0 + (2 * i + 1) * 1000)
