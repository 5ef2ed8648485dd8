"""``netuav_vehicle fleet``: several vehicle nodes in one process, each what a ``vehicle`` process would be."""

from __future__ import annotations

import signal
import subprocess

from support.processes import REPO, ros2_run_command, ros_env, wait_until

STEP = REPO / "netuav_sim" / "config" / "step.yaml"


def test_one_process_hosts_every_vehicle(ros_domain, processes,
                                         rclpy_context, tmp_path):
    """Three UAVs in one process: /uav<i>/vehicle nodes, states with their own ids, live parameters each, clean stop."""
    import rclpy
    from rcl_interfaces.srv import SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from tf2_msgs.msg import TFMessage

    from netuav_msgs.msg import UavState

    log = tmp_path / "fleet.log"
    proc = processes.start(ros2_run_command("netuav_vehicle", "fleet", [
        "--n-uav", "3", "--ros-args", "--params-file", str(STEP), "-p", "n_uav:=3"]), ros_env(ros_domain), log)
    node = rclpy.create_node("fleet_probe", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    states: dict[str, list] = {f"/uav{i}/state": [] for i in (1, 2, 3)}
    for topic, got in states.items():
        node.create_subscription(UavState, topic, got.append, 10)
    transforms: list = []
    node.create_subscription(TFMessage, "/tf", transforms.append, 100)
    try:
        assert wait_until(lambda: (executor.spin_once(timeout_sec=0.05) or True)
                          and all(len(v) >= 5 for v in states.values()) and len(transforms) >= 10, 60.0), \
            log.read_text()
        assert {topic: {m.uav_id for m in got} for topic, got in states.items()} == {
            "/uav1/state": {1}, "/uav2/state": {2}, "/uav3/state": {3}}
        # One /tf message a period with every vehicle's transform (the fleet's batch), not one per vehicle:
        # one per vehicle would carry 1 transform each. A vehicle whose tick comes twice before the
        # others' (a late period caught up, under load) sends the batch early, so a few carry fewer
        # (one suite: [uav1] then four with all three).
        frames = [sorted(t.child_frame_id for t in m.transforms) for m in transforms[-10:]]
        assert len(frames) == 10 and all(len(f) == len(set(f)) for f in frames), frames
        assert {f for batch in frames for f in batch} == {"uav1/base_link", "uav2/base_link", "uav3/base_link"}
        assert sum(map(len, frames)) / len(frames) >= 2.0, frames
        names = set(node.get_node_names_and_namespaces())
        assert {("vehicle", f"/uav{i}") for i in (1, 2, 3)} <= names, names
        client = node.create_client(SetParameters, "/uav3/vehicle/set_parameters")
        assert client.wait_for_service(timeout_sec=10.0)
        for value, ok in ((-1.0, False), (0.07, True)):
            future = client.call_async(SetParameters.Request(
                parameters=[Parameter("planning_gain", value=value).to_parameter_msg()]))
            executor.spin_until_future_complete(future, timeout_sec=10.0)
            assert future.result().results[0].successful is ok, value
    finally:
        executor.shutdown()
        node.destroy_node()
    assert processes.stop(proc, signal.SIGINT) == 0, log.read_text()
    assert "[fleet] stopping: 3 vehicles" in log.read_text()


def test_a_bad_configuration_of_one_vehicle_is_one_line_naming_it(ros_domain, tmp_path):
    """uav2 of a fleet told n_uav 1 is refused after uav1 started: one line naming uav2, exit 2, no traceback."""
    res = subprocess.run(ros2_run_command("netuav_vehicle", "fleet", [
        "--n-uav", "2", "--ros-args", "--params-file", str(STEP), "-p", "n_uav:=1"]), env=ros_env(ros_domain),
        capture_output=True, text=True, timeout=120)
    lines = [line for line in res.stderr.splitlines() if "pybullet build time" not in line and line.strip()]
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert [line for line in lines if "invalid configuration" in line] == [
        "fleet: invalid configuration (uav2): uav_id must be in 1..n_uav=1, got 2"], res.stderr
