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
    ("ground_station:estimator.budget:=0", "estimator.budget"),
    ("ground_station:learner.budget:=100", "estimator.budget"),  # the former name, refused naming the new one
    ("ground_station:no_such_parameter:=1", "no_such_parameter"),
])
def test_bad_configuration_stops_with_a_clear_message(override, named, ros_domain):
    proc = subprocess.run(ros2_run_command("netuav_ground", "ground_station",
                                           ["--ros-args", "--params-file", str(STEP), "-p", override]),
                          env=ros_env(ros_domain), capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if "invalid configuration" in line]
    assert len(lines) == 1 and named in lines[0], proc.stderr


def test_plans_from_the_start_then_from_the_observed_reference(ros_domain, processes, rclpy_context):
    """No state yet: it plans from initial_positions; then UAV 2's observed trajectory reference replaces its start.

    The default ``planner_state: reference`` feeds back ``UavState.reference``,
    not the position; a state with a non-finite reference is rejected.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from visualization_msgs.msg import Marker, MarkerArray

    from netuav_msgs.msg import ControlSequence, GroundDiagnostics

    processes.start(ros2_run_command("netuav_ground", "ground_station",
                                     ["--ros-args", "--params-file", str(STEP),
                                      "-p", "ground_station:compensation:=linear",
                                      "-p", "ground_station:initial_positions:=[0.0, 0.0, 3.0, -1.0]"]),
                    env=ros_env(ros_domain))
    node = rclpy.create_node("netuav_test_probe", context=rclpy_context)
    plans, diagnostics, markers = [], [], []
    node.create_subscription(ControlSequence, "/ground/uav2/control", plans.append, 10)
    node.create_subscription(MarkerArray, "/ground/markers", markers.append, 10)
    node.create_subscription(GroundDiagnostics, "/ground/diagnostics", diagnostics.append, 10)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)

    def spin_until(seconds: float, done) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not done():
            executor.spin_once(timeout_sec=0.05)

    # Nothing observed: plans from UAV 2's start (3, -1) towards (2, -2): -x, -y.
    spin_until(15.0, lambda: len(plans) >= 5 and markers)
    assert len(plans) >= 5, "no ControlSequence before any observation"
    plan = plans[-1]
    assert plan.uav_id == 2 and plan.control_period == pytest.approx(0.1)
    assert len(plan.inputs_x) == len(plan.inputs_y) == 20
    assert -1.0 <= plan.inputs_x[0] < 0 and -1.0 <= plan.inputs_y[0] < 0
    assert list(plan.reference_x[:1]) == [2.0] and list(plan.reference_y[:1]) == [-2.0]
    assert diagnostics and diagnostics[-1].compensation_mode == "linear"
    assert list(diagnostics[-1].uav_ids) == [1, 2]
    # The reference (step.yaml's target) and the estimates, one sphere per UAV each, in world.
    shown = {(m.ns, m.id): m for m in markers[-1].markers}
    assert set(shown) == {("estimate", 1), ("estimate", 2), ("reference", 1), ("reference", 2)}
    assert all(m.header.frame_id == "world" and m.type == Marker.SPHERE for m in shown.values())
    assert (shown["reference", 2].pose.position.x, shown["reference", 2].pose.position.y) == (2.0, -2.0)
    # A non-finite reference is not trusted: rejected, counted.
    bad = processes.start([sys.executable, str(PUBLISHER), "/ground/uav2/state", "netuav_msgs/msg/UavState",
                           json.dumps({"uav_id": 2, "header.stamp": "$now", "reference.x": float("nan")})],
                          env=ros_env(ros_domain))
    spin_until(15.0, lambda: diagnostics[-1].rejected_messages > 0)
    processes.stop(bad)
    assert diagnostics[-1].rejected_messages > 0, "a NaN reference was not rejected"
    # UAV 2 reports its reference at (0, -4), its position at (0, 0), stamped now: the estimate
    # is the reference plus gamma, within a step's motion of it, while UAV 1 still has no observation.
    processes.start([sys.executable, str(PUBLISHER), "/ground/uav2/state", "netuav_msgs/msg/UavState",
                     json.dumps({"uav_id": 2, "header.stamp": "$now", "reference.x": 0.0, "reference.y": -4.0})],
                    env=ros_env(ros_domain))
    spin_until(15.0, lambda: diagnostics[-1].observation_age[1] < 0.5 and abs(diagnostics[-1].estimate_y[1] + 4) < 0.5)
    executor.shutdown()
    node.destroy_node()
    last = diagnostics[-1]
    assert last.observation_age[1] < 0.5 and last.observation_age[0] > 1.0, list(last.observation_age)
    assert abs(last.estimate_x[1]) < 0.5 and abs(last.estimate_y[1] + 4.0) < 0.5, (last.estimate_x, last.estimate_y)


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
        # The truth is the true planner state (planner_state: reference): the reference field, not the position.
        for topic, x in ((f"/ground/uav{uav}/state", 0.0), (f"/uav{uav}/ground_truth", 1.5 + uav)):
            processes.start([sys.executable, str(PUBLISHER), topic, "netuav_msgs/msg/UavState",
                             json.dumps({"uav_id": uav, "header.stamp": "$now", "reference.x": x,
                                         "reference.y": -0.5, "position.x": -7.0})], env=ros_env(ros_domain))
    end = time.monotonic() + 30
    while time.monotonic() < end and len(diagnostics) < 5:
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    node.destroy_node()
    assert len(diagnostics) >= 5, "no diagnostics from the oracle ground station"
    last = diagnostics[-1]
    assert last.compensation_mode == "oracle"
    assert list(last.estimate_x) == [2.5, 3.5] and list(last.estimate_y) == [-0.5, -0.5]
