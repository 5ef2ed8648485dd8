"""The vehicle node as a real process: state at f_l, buffer-driven motion, input validation."""

from __future__ import annotations

import math
import signal
import statistics
import time
from pathlib import Path

import pytest
from support.processes import ros2_run_command, ros_env, wait_until
from support.stamps import stamp_seconds

PERIOD = 0.1
GAIN = 0.05


def _scenario(tmp_path: Path, vehicle_body: str = "", name: str = "vehicle.yaml") -> Path:
    path = tmp_path / name
    path.write_text(
        f"/**:\n  ros__parameters:\n    n_uav: 1\n    control_period: {PERIOD}\n    planning_gain: {GAIN}\n"
        "    seed: 1\n"
        "/**/vehicle:\n  ros__parameters:\n    profiles: [crazyflie_agile]\n    initial_positions: [0.0, 0.0]\n"
        "    altitude: 1.0\n" + vehicle_body)
    return path


def _start_vehicle(processes, ros_domain, tmp_path: Path, params: Path, uav_id: int = 1):
    log = tmp_path / "vehicle.log"
    cmd = ros2_run_command("netuav_vehicle", "vehicle", [
        "--ros-args", "-r", f"__ns:=/uav{uav_id}", "-p", f"uav_id:={uav_id}", "--params-file", str(params)])
    return processes.start(cmd, env=ros_env(ros_domain), log=log), log



class _Harness:
    def __init__(self, context):
        import rclpy
        from geometry_msgs.msg import PoseStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from netuav_msgs.msg import ControlSequence, UavState

        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        self.node = rclpy.create_node("vehicle_test", context=context)
        self.clock = self.node.get_clock()
        self.states: list = []
        self.truth: list = []
        self.poses: list = []
        self.subs = [
            self.node.create_subscription(UavState, "/uav1/state", self.states.append, qos),
            self.node.create_subscription(UavState, "/uav1/ground_truth", self.truth.append, qos),
            self.node.create_subscription(PoseStamped, "/uav1/pose", self.poses.append, qos),
        ]
        self.control_pub = self.node.create_publisher(ControlSequence, "/uav1/control", qos)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def wait_states(self, count: int, timeout: float) -> bool:
        return wait_until(lambda: (self.executor.spin_once(timeout_sec=0.05) or True) and len(self.states) >= count,
                          timeout, interval=0.0)

    def sequence(self, ux: float, uy: float, length: int, **override):
        from netuav_msgs.msg import ControlSequence

        msg = ControlSequence()
        msg.header.stamp = self.clock.now().to_msg()
        msg.header.frame_id = "world"
        msg.uav_id = 1
        msg.seq = 0
        msg.control_period = PERIOD
        msg.inputs_x = [float(ux)] * length
        msg.inputs_y = [float(uy)] * length
        for key, value in override.items():
            setattr(msg, key, value)
        return msg

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def test_vehicle_follows_buffer_and_rejects_bad_sequences(tmp_path, ros_domain, processes, rclpy_context):
    proc, log = _start_vehicle(processes, ros_domain, tmp_path, _scenario(tmp_path))
    h = _Harness(rclpy_context)
    try:
        assert h.wait_states(25, 60.0), f"{len(h.states)} states (exit {proc.poll()}):\n{log.read_text()}"
        assert wait_until(lambda: (h.executor.spin_once(timeout_sec=0.05) or True)
                          and h.control_pub.get_subscription_count() >= 1, 30.0)
        h.spin_for(0.5)

        # --- before any sequence: ~10 Hz, failsafe, hovering at the start
        first = list(h.states)
        stamps = [stamp_seconds(s.header.stamp) for s in first]
        dts = [b - a for a, b in zip(stamps, stamps[1:])]
        assert abs(statistics.median(dts) - PERIOD) < 0.01, dts
        assert [s.seq for s in first] == list(range(first[0].seq, first[0].seq + len(first)))
        assert all(s.failsafe and s.buffer_index == 0 and s.uplink_delay == 0.0 for s in first)
        assert all(s.uav_id == 1 and s.header.frame_id == "world" for s in first)
        assert all(tuple(s.applied_input) == (0.0, 0.0) for s in first)
        x0 = first[-1].position.x
        assert abs(x0) < 0.05 and abs(first[-1].position.z - 1.0) < 0.05
        assert h.truth and h.poses
        truth = {t.seq: t for t in h.truth}
        assert all(truth[s.seq] == s for s in first if s.seq in truth)
        pose = h.poses[-1]
        assert pose.header.frame_id == "world"
        q = pose.pose.orientation
        assert abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0) < 1e-9

        # --- invalid sequences are dropped, the vehicle holds
        bad = [
            h.sequence(math.nan, 0.0, 20),
            h.sequence(1.0, 0.0, 20, uav_id=2),
            h.sequence(1.0, 0.0, 20, control_period=0.2),
            h.sequence(1.5, 0.0, 20),
            h.sequence(1.0, 0.0, 20, inputs_y=[0.0] * 5),
        ]
        for msg in bad:
            h.control_pub.publish(msg)
            h.spin_for(0.05)
        n_before = len(h.states)
        h.spin_for(1.5)
        after_bad = h.states[n_before:]
        assert len(after_bad) >= 10 and proc.poll() is None
        assert all(s.failsafe for s in after_bad)
        assert abs(h.states[-1].position.x - x0) < 0.02
        text = log.read_text()
        assert "rejected ControlSequence" in text, text

        # --- a valid sequence u = (1, 0), 20 long, stamped now
        start = len(h.states)
        sequence = h.sequence(1.0, 0.0, 20)
        h.control_pub.publish(sequence)
        h.spin_for(2.0 + 1.5)
        run = h.states[start:]
    finally:
        h.close()
    active = [k for k, s in enumerate(run) if not s.failsafe]
    assert 10 <= len(active) <= 20 and active[0] >= 1, [(s.failsafe, s.buffer_index) for s in run]
    # A state reports the element its vehicle applied at the previous tick,
    # whose time is the previous state's stamp: element round(f_l tau_u) + 1
    # (Sec. II-B), failsafe past the 20th. Timer jitter or a stalled tick
    # changes which elements are applied, never this relation.
    sent = stamp_seconds(sequence.header.stamp)
    checked = 0
    for prev, state in zip(run, run[1:]):
        if state.seq != prev.seq + 1:
            continue  # a state lost on the way: the previous tick's time is unknown
        steps = (stamp_seconds(prev.header.stamp) - sent) / PERIOD
        element = math.floor(steps + 0.5) + 1
        # Within float noise of a half period either neighbour is right.
        allowed = {element, element + 1} if abs(steps % 1.0 - 0.5) < 1e-5 else {element}
        if not state.failsafe:
            assert state.buffer_index in allowed, (state.buffer_index, allowed)
            checked += 1
        elif state.seq > run[active[0]].seq:  # after the sequence was followed: exhausted
            assert max(allowed) > 20, (state.buffer_index, allowed)
    assert checked >= 10, checked
    assert active == list(range(active[0], active[0] + len(active)))  # one contiguous run
    assert len(run) - active[-1] >= 5
    assert all(tuple(run[k].applied_input) == (1.0, 0.0) for k in active)
    assert all(0.0 <= run[k].uplink_delay < 2.1 for k in active)
    # x advances ~v per tick while the sequence lasts, then holds.
    xs = [run[k].position.x for k in active]
    steps = [b - a for a, b in zip(xs, xs[1:])]
    assert abs(statistics.median(steps[3:]) - GAIN) < 0.015, steps
    final = run[-1].position
    assert abs(final.x - x0 - GAIN * len(active)) < 0.1, (final.x, x0, len(active))
    assert abs(final.y) < 0.05 and abs(final.z - 1.0) < 0.1

    assert processes.stop(proc, signal.SIGINT) == 0, log.read_text()
    assert "stopping:" in log.read_text()


@pytest.mark.parametrize(("body", "named"), [("    profile: no_such_quadrotor\n", "no_such_quadrotor"),
                                           ("    wind:\n      gust_time_constant: 0.0\n", "wind.gust_time_constant")])
def test_vehicle_rejects_bad_configuration(tmp_path, ros_domain, processes, body, named):
    """A value the profile registry or the wind model refuses is the user's: one line naming it, exit 2."""
    params = _scenario(tmp_path, body)
    proc, log = _start_vehicle(processes, ros_domain, tmp_path, params)
    assert wait_until(lambda: proc.poll() is not None, 60.0), "vehicle did not exit on a bad configuration"
    text = log.read_text()
    assert proc.returncode == 2, text
    lines = [line for line in text.splitlines() if "invalid configuration" in line]
    assert len(lines) == 1 and named in lines[0] and "Traceback" not in text, text


def test_vehicle_drifts_with_the_configured_wind(tmp_path, ros_domain, processes, rclpy_context):
    """wind.mean reaches the physics: hovering in 1 m/s east wind, the agile UAV settles
    c w / (m kp) = 0.01 * 1 / (0.027 * 4) = 0.093 m downwind (steady drag against the P loop)."""
    params = _scenario(tmp_path, "    wind:\n      mean: [1.0, 0.0]\n      gust_std: 0.0\n")
    proc, log = _start_vehicle(processes, ros_domain, tmp_path, params)
    h = _Harness(rclpy_context)
    try:
        assert h.wait_states(50, 60.0), f"{len(h.states)} states (exit {proc.poll()}):\n{log.read_text()}"
    finally:
        h.close()
    last = h.states[-1]
    assert last.failsafe  # no plan: holding (0, 0)
    assert abs(last.position.x - 0.0926) < 0.01 and abs(last.position.y) < 0.005, last.position
    assert processes.stop(proc, signal.SIGINT) == 0, log.read_text()
