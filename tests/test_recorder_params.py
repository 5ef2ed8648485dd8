"""The recorder's topic filter as a live parameter, set through the parameter services as ``ros2 param set`` does."""

from __future__ import annotations

import json
import signal
import sys
import time
from pathlib import Path

from support.processes import REPO, ros2_run_command, ros_env, wait_until

PUBLISHER = REPO / "tests" / "support" / "publisher.py"


class ParamClient:
    """SetParameters / GetParameters calls on one node, from the test's own rclpy context."""

    def __init__(self, context) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.node = rclpy.create_node("param_probe", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def call(self, service: str, srv_type: type, request):
        client = self.node.create_client(srv_type, service)
        try:
            assert client.wait_for_service(timeout_sec=20.0), f"no service {service}"
            future = client.call_async(request)
            self.executor.spin_until_future_complete(future, timeout_sec=20.0)
            assert future.done(), f"{service}: no answer"
            return future.result()
        finally:
            self.node.destroy_client(client)

    def set(self, node: str, name: str, value):
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        kind = Parameter.Type.STRING_ARRAY if isinstance(value, list) else None
        param = Parameter(name, kind, value) if kind else Parameter(name, value=value)
        request = SetParameters.Request(parameters=[param.to_parameter_msg()])
        return self.call(f"{node}/set_parameters", SetParameters, request).results[0]

    def get(self, node: str, name: str):
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        values = self.call(f"{node}/get_parameters", GetParameters, GetParameters.Request(names=[name])).values
        return parameter_value_to_python(values[0])

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def test_topic_filter_changes_live(tmp_path: Path, ros_domain, processes, rclpy_context):
    """Newly matching topics are recorded from the change on, dropped ones no longer; bad values change nothing."""
    from netuav_bag.rosbag2 import Rosbag2McapReader

    bag, log = tmp_path / "bag", tmp_path / "recorder.log"
    env = ros_env(ros_domain)
    rec = processes.start(ros2_run_command("netuav_bag", "recorder", [
        "--ros-args", "-p", f"output:={bag}", "-p", "topics:=['/probe_a']"]), env=env, log=log)
    for topic in ("/probe_a", "/probe_b"):
        processes.start([sys.executable, str(PUBLISHER), topic, "std_msgs/msg/String",
                         json.dumps({"data": topic}), "50"], env=env, log=tmp_path / f"{topic[1:]}.log")
    assert wait_until(lambda: "recording /probe_a" in log.read_text() or rec.poll() is not None, 30.0), \
        log.read_text()
    client = ParamClient(rclpy_context)
    try:
        assert client.get("/recorder", "topic_prefixes") == []  # the effective filter, not the default
        time.sleep(1.0)
        assert "/probe_b" not in log.read_text()

        result = client.set("/recorder", "topics", ["/probe_a", "/probe_b"])
        assert result.successful, result.reason
        assert wait_until(lambda: "recording /probe_b" in log.read_text(), 10.0), log.read_text()
        added_ns = time.time_ns()

        for name, value, reason in (("topic_prefixes", ["~private"], "is not a topic name"),
                                    ("topics", [""], "is not a topic name")):
            result = client.set("/recorder", name, value)
            assert not result.successful and reason in result.reason, result.reason
        assert client.get("/recorder", "topics") == ["/probe_a", "/probe_b"]
        assert client.get("/recorder", "topic_prefixes") == []
        result = client.set("/recorder", "topics", [])
        assert not result.successful and "nothing to record" in result.reason
        result = client.set("/recorder", "output", str(tmp_path / "other"))
        assert not result.successful  # structural: read-only

        time.sleep(1.0)
        result = client.set("/recorder", "topics", ["/probe_b"])
        assert result.successful, result.reason
        assert wait_until(lambda: "no longer recording /probe_a" in log.read_text(), 10.0), log.read_text()
        removed_ns = time.time_ns()
        time.sleep(1.0)
    finally:
        client.close()
    rec.send_signal(signal.SIGINT)
    assert rec.wait(20) == 0, log.read_text()
    times: dict[str, list[int]] = {"/probe_a": [], "/probe_b": []}
    for topic, _data, log_time, _pub in Rosbag2McapReader(bag).messages():
        times[topic].append(log_time)
    assert len(times["/probe_a"]) > 50 and max(times["/probe_a"]) < removed_ns
    assert len(times["/probe_b"]) > 50 and min(times["/probe_b"]) >= added_ns - 2_000_000_000
    assert max(times["/probe_b"]) > removed_ns + 500_000_000  # still recorded after /probe_a went
