"""Ground station and vehicles on two hosts of the test's own.

Two network namespaces joined by one veth pair stand for two hosts; the
addresses exist only inside them (host A 10.213.0.1/30, host B
10.213.0.2/30), ``lo`` is brought up in each.  Placement:

* host A (ground): the delay relay and the ground station -- the relay is
  the network model of the ground side, so every packet that crosses the
  veth is a real DDS packet between hosts: ``/uav<i>/state`` from B to the
  relay, ``/uav<i>/control`` from the relay to B;
* host B (air): two vehicles and a probe subscriber that prints each
  UavState's ``failsafe`` and each ControlSequence arrival.

Discovery (rmw_fastrtps_cpp, Jazzy): ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``
with ``ROS_STATIC_PEERS=<the other host's address>`` on both sides: nodes on
one host find each other by multicast, and the other host is contacted by
unicast at the static peer (SUBNET alone would also find it over the veth's
multicast; the static peer keeps it working where multicast is filtered).
``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` keeps Fast DDS from taking its
shared-memory shortcut between the two "hosts" (they share /dev/shm), so
cutting the veth really cuts the traffic.

The test cuts the link (``ip link set <veth> down`` inside host A), checks
that both vehicles go to failsafe and that no plan reaches host B, restores
the link and checks recovery: failsafe false again and plans flowing.
Skipped (with the reason) where network namespaces cannot be made.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest
from support.netns import ADDR_A, ADDR_B, host_env, run_in
from support.processes import REPO, ros2_run_command, ros_env, wait_until

STEP = REPO / "netuav_sim" / "config" / "step.yaml"
N_UAV = 2
RATE_WINDOW_S = 4.0  # plans must arrive within this long (how many per second is the bench's)

PROBE = r'''
import json, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from netuav_msgs.msg import ControlSequence, UavState
rclpy.init()
node = rclpy.create_node("netns_probe")
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
def out(**kw):
    kw["t"] = time.time()
    print(json.dumps(kw), flush=True)
n = int(sys.argv[1])
for i in range(1, n + 1):
    node.create_subscription(UavState, f"/uav{i}/state",
                             lambda m: out(kind="state", uav=m.uav_id, failsafe=m.failsafe, seq=m.seq), qos)
    node.create_subscription(ControlSequence, f"/uav{i}/control",
                             lambda m: out(kind="control", uav=m.uav_id, seq=m.seq), qos)
out(kind="ready")
node.create_timer(2.0, lambda: out(kind="graph", control_publishers=node.count_publishers("/uav1/control"),
                                   state_subscribers=node.count_subscribers("/uav1/state")))
try:
    rclpy.spin(node)
except BaseException:
    pass
'''


def _events(log: Path) -> list[dict]:
    from bench.common import read_json_lines

    return read_json_lines(log.read_text(errors="replace"))


def _latest_failsafe(events: list[dict], since: float) -> dict[int, bool]:
    latest: dict[int, bool] = {}
    for e in events:
        if e.get("kind") == "state" and e["t"] >= since:
            latest[e["uav"]] = e["failsafe"]
    return latest


def _controls(events: list[dict], since: float, until: float = float("inf")) -> int:
    return sum(1 for e in events if e.get("kind") == "control" and since <= e["t"] < until)


pytestmark = [pytest.mark.needs_root, pytest.mark.needs_netns]


def test_link_cut_failsafe_and_recovery(tmp_path, ros_domain, processes, two_hosts):
    hosts = two_hosts
    common = ["--ros-args", "--params-file", str(STEP), "-p", f"n_uav:={N_UAV}"]
    # Inside the namespaces: SUBNET + the other host as static peer, UDP only.
    env_a = ros_env(ros_domain, **host_env(ADDR_B))
    env_b = ros_env(ros_domain, **host_env(ADDR_A))
    probe_py = tmp_path / "probe.py"
    probe_py.write_text(PROBE)
    probe_log = tmp_path / "probe.log"
    procs = {}
    for i in range(1, N_UAV + 1):
        procs[f"vehicle_uav{i}"] = processes.start(
            run_in(hosts.b, ros2_run_command("netuav_vehicle", "vehicle",
                                          [*common, "-r", f"__ns:=/uav{i}", "-p", f"uav_id:={i}"])),
            env=env_b, log=tmp_path / f"vehicle_uav{i}.log")
    procs["delay_relay"] = processes.start(run_in(hosts.a, ros2_run_command("netuav_netem", "delay_relay", common)),
                                           env=env_a, log=tmp_path / "delay_relay.log")
    procs["ground_station"] = processes.start(
        run_in(hosts.a, ros2_run_command("netuav_ground", "ground_station",
                                      [*common, "-p", "ground_station:compensation:=linear"])),
        env=env_a, log=tmp_path / "ground_station.log")
    # The probe last: it watches host B once the whole graph is starting.
    procs["probe"] = processes.start(run_in(hosts.b, [sys.executable, str(probe_py), str(N_UAV)]), env=env_b,
                                     log=probe_log)

    def alive() -> None:
        for name, proc in procs.items():
            log = probe_log if name == "probe" else tmp_path / f"{name}.log"
            assert proc.poll() is None, f"{name} exited: {log.read_text()[-2000:]}"

    def all_failsafe(value: bool, since: float) -> bool:
        latest = _latest_failsafe(_events(probe_log), since)
        return len(latest) == N_UAV and all(v is value for v in latest.values())

    # 1. Link up: plans cross from host A to host B, the vehicles follow them.
    t0 = time.time()
    assert wait_until(lambda: all_failsafe(False, t0), 120.0, interval=0.2), \
        f"vehicles never left failsafe over the link: {_events(probe_log)[-5:]}"
    alive()
    time.sleep(2.0)
    t_up = time.time()
    time.sleep(RATE_WINDOW_S)
    assert _controls(_events(probe_log), t_up) >= N_UAV, "plans are not flowing over the link"

    # 2. Cut: no plan reaches host B, both vehicles go to failsafe (the buffered plan runs out).
    hosts.link(up=False)
    t_cut = time.time()
    assert wait_until(lambda: all_failsafe(True, t_cut), 20.0, interval=0.2), \
        f"vehicles did not go to failsafe after the cut: {_latest_failsafe(_events(probe_log), t_cut)}"
    t_failsafe = time.time()
    time.sleep(3.0)
    alive()
    events = _events(probe_log)
    assert _controls(events, t_cut + 1.0, time.time()) == 0, "plans still arrive with the link down"
    assert all_failsafe(True, t_failsafe + 1.0), "a vehicle left failsafe with the link down"

    # 3. Restore: states reach the ground again, plans flow, failsafe clears.
    hosts.link(up=True)
    t_restore = time.time()
    assert wait_until(lambda: all_failsafe(False, t_restore), 60.0, interval=0.2), \
        f"vehicles did not recover after the link came back: {_latest_failsafe(_events(probe_log), t_restore)}"
    t_recovered = time.time()
    time.sleep(RATE_WINDOW_S)
    alive()
    assert _controls(_events(probe_log), t_recovered) >= N_UAV, "plans are not flowing after recovery"
    print(f"failsafe {t_failsafe - t_cut:.1f} s after the cut, recovered {t_recovered - t_restore:.1f} s "
          f"after the link came back")
