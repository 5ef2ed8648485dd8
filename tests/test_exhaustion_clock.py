"""ROS time jumping backwards under the whole graph: a looping player's /clock drives every node.

The relay, both vehicles (with gusty wind) and the ground station run with
``use_sim_time:=true``; ``netuav_bag player --loop --clock`` plays an 8 s
bag whose clock starts at 1000 s, so every 8 s ROS time jumps back from
~1008 s to 1000 s.  The test listens as a ROS user would (/clock, the
ground station's diagnostics, the vehicles' states) and checks that every
node logs each jump once, that planning resumes on the new timeline with
fresh observation ages (a station that kept its old-timeline observation
would see negative ages), that no estimate is NaN, that the vehicles leave
failsafe, and that every node stops cleanly.
"""

from __future__ import annotations

import dataclasses
import math
import signal
import time
from pathlib import Path

import yaml
from support.processes import REPO, node_command, ros2_run_command, ros_env, wait_until

from netuav_sim.graph import graph_description

BAG_START_S = 1000.0
BAG_LENGTH_S = 8.0
LOOPS = 2  # backward jumps to see
CONTROL_PERIOD_S = 0.1


def _clock_bag(bag: Path) -> None:
    """A bag of one harmless topic at 10 Hz whose log times run 1000..1008 s: the player's clock source."""
    from mcap_ros2._dynamic import serialize_dynamic

    from netuav_bag import msg_definitions as md
    from netuav_bag.rosbag2 import Rosbag2McapWriter, offered_qos_yaml

    name = "std_msgs/msg/String"
    encode = serialize_dynamic(name, md.message_definition(name))[name]
    with Rosbag2McapWriter(bag) as w:
        w.add_topic("/clock_source", name, md.message_definition(name), md.type_hash(name), offered_qos_yaml())
        for k in range(int(BAG_LENGTH_S * 10) + 1):
            w.write("/clock_source", encode({"data": str(k)}), round((BAG_START_S + 0.1 * k) * 1e9))


def _scenario(tmp: Path) -> Path:
    doc = yaml.safe_load((REPO / "netuav_sim" / "config" / "step.yaml").read_text())
    doc["/**/ground_station"]["ros__parameters"]["compensation"] = "linear"
    doc["/**/ground_station"]["ros__parameters"]["stale_timeout"] = 1.5
    doc["/**/vehicle"]["ros__parameters"]["wind"] = {"mean": [0.2, 0.0], "gust_std": 0.1, "gust_time_constant": 2.0}
    doc["/**/delay_relay"]["ros__parameters"] = {"uplink": {"delay": {"type": "constant", "value": 0.2}},
                                                 "downlink": {"delay": {"type": "constant", "value": 0.2}}}
    path = tmp / "scenario.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_looping_player_clock_resets_every_node(tmp_path: Path, ros_domain, processes, rclpy_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from netuav_msgs.msg import GroundDiagnostics, UavState

    bag = tmp_path / "clock_bag"
    _clock_bag(bag)
    env = ros_env(ros_domain)
    nodes = [dataclasses.replace(n, overrides=(*n.overrides, ("use_sim_time", True)))
             for n in graph_description(_scenario(tmp_path), tmp_path / "out") if n.executable != "recorder"]
    procs = {}
    for n in nodes:
        procs[n.name] = processes.start(node_command(n), env=env, log=tmp_path / f"{n.name}.log")

    probe = rclpy.create_node("clock_probe", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(probe)
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    clocks: list[tuple[float, float]] = []
    diags: list[tuple[float, GroundDiagnostics]] = []
    states: dict[int, list[tuple[float, UavState]]] = {1: [], 2: []}
    probe.create_subscription(Clock, "/clock", lambda m: clocks.append(
        (time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9)), qos)
    probe.create_subscription(GroundDiagnostics, "/ground/diagnostics",
                              lambda m: diags.append((time.monotonic(), m)), qos)
    for i in (1, 2):
        probe.create_subscription(UavState, f"/uav{i}/state", lambda m, i=i: states[i].append((time.monotonic(), m)),
                                  qos)

    def spin_until(predicate, timeout: float) -> bool:
        return wait_until(lambda: executor.spin_once(timeout_sec=0.05) or predicate(), timeout, interval=0.0)

    def jumps() -> list[float]:  # wall times at which /clock went back
        return [t for (t, c), (_, prev) in zip(clocks[1:], clocks[:-1]) if c < prev - 1.0]

    ground_log = tmp_path / "ground_station.log"
    assert wait_until(lambda: "ground station:" in ground_log.read_text(errors="replace"), 60.0), \
        ground_log.read_text(errors="replace")[-2000:]
    player = processes.start(ros2_run_command("netuav_bag", "player", [
        str(bag), "--loop", "--clock", "--wait-subscribers", "0"]), env=env, log=tmp_path / "player.log")
    try:
        assert spin_until(lambda: len(jumps()) >= LOOPS, 60.0 + LOOPS * BAG_LENGTH_S), \
            f"{len(clocks)} clock messages; player: {(tmp_path / 'player.log').read_text()[-1000:]}"
        spin_until(lambda: False, 2.5)  # the last loop's first seconds
    finally:
        executor.shutdown()
        probe.destroy_node()
    player.send_signal(signal.SIGINT)
    assert player.wait(20) == 0
    for name, proc in reversed(list(procs.items())):
        proc.send_signal(signal.SIGINT)
        assert proc.wait(30) == 0, (tmp_path / f"{name}.log").read_text(errors="replace")[-2000:]

    seen = jumps()
    for n in nodes:
        text = (tmp_path / f"{n.name}.log").read_text(errors="replace")
        assert "Traceback" not in text and "reset failed" not in text, text[-2000:]
        count = text.count("ROS time jumped back")
        assert count == len(seen), f"{n.name} logged {count} backward jumps, /clock made {len(seen)}"
    assert all(math.isfinite(v) for _, d in diags for v in (*d.estimate_x, *d.estimate_y))
    for jump in seen:
        # Planning again on the new timeline after the jump (downlink 0.2 s, then the next step; 2.5 s allowed) ...
        after = [d for t, d in diags if jump <= t <= jump + 2.5]
        stamps = [d.header.stamp.sec + d.header.stamp.nanosec * 1e-9 for d in after]
        new = [d for d, s in zip(after, stamps) if s < BAG_START_S + 3.0]
        assert new, "no control step on the new timeline after the jump"
        first = next(t for t, d in diags if t >= jump and d in new)
        print(f"clock jump back: planning on the new timeline {first - jump:.2f} s after it")
        # ... with every UAV active on fresh observations: ages as the link makes them, never negative.
        for d in new[3:]:
            assert all(d.active), list(d.active)
            assert all(0.0 <= a < 1.0 for a in d.observation_age), list(d.observation_age)
        # The vehicles follow plans again (not in failsafe) within 2 s of the jump.
        for i in (1, 2):
            later = [m for t, m in states[i] if jump + 2.0 <= t <= jump + 2.5]
            assert later and not any(m.failsafe for m in later), f"uav{i} still in failsafe after the jump"
