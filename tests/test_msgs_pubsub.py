"""Every netuav_msgs type crosses from one process to another over DDS."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pytest
from support.processes import ros_env

PUBLISHER = Path(__file__).parent / "support" / "publisher.py"

CASES = [
    ("netuav_msgs/msg/UavState", {"uav_id": 2, "seq": 17, "position.x": 1.5, "position.y": -2.0,
                                  "applied_input": [0.25, -0.75], "buffer_index": 8, "failsafe": True}),
    ("netuav_msgs/msg/ControlSequence", {"uav_id": 1, "seq": 3, "control_period": 0.1,
                                         "inputs_x": [0.1, 0.2, 0.3], "inputs_y": [-0.1, -0.2, -0.3]}),
    ("netuav_msgs/msg/DelayRecord", {"topic": "/ground/uav1/control", "uav_id": 1, "seq": 9,
                                     "direction": 0, "sampled_delay": 0.7, "dropped": True,
                                     "reason": "loss"}),
    ("netuav_msgs/msg/GroundDiagnostics", {"step": 41, "mpc_status": "solved", "compensation_mode": "online",
                                           "uav_ids": [1, 2], "estimate_x": [0.5, 0.6], "active": [True, False]}),
]


def _get(msg, dotted: str):
    for part in dotted.split("."):
        msg = getattr(msg, part)
    return msg


@pytest.mark.parametrize("type_name,fields", CASES, ids=[c[0].rsplit("/", 1)[1] for c in CASES])
def test_message_crosses_processes(type_name, fields, ros_domain, processes, rclpy_context):
    import importlib

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    pkg, kind, cls = type_name.split("/")
    msg_type = getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
    topic = f"/netuav_test/{cls.lower()}"
    node = rclpy.create_node("netuav_test_subscriber", context=rclpy_context)
    received = []
    node.create_subscription(msg_type, topic, received.append,
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    proc = processes.start([sys.executable, str(PUBLISHER), topic, type_name, json.dumps(fields)],
                           env=ros_env(ros_domain))
    deadline = time.monotonic() + 20.0
    while not received and time.monotonic() < deadline and proc.poll() is None:
        executor.spin_once(timeout_sec=0.1)
    executor.shutdown()
    node.destroy_node()
    assert received, f"no {type_name} arrived from the publisher process (exit code {proc.poll()})"
    msg = received[0]
    for dotted, value in fields.items():
        got = _get(msg, dotted)
        if isinstance(value, list):
            got = [bool(g) if isinstance(value[0], bool) else g for g in got]
            assert got == pytest.approx(value), dotted
        else:
            assert got == value, dotted
