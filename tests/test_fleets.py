"""Two whole graphs under /fleet_a and /fleet_b on one ROS domain, driven as a ROS 2 user would.

One module-scoped run (relay, one vehicle and the ground station per fleet,
each moved by ``-r __ns:=...`` alone) serves every test here: the fleets do
not cross, the parameters are declared with descriptors, and live changes go
through the real parameter services (``rcl_interfaces`` SetParameters /
DescribeParameters / GetParameters, what ``ros2 param set`` calls).
"""

from __future__ import annotations

import statistics
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from support.domains import claim_domain
from support.params import ParameterServices
from support.processes import REPO, ProcessGroup, node_command, ros2_run_command, ros_env, wait_until

from netuav_sim.graph import graph_description

FLEETS = {"fleet_a": (1.5, -1.5), "fleet_b": (-1.5, 1.5)}  # each fleet's step target
#: tf2_msgs/msg/TFMessage's RIHS01 hash: what rosidl computes from upstream's definitions (ros2/geometry2
#: jazzy, vendored byte for byte in ros2_ws/vendor/tf2_msgs); a changed definition would change it.
TF_MESSAGE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
UPLINK_MEAN = 0.2
NEW_UPLINK_MEAN = 0.6


def _scenario(tmp: Path, target: tuple[float, float]) -> Path:
    doc = yaml.safe_load((REPO / "netuav_sim" / "config" / "step.yaml").read_text())
    doc["/**"]["ros__parameters"]["n_uav"] = 1
    ground = doc["/**/ground_station"]["ros__parameters"]
    ground["compensation"] = "linear"
    ground["reference"] = {"type": "step", "target": list(target)}
    doc["/**/delay_relay"] = {"ros__parameters": {
        "uplink": {"delay": {"type": "gaussian", "mean": UPLINK_MEAN, "std": 0.01}},
        "downlink": {"delay": {"type": "constant", "value": 0.05}}}}
    path = tmp / "scenario.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


class _Client:
    """An rclpy node of the test: topic probes and parameter service calls."""

    def __init__(self, domain: int) -> None:
        import rclpy
        from rclpy.context import Context

        self.rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("fleet_probe", context=self.context)
        from rclpy.executors import SingleThreadedExecutor

        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.params = ParameterServices(self.node, self.executor)
        self.msgs: dict[str, list] = {}

    def listen(self, topic: str, msg_type: type) -> list:
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        got: list = []
        self.node.create_subscription(msg_type, topic, lambda m: got.append((time.time(), m)),
                                      QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
        self.msgs[topic] = got
        return got

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def spin_until(self, predicate, timeout: float) -> bool:
        return wait_until(lambda: (self.spin(0.05) or True) and predicate(), timeout, interval=0.0)

    def set_parameter(self, node: str, name: str, value):
        return self.params.set(node, name, value)

    def get_parameter(self, node: str, name: str):
        return self.params.get(node, name)

    def describe(self, node: str, names: list[str]):
        return self.params.describe(node, names)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


@pytest.fixture(scope="module")
def fleets(tmp_path_factory: pytest.TempPathFactory):
    """Both fleets running, and a client on their domain; everything stopped afterwards."""
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from tf2_msgs.msg import TFMessage

    from netuav_msgs.msg import DelayRecord, UavState

    with claim_domain() as domain, ProcessGroup() as group:
        env = ros_env(domain)
        logs: dict[str, Path] = {}
        procs = {}
        for fleet, target in FLEETS.items():
            tmp = tmp_path_factory.mktemp(fleet)
            # The description run_graph.sh and the launch file start, moved to the fleet's namespace
            # (the recorder left out here: tests/test_graph.py records a whole run).
            for node in graph_description(_scenario(tmp, target), tmp, n_uav=1, namespace=f"/{fleet}"):
                if node.executable == "recorder":
                    continue
                key = f"{fleet}/{node.executable}"
                logs[key] = tmp / f"{node.name}.log"
                procs[key] = group.start(node_command(node), env, log=logs[key])
        client = _Client(domain)
        try:
            truth = {f: client.listen(f"/{f}/uav1/ground_truth", UavState) for f in FLEETS}
            records = {f: client.listen(f"/{f}/netem/records", DelayRecord) for f in FLEETS}
            diagnostics = client.listen("/diagnostics", DiagnosticArray)
            odom = client.listen("/fleet_a/uav1/odom", Odometry)
            tf = client.listen("/tf", TFMessage)

            def all_logs() -> str:
                return "\n".join(f"--- {k} (exit {procs[k].poll()}):\n{v.read_text()}" for k, v in logs.items())

            def started() -> bool:
                assert all(p.poll() is None for p in procs.values()), all_logs()
                return all(len(r) >= 20 for r in records.values())

            assert client.spin_until(started, 90.0), all_logs()
            yield {"client": client, "truth": truth, "records": records, "diagnostics": diagnostics,
                   "odom": odom, "tf": tf,
                   "logs": all_logs, "procs": procs, "group": group}
        finally:
            client.close()


def test_two_fleets_do_not_cross(fleets):
    """Each fleet's vehicle moves toward its own ground station's target; no topic leaves its namespace."""
    client = fleets["client"]
    truth = fleets["truth"]

    def moved() -> bool:
        ok = True
        for fleet, (tx, ty) in FLEETS.items():
            if not truth[fleet]:
                return False
            p = truth[fleet][-1][1].position
            ok = ok and p.x * tx > 0.25 * tx * tx and p.y * ty > 0.25 * ty * ty
        return ok

    assert client.spin_until(moved, 60.0), (
        {f: (t[-1][1].position.x, t[-1][1].position.y) if t else None for f, t in truth.items()}, fleets["logs"]())
    names = [name for name, _types in client.node.get_topic_names_and_types()]
    shared = {"/rosout", "/parameter_events", "/diagnostics", "/tf"}
    stray = [n for n in names if n not in shared and not n.startswith(("/fleet_a/", "/fleet_b/"))]
    assert not stray, names
    for fleet in FLEETS:
        # One publisher per data topic: the fleet's own node, never the other fleet's.
        for topic in (f"/{fleet}/uav1/control", f"/{fleet}/ground/uav1/control", f"/{fleet}/uav1/state",
                      f"/{fleet}/ground/uav1/state"):
            assert client.node.count_publishers(topic) == 1, topic
        records = fleets["records"][fleet]
        assert {r.topic for _t, r in records} == {f"/{fleet}/ground/uav1/control", f"/{fleet}/uav1/state"}
    for fleet, proc in fleets["procs"].items():
        assert proc.poll() is None, f"{fleet} exited:\n{fleets['logs']()}"


def test_parameter_descriptors(fleets):
    """DescribeParameters answers for every node: a description, ranges where bounded, read-only if structural."""
    from rcl_interfaces.msg import ParameterType

    client = fleets["client"]
    q, horizon, n_uav = client.describe("/fleet_a/ground_station", ["mpc.q_weight", "mpc.horizon", "n_uav"])
    assert q.description and not q.read_only and q.type == ParameterType.PARAMETER_DOUBLE
    assert q.floating_point_range[0].from_value == 0.0
    assert horizon.read_only and horizon.integer_range[0].from_value == 1
    assert n_uav.read_only
    gain, uav_id = client.describe("/fleet_a/uav1/vehicle", ["planning_gain", "uav_id"])
    assert not gain.read_only and gain.floating_point_range and uav_id.read_only
    mean, seed = client.describe("/fleet_a/delay_relay", ["uplink.delay.mean", "seed"])
    assert mean.description and not mean.read_only and seed.read_only


def test_live_parameter_changes_are_validated_and_applied(fleets):
    """An out-of-range, read-only or undeclared value is refused with a reason, changing nothing; a valid one sticks."""
    client = fleets["client"]
    ground = "/fleet_a/ground_station"
    refused = client.set_parameter(ground, "mpc.q_weight", -1.0)
    assert not refused.successful and "mpc.q_weight" in refused.reason
    assert client.get_parameter(ground, "mpc.q_weight") == 2.0
    for name, value in (("mpc.horizon", 5), ("no_such_parameter", 1.0), ("stale_timeout", 0.0)):
        result = client.set_parameter(ground, name, value)
        assert not result.successful and result.reason, name
    assert client.set_parameter(ground, "mpc.q_weight", 4.0).successful
    assert client.get_parameter(ground, "mpc.q_weight") == 4.0
    assert client.get_parameter("/fleet_b/ground_station", "mpc.q_weight") == 2.0
    vehicle = "/fleet_b/uav1/vehicle"
    assert not client.set_parameter(vehicle, "uav_id", 2).successful
    assert not client.set_parameter(vehicle, "planning_gain", -0.1).successful
    assert client.set_parameter(vehicle, "planning_gain", 0.06).successful
    client.spin(1.0)
    for fleet, proc in fleets["procs"].items():
        assert proc.poll() is None, f"{fleet} exited:\n{fleets['logs']()}"


def test_live_compensation_switch(fleets):
    """Switching fleet_b's ground station to ``oracle`` live: its estimates become the UAV's ground truth."""
    from netuav_msgs.msg import GroundDiagnostics

    client = fleets["client"]
    ground = "/fleet_b/ground_station"
    refused = client.set_parameter(ground, "compensation", "no_such_method")
    assert not refused.successful and "compensation must be one of" in refused.reason
    assert client.get_parameter(ground, "compensation") == "linear"
    diagnostics = client.listen("/fleet_b/ground/diagnostics", GroundDiagnostics)
    assert client.set_parameter(ground, "compensation", "oracle").successful
    truth = fleets["truth"]["fleet_b"]

    def oracle_estimates() -> list:
        return [d for _t, d in diagnostics if d.compensation_mode == "oracle"]

    assert client.spin_until(lambda: len(oracle_estimates()) >= 10, 20.0), fleets["logs"]()
    seen = {(t.reference.x, t.reference.y) for _t, t in truth}
    # The oracle's estimate is a ground-truth planner state (planner_state: reference, the UAV's
    # trajectory reference) the station received (the same float64 values).
    assert all((d.estimate_x[0], d.estimate_y[0]) in seen for d in oracle_estimates()[2:])
    assert client.set_parameter(ground, "compensation", "linear").successful
    assert fleets["procs"]["fleet_b/ground_station"].poll() is None, fleets["logs"]()


def test_live_uplink_delay_change_shows_in_the_realized_delays(fleets):
    """Raising fleet_a's ``uplink.delay.mean`` raises its realized uplink delays from the next packet, not fleet_b's."""
    from netuav_msgs.msg import DelayRecord

    client = fleets["client"]
    records = fleets["records"]
    relay = "/fleet_a/delay_relay"
    refused = client.set_parameter(relay, "uplink.delay.std", -1.0)  # an invalid model: refused, with its reason
    assert not refused.successful and "std" in refused.reason, refused.reason
    changed_at = time.time()
    assert client.set_parameter(relay, "uplink.delay.mean", NEW_UPLINK_MEAN).successful
    assert client.get_parameter(relay, "uplink.delay.mean") == NEW_UPLINK_MEAN

    def realized(fleet: str, after: bool) -> list[float]:
        out = []
        for _t, r in records[fleet]:
            sent = r.sent.sec + r.sent.nanosec * 1e-9
            if r.direction != DelayRecord.DIRECTION_UPLINK or r.dropped or (sent > changed_at) != after:
                continue
            out.append(r.actual_release.sec + r.actual_release.nanosec * 1e-9 - sent)
        return out

    assert client.spin_until(lambda: len(realized("fleet_a", True)) >= 20, 30.0), fleets["logs"]()
    before, after = realized("fleet_a", False), realized("fleet_a", True)
    assert abs(statistics.median(before) - UPLINK_MEAN) < 0.05, before[-20:]
    assert abs(statistics.median(after) - NEW_UPLINK_MEAN) < 0.05, after
    other = realized("fleet_b", True)
    assert other and abs(statistics.median(other) - UPLINK_MEAN) < 0.05, other


def test_every_node_reports_on_diagnostics_with_a_hardware_id(fleets):
    """/diagnostics carries each fleet's vehicle and relay statuses, named by node, hardware_id per UAV."""
    from diagnostic_msgs.msg import DiagnosticStatus

    client = fleets["client"]
    diagnostics = fleets["diagnostics"]
    wanted = {f"{f}/{n}" for f in FLEETS for n in ("uav1/vehicle", "delay_relay", "ground_station")}

    def names() -> set[str]:
        return {s.name for _t, a in diagnostics for s in a.status}

    client.spin_until(lambda: wanted <= names(), 10.0)
    assert wanted <= names(), sorted(names())
    statuses = [s for _t, a in diagnostics for s in a.status]
    vehicle = [s for s in statuses if s.name == "fleet_a/uav1/vehicle"]
    assert vehicle[-1].hardware_id == "uav1" and vehicle[-1].level in (DiagnosticStatus.OK, DiagnosticStatus.WARN)
    links = [s for s in statuses if s.name == "fleet_a/delay_relay: uav1 uplink"]
    assert links and links[-1].hardware_id == "uav1" and int(dict(
        (kv.key, kv.value) for kv in links[-1].values)["released"]) > 0


def test_an_unknown_parameter_at_start_up_is_one_line_and_exit_2(tmp_path):
    """A misspelled name in the parameters is refused before anything runs."""
    with claim_domain() as domain:
        proc = subprocess.run(ros2_run_command("netuav_vehicle", "vehicle", [
            "--ros-args", "-r", "__ns:=/uav1", "-p", "uav_id:=1", "-p", "planing_gain:=0.1"]),
            env=ros_env(domain), capture_output=True, text=True, timeout=60)
    lines = [line for line in proc.stderr.splitlines() if "pybullet build time" not in line and line.strip()]
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and "planing_gain" in lines[0], lines


def test_odometry_and_tf_frames(fleets):
    """nav_msgs/Odometry world -> <ns>/base_link matching the ground truth, twist in the body frame; the same on /tf."""
    import math

    client = fleets["client"]
    odom, tf, truth = fleets["odom"], fleets["tf"], fleets["truth"]["fleet_a"]
    assert client.spin_until(lambda: len(odom) >= 20 and len(tf) >= 40, 10.0), fleets["logs"]()
    truth_at = {(m.header.stamp.sec, m.header.stamp.nanosec): m for _t, m in truth}
    matched = 0
    for _t, o in odom[-20:]:
        assert o.header.frame_id == "world" and o.child_frame_id == "fleet_a/uav1/base_link"
        m = truth_at.get((o.header.stamp.sec, o.header.stamp.nanosec))
        if m is None:
            continue
        matched += 1
        p = o.pose.pose.position
        assert (p.x, p.y, p.z) == (m.position.x, m.position.y, m.position.z)
        q = o.pose.pose.orientation
        assert math.isclose(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2, 1.0, rel_tol=1e-9)
        v, w = o.twist.twist.linear, m.velocity  # a rotation keeps the speed
        assert math.isclose(math.hypot(v.x, v.y, v.z), math.hypot(w.x, w.y, w.z), rel_tol=1e-6, abs_tol=1e-9)
    assert matched >= 10
    children = {(t.header.frame_id, t.child_frame_id) for _t, m in tf for t in m.transforms}
    assert {("world", "fleet_a/uav1/base_link"), ("world", "fleet_b/uav1/base_link")} <= children, children
    infos = client.node.get_publishers_info_by_topic("/tf")
    assert len(infos) == 2 and {str(i.topic_type_hash) for i in infos} == {TF_MESSAGE_HASH}
