"""The ground_station node as a process: configuration errors and the control step."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.processes import ros2_run_command, ros_env

STEP = Path(__file__).resolve().parents[1] / "netuav_sim" / "config" / "step.yaml"
PUBLISHER = Path(__file__).parent / "support" / "publisher.py"


@pytest.mark.parametrize("override,named", [
    ("ground_station:compensation:=magic", "compensation"),
    ("ground_station:mpc.horizon:=0", "mpc.horizon"),
    ("ground_station:mpc.control_horizon:=30", "mpc.control_horizon"),
    ("ground_station:learner.budget:=0", "budget"),
    ("ground_station:no_such_parameter:=1", "no_such_parameter"),
])
def test_bad_configuration_stops_with_a_clear_message(override, named, ros_domain):
    proc = subprocess.run(ros2_run_command("netuav_ground", "ground_station",
                                           ["--ros-args", "--params-file", str(STEP), "-p", override]),
                          env=ros_env(ros_domain), capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if "invalid configuration" in line]
    assert len(lines) == 1 and named in lines[0], proc.stderr


def test_plans_once_every_uav_was_observed(ros_domain, processes, rclpy_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from visualization_msgs.msg import Marker, MarkerArray

    from netuav_msgs.msg import ControlSequence, GroundDiagnostics

    processes.start(ros2_run_command("netuav_ground", "ground_station",
                                     ["--ros-args", "--params-file", str(STEP),
                                      "-p", "ground_station:compensation:=linear"]), env=ros_env(ros_domain))
    node = rclpy.create_node("netuav_test_probe", context=rclpy_context)
    plans, diagnostics, markers = [], [], []
    node.create_subscription(ControlSequence, "/ground/uav2/control", plans.append, 10)
    node.create_subscription(MarkerArray, "/ground/markers", markers.append, 10)
    node.create_subscription(GroundDiagnostics, "/ground/diagnostics", diagnostics.append, 10)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)

    def spin_for(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)

    # Only UAV 1 reports: the MPC must not run yet (paper Sec. III).
    uav1 = processes.start([sys.executable, str(PUBLISHER), "/ground/uav1/state", "netuav_msgs/msg/UavState",
                            json.dumps({"uav_id": 1, "header.stamp": "$now", "position.x": 0.0})],
                           env=ros_env(ros_domain))
    spin_for(3.0)
    assert not plans
    processes.start([sys.executable, str(PUBLISHER), "/ground/uav2/state", "netuav_msgs/msg/UavState",
                     json.dumps({"uav_id": 2, "header.stamp": "$now", "position.x": 0.0})], env=ros_env(ros_domain))
    end = time.monotonic() + 15
    while time.monotonic() < end and (len(plans) < 5 or not markers):
        executor.spin_once(timeout_sec=0.05)
    processes.stop(uav1)
    executor.shutdown()
    node.destroy_node()
    assert len(plans) >= 5, "no ControlSequence after both UAVs reported"
    plan = plans[-1]
    assert plan.uav_id == 2 and plan.control_period == pytest.approx(0.1)
    assert len(plan.inputs_x) == len(plan.inputs_y) == 20
    # From (0, 0) towards (2, -2): the first input points +x, -y, within |u| <= 1.
    assert 0 < plan.inputs_x[0] <= 1.0 and -1.0 <= plan.inputs_y[0] < 0
    assert list(plan.reference_x[:1]) == [2.0] and list(plan.reference_y[:1]) == [-2.0]
    assert diagnostics and diagnostics[-1].compensation_mode == "linear"
    assert list(diagnostics[-1].uav_ids) == [1, 2]
    # The reference (step.yaml's target) and the estimates, one sphere per UAV each, in world.
    shown = {(m.ns, m.id): m for m in markers[-1].markers}
    assert set(shown) == {("estimate", 1), ("estimate", 2), ("reference", 1), ("reference", 2)}
    assert all(m.header.frame_id == "world" and m.type == Marker.SPHERE for m in shown.values())
    assert (shown["reference", 2].pose.position.x, shown["reference", 2].pose.position.y) == (2.0, -2.0)
    # Both UAVs report (0, 0) stamped now: the estimate is y + gamma, within a step's motion of it.
    assert abs(shown["estimate", 2].pose.position.x) < 0.5 and abs(shown["estimate", 2].pose.position.y) < 0.5


def test_oracle_mode_estimates_the_ground_truth(ros_domain, processes, rclpy_context):
    """In the oracle mode the ground station's estimate is the UAV's undelayed ground truth, not its observation."""
    from rclpy.executors import SingleThreadedExecutor

    from netuav_msgs.msg import GroundDiagnostics

    processes.start(ros2_run_command("netuav_ground", "ground_station",
                                     ["--ros-args", "--params-file", str(STEP),
                                      "-p", "ground_station:compensation:=oracle"]), env=ros_env(ros_domain))
    import rclpy

    node = rclpy.create_node("netuav_test_oracle_probe", context=rclpy_context)
    diagnostics: list = []
    node.create_subscription(GroundDiagnostics, "/ground/diagnostics", diagnostics.append, 10)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    for uav in (1, 2):
        for topic, x in ((f"/ground/uav{uav}/state", 0.0), (f"/uav{uav}/ground_truth", 1.5 + uav)):
            processes.start([sys.executable, str(PUBLISHER), topic, "netuav_msgs/msg/UavState",
                             json.dumps({"uav_id": uav, "header.stamp": "$now", "position.x": x,
                                         "position.y": -0.5})], env=ros_env(ros_domain))
    end = time.monotonic() + 30
    while time.monotonic() < end and len(diagnostics) < 5:
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    node.destroy_node()
    assert len(diagnostics) >= 5, "no diagnostics from the oracle ground station"
    last = diagnostics[-1]
    assert last.compensation_mode == "oracle"
    assert list(last.estimate_x) == [2.5, 3.5] and list(last.estimate_y) == [-0.5, -0.5]
