"""The recorder's topic filter as a live parameter, set through the parameter services as ``ros2 param set`` does."""

from __future__ import annotations

import json
import signal
import sys
import time
from pathlib import Path

from support.params import ParameterServices
from support.processes import REPO, ros2_run_command, ros_env, wait_until

PUBLISHER = REPO / "tests" / "support" / "publisher.py"


class ParamClient(ParameterServices):
    """Parameter service calls from a node of the test's own rclpy context."""

    def __init__(self, context) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        node = rclpy.create_node("param_probe", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        super().__init__(node, executor)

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
