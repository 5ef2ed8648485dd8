"""A recorded run's observations drive a ground station with another compensation mode."""

from __future__ import annotations

import time

import numpy as np
from support.processes import REPO, ros2_run_command, ros_env
from support.stamps import stamp_seconds

STEP = REPO / "netuav_sim" / "config" / "step.yaml"


def _recorded_observations(mcap_path):
    """(stamp, uav, x, y) of every /ground/uav<i>/state in the bag, read with mcap_ros2 only.

    x, y are the planner state the scenario feeds back (``planner_state: reference``): the reference x*.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    rows, log_times = [], []
    with open(mcap_path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _s, _channel, message, msg in reader.iter_decoded_messages(
                topics=["/ground/uav1/state", "/ground/uav2/state"]):
            rows.append((stamp_seconds(msg.header.stamp), msg.uav_id,
                         msg.reference.x, msg.reference.y))
            log_times.append(message.log_time * 1e-9)
    return np.array(rows), min(log_times), max(log_times)


def _bag_span(bag_dir):
    """(start, end) of the bag from its metadata.yaml, s: the span of the player's /clock."""
    import yaml

    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    start = info["starting_time"]["nanoseconds_since_epoch"] * 1e-9
    return start, start + info["duration"]["nanoseconds"] * 1e-9


def test_replay_feeds_a_ground_station(recorded_graph_run, tmp_path, ros_domain,
                                       processes, rclpy_context):
    """The recorded run used the online LS-SVR; the replay runs a ground station with none."""
    assert recorded_graph_run.returncode == 0, recorded_graph_run.stderr[-2000:]
    out = recorded_graph_run.out
    observations, _first_log, _last_log = _recorded_observations(out / "bag" / "bag_0.mcap")
    assert len(observations) > 100

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from netuav_msgs.msg import GroundDiagnostics

    node = rclpy.create_node("netuav_test_replay_probe", context=rclpy_context)
    diagnostics: list = []
    node.create_subscription(GroundDiagnostics, "/ground/diagnostics", diagnostics.append, 50)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    processes.start(ros2_run_command("netuav_ground", "ground_station", [
        "--ros-args", "--params-file", str(STEP), "-p", "ground_station:compensation:=none",
        "-p", "use_sim_time:=true"]), env=ros_env(ros_domain), log=tmp_path / "ground.log")
    player = processes.start(ros2_run_command("netuav_bag", "player", [
        str(out / "bag"), "--topics", "/ground/uav1/state", "/ground/uav2/state", "--clock", "--rate", "2",
        "--wait-subscribers", "10"]), env=ros_env(ros_domain), log=tmp_path / "player.log")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and player.poll() is None:
        executor.spin_once(timeout_sec=0.05)
    for _ in range(20):
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    node.destroy_node()
    assert player.returncode == 0, (tmp_path / "player.log").read_text()[-2000:]
    assert len(diagnostics) > 50, (tmp_path / "ground.log").read_text()[-2000:]
    assert {d.compensation_mode for d in diagnostics} == {"none"}
    stamps = np.array([stamp_seconds(d.header.stamp) for d in diagnostics])
    # The ground station ran on the bag's clock, not on the wall clock of the replay: the player's
    # /clock spans the bag (the station plans from its known start from the clock's first tick on, so
    # its first steps may come before the first replayed state).
    bag_start, bag_end = _bag_span(out / "bag")
    assert bag_start - 1.0 <= stamps.min() and stamps.max() <= bag_end + 1.0, (bag_start, stamps.min(), bag_end)
    # Mode none: its estimate is the newest replayed observation, one of the recorded planner states.
    for d in diagnostics[-10:]:
        for q, uav in enumerate(d.uav_ids):
            recorded_xy = observations[observations[:, 1] == uav][:, 2:4]
            gap = np.min(np.linalg.norm(recorded_xy - [d.estimate_x[q], d.estimate_y[q]], axis=1))
            assert gap < 1e-9, (uav, gap)
