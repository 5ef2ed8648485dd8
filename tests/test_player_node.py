"""The player node in its own process: timing, remapping, topic filter, content."""

from __future__ import annotations

import subprocess
import time

from support.processes import ros2_run_command, ros_env

N = 30
PERIOD_NS = 100_000_000  # 10 Hz


def _make_bag(bag):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from netuav_bag.msg_definitions import message_definition, type_hash
    from netuav_bag.rosbag2 import Rosbag2McapWriter, offered_qos_yaml
    from netuav_msgs.msg import UavState

    t0 = 1_700_000_000_000_000_000
    sent = []
    with Rosbag2McapWriter(bag) as w:
        for topic, type_name in (("/ground/uav1/state", "netuav_msgs/msg/UavState"),
                                 ("/ground/uav2/state", "netuav_msgs/msg/UavState"),
                                 ("/other/chatter", "std_msgs/msg/String")):
            w.add_topic(topic, type_name, message_definition(type_name), type_hash(type_name),
                        offered_qos_yaml("reliable", "volatile", depth=10))
        for i in range(N):
            msg = UavState(uav_id=1, seq=i, buffer_index=i % 7, failsafe=bool(i % 2))
            msg.position.x = 0.5 * i
            msg.applied_input = [0.1 * i, -0.2]
            sent.append(msg)
            t = t0 + i * PERIOD_NS
            w.write("/ground/uav1/state", serialize_message(msg), t, t)
            w.write("/ground/uav2/state", serialize_message(UavState(uav_id=2, seq=i)), t + 1000, t + 1000)
            w.write("/other/chatter", serialize_message(String(data=f"x{i}")), t + 2000, t + 2000)
    return sent


def _spin_while_playing(executor, proc, linger_s: float) -> None:
    """Take what the player sends until it exits (60 s at most), and ``linger_s`` more for the last messages."""
    deadline = time.monotonic() + 60.0
    while proc.poll() is None and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    end = time.monotonic() + linger_s
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


def test_play_rate_remap_filter(tmp_path, ros_domain, processes, rclpy_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from netuav_msgs.msg import UavState

    bag = tmp_path / "bag"
    sent = _make_bag(bag)
    node = rclpy.create_node("netuav_test_player_sub", context=rclpy_context)
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    got: list[tuple[float, UavState]] = []
    others: list = []
    # Timed by the player's own publish stamps, so a stall of this process does not count.
    node.create_subscription(UavState, "/replay/uav1/state",
                             lambda m, info: got.append((info["source_timestamp"] * 1e-9, m)), qos)
    for topic in ("/ground/uav2/state", "/ground/uav1/state"):
        node.create_subscription(UavState, topic, others.append, qos)
    node.create_subscription(String, "/other/chatter", others.append, qos)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    log = tmp_path / "player.log"
    args = [str(bag), "--rate", "2.0", "--topics", "/ground/uav1/state",
            "--remap", "/ground/uav1/state:=/replay/uav1/state", "--wait-subscribers", "10"]
    proc = processes.start(ros2_run_command("netuav_bag", "player", args), env=ros_env(ros_domain), log=log)
    _spin_while_playing(executor, proc, linger_s=1.0)
    executor.shutdown()
    node.destroy_node()
    assert proc.poll() == 0, log.read_text()
    assert len(got) == N, log.read_text()
    msgs = [m for _t, m in got]
    assert [m.seq for m in msgs] == list(range(N))
    for a, b in zip(msgs, sent):
        assert a == b
    # Paced at --rate 2.0: never ahead of the bag's 0.1 s spacing halved (the player waits for each
    # message's time), and well short of rate 1's spacing (the player's pacing error on a loaded machine
    # is not this test's: it only tells the two rates apart).
    total = got[-1][0] - got[0][0]
    assert (N - 1) * 0.05 * 0.9 <= total < (N - 1) * 0.1, total
    assert others == []


def test_help_and_bad_bag(tmp_path, ros_domain):
    env = ros_env(ros_domain)
    res = subprocess.run(ros2_run_command("netuav_bag", "player", ["--help"]), env=env,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "--rate" in res.stdout and "--remap" in res.stdout
    res = subprocess.run(ros2_run_command("netuav_bag", "player", [str(tmp_path / "missing")]), env=env,
                         capture_output=True, text=True, timeout=60)
    lines = res.stderr.strip().splitlines()  # one line naming the path, no traceback
    assert res.returncode == 2 and len(lines) == 1 and "missing" in lines[0] and "Traceback" not in res.stderr, \
        res.stderr
    res = subprocess.run(ros2_run_command("netuav_bag", "player", [str(tmp_path), "--rate", "0"]), env=env,
                         capture_output=True, text=True, timeout=60)
    lines = res.stderr.strip().splitlines()  # a bad option: one line naming it, before the bag is opened
    assert res.returncode == 2 and len(lines) == 1 and "--rate" in lines[0] and "Traceback" not in res.stderr, \
        res.stderr


def test_start_offset_and_sigint(tmp_path, ros_domain, processes):
    import signal

    bag = tmp_path / "bag"
    _make_bag(bag)
    log = tmp_path / "player.log"
    # Skipping 2.45 s of a 2.9 s bag leaves 5 messages per topic; no subscribers: no wait.
    proc = processes.start(ros2_run_command("netuav_bag", "player",
                                            [str(bag), "--start-offset", "2.45", "--wait-subscribers", "0",
                                             "--topics", "/ground/uav1/state"]),
                           env=ros_env(ros_domain), log=log)
    assert proc.wait(60) == 0, log.read_text()
    assert "played 5 messages" in log.read_text()
    proc = processes.start(ros2_run_command("netuav_bag", "player", [str(bag), "--loop", "--wait-subscribers", "0"]),
                           env=ros_env(ros_domain), log=log)
    time.sleep(3.0)
    assert proc.poll() is None
    assert processes.stop(proc, signal.SIGINT, timeout=10.0) == 0


def test_a_recorded_clock_drives_playback_and_gives_way_to_clock(tmp_path, ros_domain, processes, rclpy_context):
    """A lockstep bag's /clock is played as recorded (a use_sim_time node follows it tick by tick);
    with --clock the player's own clock replaces it, so there is one clock."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from netuav_bag.msg_definitions import message_definition, type_hash
    from netuav_bag.rosbag2 import Rosbag2McapWriter, offered_qos_yaml

    bag = tmp_path / "bag"
    with Rosbag2McapWriter(bag) as w:  # as a lockstep recorder writes it: log time = simulated time
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock", message_definition("rosgraph_msgs/msg/Clock"),
                    type_hash("rosgraph_msgs/msg/Clock"), offered_qos_yaml("reliable", "volatile", depth=10))
        w.add_topic("/other/chatter", "std_msgs/msg/String", message_definition("std_msgs/msg/String"),
                    type_hash("std_msgs/msg/String"), offered_qos_yaml("reliable", "volatile", depth=10))
        for k in range(N):
            t = k * PERIOD_NS
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = divmod(t, 1_000_000_000)
            w.write("/clock", serialize_message(clock), t, t)
            w.write("/other/chatter", serialize_message(String(data=f"x{k}")), t, t)
    node = rclpy.create_node("netuav_test_clock_sub", context=rclpy_context)
    got: list[int] = []
    node.create_subscription(Clock, "/clock", lambda m: got.append(m.clock.sec * 1_000_000_000 + m.clock.nanosec),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)

    def play(*extra: str) -> None:
        got.clear()
        log = tmp_path / "player.log"
        proc = processes.start(ros2_run_command("netuav_bag", "player", [str(bag), "--rate", "4", *extra]),
                               env=ros_env(ros_domain), log=log)
        _spin_while_playing(executor, proc, linger_s=0.5)
        assert proc.poll() == 0, log.read_text()

    play("--wait-subscribers", "10")
    assert got == [k * PERIOD_NS for k in range(N)]  # the recorded ticks, in order
    play("--clock", "40", "--wait-subscribers", "0", "--delay", "2")  # time to match the player's /clock
    # The player's clock: 40 Hz of bag time, not the recorded ticks (which would all sit on the 0.1 s grid).
    assert got and any(t % PERIOD_NS for t in got) and got == sorted(got)
    executor.shutdown()
    node.destroy_node()
