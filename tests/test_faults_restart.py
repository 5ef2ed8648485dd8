"""Node restarts with real processes: relay, 2 vehicles, ground station.

* A vehicle killed (SIGKILL) is detected as stale by the ground station after
  ``stale_timeout`` (GroundDiagnostics.active false, zero plan), and
  re-admitted when its restarted process reports again.
* A ground station paused (SIGSTOP) for longer than ``stale_timeout`` does
  not hold every UAV out when it resumes, although its first steps run
  before the observations that queued meanwhile are taken.
* A ground station killed (SIGKILL) leaves the vehicles in failsafe once
  their last plan ran out; a restarted one restores the learner from
  ``learner.checkpoint`` (learner_samples > 0 in its first diagnostics) and
  the vehicles follow its plans again.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

from support.processes import ros2_run_command, ros_env, wait_until
from support.stamps import stamp_seconds

PERIOD = 0.1
NU = 10
# s: well above the 0.2 s an observation normally ages, and above the 1.6 s a relay starved on a
# heavily loaded machine once held every packet, so only the kill makes a UAV stale.
STALE = 3.0


def _params(tmp_path: Path) -> Path:
    path = tmp_path / "restart.yaml"
    path.write_text(
        "/**:\n  ros__parameters:\n    n_uav: 2\n    control_period: 0.1\n    planning_gain: 0.05\n    seed: 2\n"
        "/ground_station:\n  ros__parameters:\n    compensation: online\n"
        f"    stale_timeout: {STALE}\n"
        f"    mpc:\n      horizon: 10\n      control_horizon: {NU}\n"
        "    learner:\n      episode_length: 2.0\n"
        f"      checkpoint: {tmp_path / 'learner.npz'}\n"
        "    reference:\n      type: step\n      target: [2.0, -2.0]\n"
        "/**/vehicle:\n  ros__parameters:\n    profiles: [crazyflie_agile, crazyflie_sluggish]\n"
        "    initial_positions: [0.0, 0.0, 0.0, 0.0]\n    altitude: 1.0\n"
        f"    expected_length: {NU}\n"
        "/delay_relay:\n  ros__parameters:\n    uplink:\n      delay: {type: constant, value: 0.1}\n"
        "    downlink:\n      delay: {type: constant, value: 0.1}\n")
    return path


class _Graph:
    def __init__(self, tmp_path: Path, domain: int, processes):
        self.tmp, self.domain, self.processes = tmp_path, domain, processes
        self.params = _params(tmp_path)
        self.starts: dict[str, int] = {}
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, *extra: str):
        args = ["--ros-args", "--params-file", str(self.params), *extra]
        if name == "relay":
            cmd = ros2_run_command("netuav_netem", "delay_relay", args)
        elif name == "ground":
            cmd = ros2_run_command("netuav_ground", "ground_station", args)
        else:
            i = int(name[-1])
            cmd = ros2_run_command("netuav_vehicle", "vehicle", [*args, "-r", f"__ns:=/uav{i}", "-p", f"uav_id:={i}"])
        n = self.starts[name] = self.starts.get(name, 0) + 1
        proc = self.procs[name] = self.processes.start(cmd, env=ros_env(self.domain), log=self.tmp / f"{name}.{n}.log")
        return proc

    def log(self, name: str) -> str:
        return (self.tmp / f"{name}.{self.starts[name]}.log").read_text()


class _Probe:
    def __init__(self, context):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from netuav_msgs.msg import ControlSequence, GroundDiagnostics, UavState

        self.node = rclpy.create_node("restart_probe", context=context)
        self.diags: list = []
        self.states: dict[int, list] = {1: [], 2: []}
        self.plans: list = []
        self.node.create_subscription(GroundDiagnostics, "/ground/diagnostics", self._diag, 50)
        for i in (1, 2):
            self.node.create_subscription(UavState, f"/uav{i}/state", self._state, 50)
        self.node.create_subscription(ControlSequence, "/ground/uav1/control", self._plan, 50)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def _diag(self, msg):
        self.diags.append((time.monotonic(), msg))

    def _state(self, msg):
        self.states[msg.uav_id].append((time.monotonic(), msg))

    def _plan(self, msg):
        self.plans.append((time.monotonic(), msg))

    def until(self, predicate, timeout: float) -> bool:
        return wait_until(lambda: (self.executor.spin_once(timeout_sec=0.02) or True) and predicate(), timeout,
                          interval=0.0)

    def failsafe(self, uav: int) -> bool | None:
        """The failsafe flag of UAV ``uav``'s newest state, None before any."""
        return self.states[uav][-1][1].failsafe if self.states[uav] else None

    def history(self, since: float) -> str:
        """The diagnostics received after ``since`` as lines, for failure messages."""
        return "\n".join(f"{t - since:+.2f} s: step {d.step} active {list(d.active)} "
                         f"age {[round(a, 2) for a in d.observation_age]} status {d.mpc_status}"
                         for t, d in self.diags if t >= since - 1.0) + (
            f"\nUAV 2 states received at {[round(t - since, 2) for t, _s in self.states[2] if t >= since - 1.0]}")

    def last_diag(self):
        return self.diags[-1][1] if self.diags else None

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def _start(tmp_path: Path, domain: int, processes, context) -> tuple[_Graph, subprocess.Popen, _Probe]:
    """Relay, both vehicles and the ground station, and a probe: (graph, ground process, probe)."""
    g = _Graph(tmp_path, domain, processes)
    for name in ("relay", "uav1", "uav2", "ground"):
        g.start(name)
    return g, g.procs["ground"], _Probe(context)


def _both_following(probe: _Probe) -> bool:
    """Both vehicles' newest states say they follow a plan (not failsafe)."""
    return probe.failsafe(1) is False and probe.failsafe(2) is False


def _both_active(probe: _Probe) -> bool:
    d = probe.last_diag()
    return d is not None and list(d.active) == [True, True]


def test_vehicle_restart_is_held_out_then_readmitted(tmp_path, ros_domain, processes, rclpy_context):
    g, ground, probe = _start(tmp_path, ros_domain, processes, rclpy_context)
    uav1 = g.procs["uav1"]
    try:
        assert probe.until(lambda: _both_active(probe) and len(probe.diags) >= 10, 45.0), g.log("ground")
        processes.stop(uav1, signal.SIGKILL)
        killed = time.monotonic()
        assert probe.until(lambda: not probe.last_diag().active[0], STALE + 3.0), "UAV 1 never went stale"
        detected = time.monotonic() - killed
        d = probe.last_diag()
        assert d.active[1] and d.mpc_status in ("solved", "solved inaccurate"), (
            f"{probe.history(killed)}\n--- relay:\n{g.log('relay')[-3000:]}\n--- ground:\n{g.log('ground')[-3000:]}")
        assert d.observation_age[0] > STALE
        # Held out of the MPC: its plans are zero while it is stale.
        settled = killed + detected + 0.3
        assert probe.until(lambda: sum(t > settled for t, _p in probe.plans) >= 5, 10.0), "no plans while stale"
        stale_plans = [p for t, p in probe.plans if t > settled]
        assert all(not any(p.inputs_x) and not any(p.inputs_y) for p in stale_plans)
        restarted = time.monotonic()
        g.start("uav1")
        assert probe.until(lambda: _both_active(probe), 40.0), g.log("uav1")
        readmitted = time.monotonic() - restarted
        # Its state messages resume and it follows the plan again.
        assert probe.until(lambda: any(t > restarted and not s.failsafe for t, s in probe.states[1]), 10.0)
        assert ground.poll() is None
        print(f"stale detected {detected:.2f} s after the kill (stale_timeout {STALE} s); "
              f"re-admitted {readmitted:.2f} s after the restart command")
    finally:
        probe.close()
    assert processes.stop(ground, signal.SIGINT) == 0, g.log("ground")


def test_paused_ground_station_resumes(tmp_path, ros_domain, processes,
                                       rclpy_context):
    """Paused ground station resumes without holding every uav out.

    The relay is paused with it and resumed 0.3 s after it: otherwise the
    states the relay sent meanwhile may reach the station before its first
    step after SIGCONT (which callback runs first is the executor's choice),
    and that step would not see the old observations this test is about.
    """
    g, ground, probe = _start(tmp_path, ros_domain, processes, rclpy_context)
    relay = g.procs["relay"]
    pause = STALE + 1.0
    try:
        assert probe.until(lambda: _both_active(probe) and len(probe.diags) >= 10, 45.0), g.log("ground")
        os.killpg(ground.pid, signal.SIGSTOP)
        os.killpg(relay.pid, signal.SIGSTOP)
        paused = time.monotonic()
        probe.until(lambda: False, pause)
        resumed_stamp = time.time()  # steps computed after SIGCONT carry later stamps (ROS time)
        os.killpg(ground.pid, signal.SIGCONT)
        resumed = time.monotonic()
        probe.until(lambda: False, 0.3)  # the station's first steps, on the observations it held
        os.killpg(relay.pid, signal.SIGCONT)
        assert probe.until(lambda: any(t > resumed + 1.5 for t, _d in probe.diags), 10.0), g.log("ground")
        after = [d for _t, d in probe.diags if stamp_seconds(d.header.stamp) > resumed_stamp]
        # The first step after the pause judged observations older than the timeout ...
        assert min(after[0].observation_age) > STALE, probe.history(paused)
        # ... and still held no UAV out, nor did any step after it.
        assert all(list(d.active) == [True, True] for d in after), probe.history(paused)
        assert all(d.mpc_status in ("solved", "solved inaccurate") for d in after), probe.history(paused)
        assert probe.until(lambda: _both_following(probe), 10.0), (probe.failsafe(1), probe.failsafe(2))
        print(f"paused {pause:.1f} s; first step after it saw ages {list(after[0].observation_age)} s, "
              f"all {len(after)} steps since kept both UAVs active")
    finally:
        probe.close()
    assert processes.stop(ground, signal.SIGINT) == 0, g.log("ground")


def test_ground_restart_restores_learner(tmp_path, ros_domain, processes,
                                         rclpy_context):
    """Ground restart failsafe then resume with restored learner."""
    g, ground, probe = _start(tmp_path, ros_domain, processes, rclpy_context)
    checkpoint = tmp_path / "learner.npz"
    try:
        # Episode ends every 2 s train the online learner and save the checkpoint.
        assert probe.until(lambda: _both_active(probe) and probe.last_diag().learner_samples > 0
                           and checkpoint.is_file(), 50.0), g.log("ground")
        assert probe.until(lambda: _both_following(probe), 10.0)
        processes.stop(ground, signal.SIGKILL)  # a crash: only the episode-end saves count
        killed = time.monotonic()
        # The vehicles run out of plan after Nu periods (+ uplink delay) and hold.
        for i in (1, 2):
            assert probe.until(lambda i=i: probe.failsafe(i) is True, NU * PERIOD + 3.0), i
        failsafe_after = time.monotonic() - killed
        n_diag = len(probe.diags)
        restarted = time.monotonic()
        # It joins a flight in progress: the UAVs are not at their start positions any more.
        ground = g.start("ground", "-p", "ground_station:initial_state_known:=false")
        assert probe.until(lambda: len(probe.diags) > n_diag, 40.0), g.log("ground")
        received, first = probe.diags[n_diag]
        old_last_step = probe.diags[n_diag - 1][1].step
        # A new process (its step counter restarted: no more steps than
        # periods since the start command; the probe may miss the first few
        # while discovery completes) that holds learned samples.
        assert first.step <= (received - restarted) / PERIOD + 1, (first.step, old_last_step)
        assert first.learner_samples > 0, first.learner_samples
        assert all(d.learner_samples > 0 for _t, d in probe.diags[n_diag:])
        # Restored before its first control step, as the log says.
        restored = re.search(r"restored the learner from .* \((\d+) samples\)", g.log("ground"))
        assert restored and int(restored.group(1)) > 0, g.log("ground")
        assert probe.until(lambda: _both_following(probe), 10.0), (probe.failsafe(1), probe.failsafe(2))
        resumed = time.monotonic() - restarted
        print(f"vehicles in failsafe {failsafe_after:.2f} s after the ground station died; control resumed "
              f"{resumed:.2f} s after the restart command; restored learner_samples {first.learner_samples}")
    finally:
        probe.close()
    assert processes.stop(ground, signal.SIGINT) == 0, g.log("ground")
