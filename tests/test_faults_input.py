"""Bad input at every node, published from separate processes.

NaN/inf fields, unknown uav_id, wrong length or control period, stamps in the
future or far in the past, duplicated and reordered packets, out-of-range
values: each is dropped with a rate-limited warning and counted; the node
stays alive and its outputs stay finite.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

from support.processes import ros2_run_command, ros_env, wait_until

PUBLISHER = Path(__file__).parent / "support" / "publisher.py"
STEP = Path(__file__).resolve().parents[1] / "netuav_sim" / "config" / "step.yaml"
NAN, INF = math.nan, math.inf
COUNT = 5
# Ten publishers at once can overrun a busy node's reader queue (reliable,
# KEEP_LAST 10): allow a couple of messages that never reached the callback.
SLACK = 3


class _Probe:
    """A node of this process that collects messages of some topics."""

    def __init__(self, context, topics: dict[str, type]):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.node = rclpy.create_node("faults_probe", context=context)
        self.msgs: dict[str, list] = {t: [] for t in topics}
        for topic, msg_type in topics.items():
            self.node.create_subscription(msg_type, topic, self.msgs[topic].append, 50)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def spin_until(self, predicate, timeout: float) -> bool:
        return wait_until(lambda: (self.executor.spin_once(timeout_sec=0.02) or True) and predicate(), timeout,
                          interval=0.0)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def _publish_all(processes, domain: int, topic: str, type_name: str, variants: list[dict],
                 rate: float = 10.0, count: int = COUNT, timeout: float = 90.0) -> None:
    """One publisher process per variant, in parallel; wait until all delivered."""
    procs = [processes.start([sys.executable, str(PUBLISHER), topic, type_name, json.dumps(fields), str(rate),
                              str(count), "--wait-subscriber=30"], env=ros_env(domain))
             for fields in variants]
    deadline = time.monotonic() + timeout
    for proc in procs:
        proc.wait(max(1.0, deadline - time.monotonic()))
        assert proc.returncode == 0, f"publisher exited with {proc.returncode}"


def _diag_values(array) -> dict[str, str]:
    return {kv.key: kv.value for kv in array.status[0].values}


# ----------------------------------------------------------------- vehicle
def _vehicle_params(tmp_path: Path) -> Path:
    path = tmp_path / "vehicle.yaml"
    path.write_text(
        "/**:\n  ros__parameters:\n    n_uav: 1\n    control_period: 0.1\n    planning_gain: 0.05\n    seed: 1\n"
        "/**/vehicle:\n  ros__parameters:\n    profiles: [crazyflie_agile]\n    initial_positions: [0.5, -0.5]\n"
        "    altitude: 1.0\n    expected_length: 20\n")
    return path


def test_vehicle_drops_and_counts_bad_sequences(tmp_path, ros_domain, processes, rclpy_context):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from netuav_msgs.msg import UavState

    log = tmp_path / "vehicle.log"
    proc = processes.start(ros2_run_command("netuav_vehicle", "vehicle", [
        "--ros-args", "-r", "__ns:=/uav1", "-p", "uav_id:=1", "--params-file", str(_vehicle_params(tmp_path))]),
        env=ros_env(ros_domain), log=log)
    probe = _Probe(rclpy_context, {"/uav1/state": UavState, "/diagnostics": DiagnosticArray})
    states, diags = probe.msgs["/uav1/state"], probe.msgs["/diagnostics"]
    try:
        assert probe.spin_until(lambda: len(states) >= 10 and diags, 30.0), log.read_text()
        start = states[-1].position
        now = int(time.time())
        good = {"header.stamp": "$now", "uav_id": 1, "control_period": 0.1,
                "inputs_x": [1.0] * 20, "inputs_y": [0.0] * 20}
        bad = {
            "non_finite": [{**good, "inputs_x": [NAN] * 20}, {**good, "inputs_y": [INF] * 20},
                           {**good, "reference_x": [NAN]}],
            "wrong_uav_id": [{**good, "uav_id": 7}],
            "wrong_length": [{**good, "inputs_x": [1.0] * 5, "inputs_y": [0.0] * 5}],
            "length_mismatch": [{**good, "inputs_y": [0.0] * 5}],
            "wrong_control_period": [{**good, "control_period": 0.2}],
            "out_of_range": [{**good, "inputs_x": [1.5] * 20}],
            "future_stamp": [{**{k: v for k, v in good.items() if k != "header.stamp"},
                              "header.stamp.sec": now + 1000}],
            "stale_stamp": [{**{k: v for k, v in good.items() if k != "header.stamp"},
                             "header.stamp.sec": 1000}],
        }
        _publish_all(processes, ros_domain, "/uav1/control", "netuav_msgs/msg/ControlSequence",
                     [v for variants in bad.values() for v in variants])
        n0 = len(states)
        probe.spin_for(2.5)
        assert proc.poll() is None, log.read_text()
        after = states[n0:]
        assert len(after) >= 15
        # Nothing was applied: failsafe, no input, no motion, finite state.
        assert all(s.failsafe and tuple(s.applied_input) == (0.0, 0.0) for s in after)
        for s in states:
            assert all(math.isfinite(v) for v in (s.position.x, s.position.y, s.position.z, s.velocity.x,
                                                  s.velocity.y, s.velocity.z, s.attitude.x, s.attitude.y))
        end = states[-1].position
        assert abs(end.x - start.x) < 0.02 and abs(end.y - start.y) < 0.02
        values = _diag_values(diags[-1])
        for reason, variants in bad.items():
            expected = COUNT * len(variants)
            assert expected - SLACK <= int(values[f"rejected.{reason}"]) <= expected, (reason, str(values))
        assert int(values["rejected_total"]) == sum(int(values[f"rejected.{r}"]) for r in bad)
        assert int(values["sequences_accepted"]) == 0 and values["failsafe"] == "1"
        assert diags[-1].status[0].level == DiagnosticStatus.WARN  # while in failsafe

        # Duplicates and reordered packets: zero plans (u = 0) so nothing moves.
        stamp_now = int(time.time())
        hold = {"uav_id": 1, "control_period": 0.1, "inputs_x": [0.0] * 20, "inputs_y": [0.0] * 20}
        _publish_all(processes, ros_domain, "/uav1/control", "netuav_msgs/msg/ControlSequence",
                     [{**hold, "header.stamp.sec": stamp_now}])
        _publish_all(processes, ros_domain, "/uav1/control", "netuav_msgs/msg/ControlSequence",
                     [{**hold, "header.stamp.sec": stamp_now - 5}], count=3)
        # Diagnostics queued while the publishers ran are older: wait for the counts.
        probe.spin_until(lambda: _diag_values(diags[-1])["rejected.reordered"] == "3", 10.0)
        probe.spin_for(1.2)
        values = _diag_values(diags[-1])
        assert values["sequences_accepted"] == "1", {k: v for k, v in values.items() if v != "0"}
        assert values["rejected.duplicate"] == str(COUNT - 1), {k: v for k, v in values.items() if v != "0"}
        assert values["rejected.reordered"] == "3", {k: v for k, v in values.items() if v != "0"}
        assert proc.poll() is None
    finally:
        probe.close()
    assert processes.stop(proc, signal.SIGINT) == 0, log.read_text()
    text = log.read_text()
    assert "rejected ControlSequence" in text and "stopping:" in text
    # Rate-limited: at most one warning per reason per 5 s (here: one each).
    warnings = [line for line in text.splitlines() if "rejected ControlSequence" in line]
    assert len(warnings) <= len(bad) + 2 + 2, warnings


# ----------------------------------------------------------------- ground station
def test_ground_drops_and_counts_bad_states(tmp_path, ros_domain, processes, rclpy_context):
    from netuav_msgs.msg import ControlSequence, GroundDiagnostics

    params = tmp_path / "ground_override.yaml"
    # UAV 2 reports one fixed stamp again and again (duplicates); a long
    # stale_timeout keeps it in the MPC however long the test takes.
    params.write_text("/ground_station:\n  ros__parameters:\n    compensation: linear\n    stale_timeout: 3600.0\n")
    log = tmp_path / "ground.log"
    proc = processes.start(ros2_run_command("netuav_ground", "ground_station", [
        "--ros-args", "--params-file", str(STEP), "--params-file", str(params)]), env=ros_env(ros_domain), log=log)
    probe = _Probe(rclpy_context, {"/ground/uav1/control": ControlSequence, "/ground/uav2/control": ControlSequence,
                                   "/ground/diagnostics": GroundDiagnostics})
    diags = probe.msgs["/ground/diagnostics"]
    now = int(time.time())
    state = {"header.stamp": "$now", "uav_id": 1, "position.x": 0.0, "position.y": 0.0, "position.z": 1.0}
    try:
        processes.start([sys.executable, str(PUBLISHER), "/ground/uav1/state", "netuav_msgs/msg/UavState",
                         json.dumps(state), "10"], env=ros_env(ros_domain))
        dup = processes.start([sys.executable, str(PUBLISHER), "/ground/uav2/state", "netuav_msgs/msg/UavState",
                               json.dumps({"uav_id": 2, "header.stamp.sec": now, "position.x": 0.5}), "10",
                               "30", "--wait-subscriber=30"], env=ros_env(ros_domain))
        assert probe.spin_until(lambda: len(diags) >= 5, 40.0), log.read_text()
        fixed = {k: v for k, v in state.items() if k != "header.stamp"}
        bad = {
            "non_finite": [{**state, "position.x": NAN}, {**state, "velocity.y": INF},
                           {**state, "position.z": -INF}],
            "wrong_uav_id": [{**state, "uav_id": 7}],
            "out_of_range": [{**state, "position.x": 5000.0}],
            "future_stamp": [{**fixed, "header.stamp.sec": now + 1000}],
            "stale_stamp": [{**fixed, "header.stamp.sec": 1000}],
        }
        reordered = {**fixed, "header.stamp.sec": now - 10}
        _publish_all(processes, ros_domain, "/ground/uav1/state", "netuav_msgs/msg/UavState",
                     [v for variants in bad.values() for v in variants] + [reordered])
        dup.wait(30)
        expected = COUNT * sum(len(v) for v in bad.values()) + 30 - 1  # + UAV 2's duplicates
        probe.spin_until(lambda: diags[-1].rejected_messages >= expected - 2 * SLACK, 15.0)
        probe.spin_for(0.5)
        assert proc.poll() is None, log.read_text()
        last = diags[-1]
        assert expected - 2 * SLACK <= last.rejected_messages <= expected, (last.rejected_messages, expected)
        assert all(last.active) and last.mpc_status in ("solved", "solved inaccurate")
        for d in diags:
            assert all(math.isfinite(v) for v in (*d.estimate_x, *d.estimate_y, *d.observation_age))
        plans = probe.msgs["/ground/uav1/control"] + probe.msgs["/ground/uav2/control"]
        assert len(plans) >= 10
        for plan in plans:
            assert all(math.isfinite(v) and abs(v) <= 1.0 + 1e-6 for v in (*plan.inputs_x, *plan.inputs_y))
            assert all(math.isfinite(v) for v in (*plan.reference_x, *plan.reference_y))
    finally:
        probe.close()
    assert processes.stop(proc, signal.SIGINT) == 0, log.read_text()
    text = log.read_text()
    summary = [line for line in text.splitlines() if "stopping:" in line]
    assert summary, text
    for reason in (*bad, "duplicate", "reordered"):
        assert f"'{reason}'" in summary[0], summary[0]
    assert any(f"'reordered': {COUNT - k}" in summary[0] for k in range(SLACK + 1)), summary[0]
    warnings = [line for line in text.splitlines() if "dropped a state message" in line]
    assert 1 <= len(warnings) <= 2 * (len(bad) + 1), warnings


def test_publisher_supports_nan_json():
    """The test publisher's JSON carries NaN/inf (Python's json accepts them)."""
    out = subprocess.run([sys.executable, "-c", "import json,sys; print(json.loads(sys.argv[1]))",
                          json.dumps({"a": [NAN, INF]})], capture_output=True, text=True, timeout=30)
    assert out.stdout.strip() == "{'a': [nan, inf]}"
