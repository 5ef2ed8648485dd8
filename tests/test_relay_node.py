"""The delay relay as a real process: bytes pass unchanged, delays follow the configured models."""

from __future__ import annotations

import math
import signal
import statistics
import time
from pathlib import Path

import pytest
from support.processes import ros2_run_command, ros_env, wait_until
from support.stamps import stamp_seconds

DATA_QOS_DEPTH = 10


def _scenario(tmp_path: Path, relay_body: str, name: str = "relay.yaml") -> Path:
    path = tmp_path / name
    path.write_text(
        "/**:\n  ros__parameters:\n    n_uav: 1\n    control_period: 0.1\n    seed: 7\n"
        "/delay_relay:\n  ros__parameters:\n" + relay_body)
    return path


def _start_relay(processes, ros_domain, tmp_path: Path, params: Path):
    log = tmp_path / "relay.log"
    cmd = ros2_run_command("netuav_netem", "delay_relay", ["--ros-args", "--params-file", str(params)])
    return processes.start(cmd, env=ros_env(ros_domain), log=log), log



def _relay_with_harness(tmp_path: Path, processes, ros_domain, rclpy_context, relay_body: str):
    """The relay on a scenario with ``relay_body`` and a harness connected to it: (process, log, harness)."""
    proc, log = _start_relay(processes, ros_domain, tmp_path, _scenario(tmp_path, relay_body))
    harness = _Harness(rclpy_context)
    if not harness.wait_connected(proc):
        harness.close()
        pytest.fail(f"relay not connected (exit {proc.poll()}):\n{log.read_text()}")
    return proc, log, harness


def _ns(t) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


class _Harness:
    """Test-side node: publishes on the relay's inputs, records its outputs."""

    def __init__(self, context):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from netuav_msgs.msg import ControlSequence, DelayRecord, UavState

        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DATA_QOS_DEPTH,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        rec_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE)
        self.node = rclpy.create_node("relay_test", context=context)
        self.clock = self.node.get_clock()
        self.control_pub = self.node.create_publisher(ControlSequence, "/ground/uav1/control", qos)
        self.state_pub = self.node.create_publisher(UavState, "/uav1/state", qos)
        self.control_out: list[tuple[float, bytes]] = []
        self.state_out: list[tuple[float, bytes]] = []
        self.records: list = []
        self.subs = [
            self.node.create_subscription(ControlSequence, "/uav1/control",
                                          lambda b: self.control_out.append((self.now(), b)), qos, raw=True),
            self.node.create_subscription(UavState, "/ground/uav1/state",
                                          lambda b: self.state_out.append((self.now(), b)), qos, raw=True),
            self.node.create_subscription(DelayRecord, "/netem/records", self.records.append, rec_qos),
        ]
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def now(self) -> float:
        return self.clock.now().nanoseconds * 1e-9

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def wait_connected(self, proc, timeout: float = 60.0) -> bool:
        def ready() -> bool:
            self.executor.spin_once(timeout_sec=0.05)
            return (self.control_pub.get_subscription_count() >= 1 and self.state_pub.get_subscription_count() >= 1
                    and all(s.get_publisher_count() >= 1 for s in self.subs)) or proc.poll() is not None
        if not wait_until(ready, timeout, interval=0.0) or proc.poll() is not None:
            return False
        self.spin_for(1.0)  # let both sides finish matching
        return True

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def _control(harness: _Harness, seq: int):
    from netuav_msgs.msg import ControlSequence

    msg = ControlSequence()
    msg.header.stamp = harness.clock.now().to_msg()
    msg.header.frame_id = "world"
    msg.uav_id = 1
    msg.seq = seq
    msg.control_period = 0.1
    msg.inputs_x = [0.01 * seq, -0.5, 1.0]
    msg.inputs_y = [0.25, 0.5, -1.0]
    msg.reference_x = [2.0] * 4
    msg.reference_y = [-2.0] * 4
    return msg


def _state(harness: _Harness, seq: int):
    from netuav_msgs.msg import UavState

    msg = UavState()
    msg.header.stamp = harness.clock.now().to_msg()
    msg.header.frame_id = "world"
    msg.uav_id = 1
    msg.seq = seq
    msg.position.x, msg.position.y, msg.position.z = 0.1 * seq, -0.2, 1.0
    msg.applied_input = [0.5, -0.25]
    msg.buffer_index = 3
    msg.uplink_delay = 0.7
    msg.failsafe = seq % 2 == 0
    return msg


def _send(harness: _Harness, count: int, rate_hz: float, control: bool = True, state: bool = True):
    from rclpy.serialization import serialize_message

    sent_control: dict[int, bytes] = {}
    sent_state: dict[int, bytes] = {}
    period = 1.0 / rate_hz
    next_t = time.monotonic()
    for k in range(count):
        if control:
            msg = _control(harness, k)
            sent_control[k] = serialize_message(msg)
            harness.control_pub.publish(msg)
        if state:
            msg = _state(harness, k)
            sent_state[k] = serialize_message(msg)
            harness.state_pub.publish(msg)
        next_t += period
        harness.spin_for(max(0.0, next_t - time.monotonic()))
    return sent_control, sent_state


def _spin_until_records(harness: _Harness, n: int, timeout: float) -> bool:
    """Spin the harness until it holds ``n`` relay records (False after ``timeout`` s)."""
    return wait_until(lambda: (harness.spin_for(0.05) or True) and len(harness.records) >= n, timeout)


def _realized(received: list[tuple[float, bytes]], msg_type) -> dict[int, tuple[float, bytes]]:
    """seq -> (receive time - header stamp, bytes)."""
    from rclpy.serialization import deserialize_message

    out = {}
    for t, data in received:
        msg = deserialize_message(data, msg_type)
        out[msg.seq] = (t - stamp_seconds(msg.header.stamp), data)
    return out


def test_relay_delays_and_records(tmp_path, ros_domain, processes, rclpy_context):
    from rclpy.serialization import deserialize_message

    from netuav_msgs.msg import ControlSequence, DelayRecord, UavState

    proc, log, harness = _relay_with_harness(tmp_path, processes, ros_domain, rclpy_context, (
        "    uplink:\n      delay: {type: constant, value: 0.3}\n"
        "    downlink:\n      delay: {type: gaussian, mean: 0.5, variance: 0.01}\n"))
    try:
        n = 60
        sent_control, sent_state = _send(harness, n, rate_hz=20.0)
        assert wait_until(lambda: (harness.spin_for(0.05) or True) and len(harness.control_out) >= n
                          and len(harness.state_out) >= n and len(harness.records) >= 2 * n, 30.0), \
            f"got {len(harness.control_out)} control, {len(harness.state_out)} state, {len(harness.records)} records"
        harness.spin_for(0.3)  # nothing extra may arrive
    finally:
        harness.close()
    assert proc.poll() is None, log.read_text()
    assert processes.stop(proc, signal.SIGTERM) == 0, log.read_text()
    assert "stopping: 120 released, 0 dropped" in log.read_text()

    control = _realized(harness.control_out, ControlSequence)
    state = _realized(harness.state_out, UavState)
    assert sorted(control) == list(range(n)) and len(harness.control_out) == n
    assert sorted(state) == list(range(n)) and len(harness.state_out) == n
    # The packets arrive unchanged. (Byte equality with our own serialize_message() cannot be
    # asked for: the wire form has uninitialised alignment padding and a padded tail.)
    for received, sent, msg_type in ((control, sent_control, ControlSequence), (state, sent_state, UavState)):
        for k in range(n):
            assert deserialize_message(received[k][1], msg_type) == deserialize_message(sent[k], msg_type), k

    up = [control[k][0] for k in range(n)]
    assert min(up) >= 0.3 - 0.005  # never released early (5 ms covers the clock read order)

    # One record per packet, consistent with itself.
    records = harness.records
    assert len(records) == 2 * n
    up_rec = [r for r in records if r.direction == DelayRecord.DIRECTION_UPLINK]
    down_rec = [r for r in records if r.direction == DelayRecord.DIRECTION_DOWNLINK]
    assert sorted(r.seq for r in up_rec) == list(range(n))
    assert sorted(r.seq for r in down_rec) == list(range(n))
    assert {(r.topic, r.output_topic, r.uav_id) for r in up_rec} == {("/ground/uav1/control", "/uav1/control", 1)}
    assert {(r.topic, r.output_topic, r.uav_id) for r in down_rec} == {("/uav1/state", "/ground/uav1/state", 1)}
    lateness = []
    for r in records:
        assert not r.dropped and r.reason == ""
        assert (_ns(r.scheduled_release) - _ns(r.sent)) * 1e-9 == pytest.approx(r.sampled_delay, abs=1e-9)
        lateness.append((_ns(r.actual_release) - _ns(r.scheduled_release)) * 1e-9)
    assert all(r.sampled_delay == pytest.approx(0.3) for r in up_rec)
    assert {r.size for r in up_rec} == {len(b) for _, b in control.values()}
    assert {r.size for r in down_rec} == {len(b) for _, b in state.values()}
    assert min(lateness) >= 0.0  # never released before its schedule
    # The downlink's delays are drawn from N(0.5, 0.01): the relay's own samples (the records), so
    # the check is the delay model's, not the machine's timing (scripts/bench.sh measures that:
    # relay.added_latency_ms.p50/.p99, relay.subscriber_latency_ms.p50/.p99).
    by_seq = {r.seq: r.sampled_delay for r in down_rec}
    mean, std = 0.5, 0.1
    assert abs(statistics.fmean(by_seq.values()) - mean) < 5 * std / math.sqrt(n), by_seq
    assert 0.03 < statistics.stdev(by_seq.values()) < 0.2
    # Each state reached the subscriber no earlier than its sampled delay.
    assert all(state[k][0] >= by_seq[k] - 0.005 for k in range(n)), [state[k][0] - by_seq[k] for k in range(n)]


def test_relay_loss_is_recorded(tmp_path, ros_domain, processes, rclpy_context):
    from netuav_msgs.msg import ControlSequence, DelayRecord

    proc, log, harness = _relay_with_harness(tmp_path, processes, ros_domain, rclpy_context, (
        "    uplink:\n      delay: {type: constant, value: 0.05}\n      loss: {type: bernoulli, p: 0.5}\n"
        "    downlink:\n      delay: {type: constant, value: 0.0}\n"))
    n = 80
    try:
        _send(harness, n, rate_hz=20.0, state=False)
        assert _spin_until_records(harness, n, 30.0), f"{len(harness.records)} records"
        harness.spin_for(0.3)
    finally:
        harness.close()
    records = [r for r in harness.records if r.direction == DelayRecord.DIRECTION_UPLINK]
    assert len(records) == n
    dropped = [r for r in records if r.dropped]
    assert all(r.reason == "loss" for r in dropped)
    assert all(r.actual_release.sec == 0 and r.actual_release.nanosec == 0 for r in dropped)
    # Binomial(80, 0.5): std 4.5; +-5 std.
    assert 17 <= len(dropped) <= 63, len(dropped)
    delivered = {r.seq for r in records if not r.dropped}
    received = set(_realized(harness.control_out, ControlSequence))
    assert received == delivered


def test_held_packets_recorded_at_stop(tmp_path, ros_domain, processes,
                                       rclpy_context):
    """SIGTERM while every uplink packet is still held: none released, each one recorded with reason shutdown.

    The relay stops its release thread and publishes the records before its
    node and context go, so it exits 0 with no error in its log.
    """
    from netuav_msgs.msg import DelayRecord

    proc, log, harness = _relay_with_harness(tmp_path, processes, ros_domain, rclpy_context, (
        "    uplink:\n      delay: {type: constant, value: 30.0}\n"
        "    downlink:\n      delay: {type: constant, value: 0.0}\n"))
    n = 20
    try:
        _send(harness, n, rate_hz=40.0)
        assert _spin_until_records(harness, n, 30.0), f"{len(harness.records)} records"
        assert processes.stop(proc, signal.SIGTERM) == 0, log.read_text()
        assert _spin_until_records(harness, 2 * n, 10.0), \
            f"{len(harness.records)} records after the stop:\n{log.read_text()}"
        harness.spin_for(0.2)
    finally:
        harness.close()
    text = log.read_text()
    assert f"stopping: {n} released, 0 dropped, {n} held at shutdown, recorded as discarded" in text, text
    assert not [line for line in text.splitlines() if "Traceback" in line or "ERROR" in line or "invalid" in line]
    assert harness.control_out == []
    up = [r for r in harness.records if r.direction == DelayRecord.DIRECTION_UPLINK]
    assert sorted(r.seq for r in up) == list(range(n))
    assert all(r.dropped and r.reason == "shutdown" and r.sampled_delay == 30.0 for r in up)
    assert all(r.actual_release.sec == 0 and r.actual_release.nanosec == 0 for r in up)
    assert len(harness.records) == 2 * n and len(harness.state_out) == n


def test_relay_rejects_bad_configuration(tmp_path, ros_domain, processes):
    params = _scenario(tmp_path, (
        "    uplink:\n      delay: {type: constant, value: 0.3}\n"
        "    downlink:\n      delay: {type: gaussian, mean: 0.5, std: -0.1}\n"))
    proc, log = _start_relay(processes, ros_domain, tmp_path, params)
    assert wait_until(lambda: proc.poll() is not None, 60.0), "relay did not exit on a bad configuration"
    text = log.read_text()
    assert proc.returncode == 2, text
    lines = [line for line in text.splitlines() if "invalid configuration" in line]
    assert len(lines) == 1 and "std" in lines[0] and "downlink" in lines[0], text


def test_relay_ns3_link_delays_by_position_and_reports_lateness(tmp_path, ros_domain, processes, rclpy_context):
    """ns3 links: the channel delays packets by milliseconds near the ground station and loses them far away.

    The UAV's position comes from its ground-truth topic; the relay's diagnostics count deliveries and late ones.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from netuav_msgs.msg import ControlSequence, DelayRecord, UavState

    params = _scenario(tmp_path, (
        "    uplink:\n      delay: {type: ns3}\n    downlink:\n      delay: {type: ns3}\n"
        "    ns3:\n      propagation: range\n      max_range: 50.0\n      fading: none\n      lost_after: 0.3\n"))
    proc, log = _start_relay(processes, ros_domain, tmp_path, params)
    harness = _Harness(rclpy_context)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    truth = harness.node.create_publisher(UavState, "/uav1/ground_truth", qos)
    diagnostics: list = []
    harness.node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, qos)

    def fly_to(x: float) -> None:
        msg = UavState()
        msg.uav_id, msg.position.x, msg.position.z = 1, x, 1.0
        truth.publish(msg)
        harness.spin_for(0.3)

    try:
        assert harness.wait_connected(proc, timeout=120.0), \
            f"relay not connected (exit {proc.poll()}):\n{log.read_text()}"
        fly_to(10.0)
        n = 40
        _send(harness, n, rate_hz=20.0)
        assert wait_until(lambda: (harness.spin_for(0.05) or True) and len(harness.control_out) >= n
                          and len(harness.state_out) >= n, 20.0), \
            f"got {len(harness.control_out)} control, {len(harness.state_out)} state:\n{log.read_text()}"
        near_records = len(harness.records)
        fly_to(80.0)  # out of range: every packet is lost
        _send(harness, 10, rate_hz=20.0)
        assert wait_until(lambda: (harness.spin_for(0.05) or True) and len(harness.records) >= near_records + 20
                          and diagnostics, 20.0), f"{len(harness.records)} records:\n{log.read_text()}"
        harness.spin_for(1.2)
    finally:
        harness.close()
    assert processes.stop(proc, signal.SIGTERM) == 0, log.read_text()
    assert len(harness.control_out) == n and len(harness.state_out) == n
    delays = [_realized(harness.control_out, ControlSequence)[k][0] for k in range(n)] + \
        [_realized(harness.state_out, UavState)[k][0] for k in range(n)]
    records = harness.records
    delivered = [r for r in records if not r.dropped]
    lost = [r for r in records if r.dropped]
    # 802.11g at 10 m: about a millisecond of air time per packet, more when packets that the loaded
    # sender bunched contend for the channel (all 2 n at once at most); how long they take through DDS
    # is the bench's (ns3.relay_late_fraction.n10).
    sampled_ms = [r.sampled_delay * 1e3 for r in delivered]
    print(f"ns-3 sampled delays {min(sampled_ms):.2f}..{max(sampled_ms):.2f} ms; "
          f"realized median {statistics.median(delays) * 1e3:.1f} ms")
    assert len(delivered) == 2 * n and all(0.0 < r.sampled_delay < 2 * n * 0.002 for r in delivered)
    assert len(lost) == 20 and {r.reason for r in lost} == {"ns3_loss"}
    assert {r.direction for r in lost} == {DelayRecord.DIRECTION_UPLINK, DelayRecord.DIRECTION_DOWNLINK}
    values = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
    assert int(values["ns3.sent"]) == 2 * n + 20 and int(values["ns3.lost"]) == 20
    assert int(values["ns3.delivered"]) == 2 * n and 0 <= int(values["ns3.late"]) <= 2 * n
    assert int(values["dropped"]) == 20 and int(values["released"]) == 2 * n
    links = {s.name.rsplit(": ", 1)[-1]: {kv.key: kv.value for kv in s.values} for s in diagnostics[-1].status[1:]}
    assert set(links) == {"uav1 uplink", "uav1 downlink"}
    assert sum(int(v["released"]) for v in links.values()) == 2 * n
    assert "ns-3: 100 sent, 80 delivered" in log.read_text()
