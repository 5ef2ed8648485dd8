"""Link loss: a relay cut window, failsafe and recovery.

Both UAVs' uplink is cut from t = 8 s to t = 12 s. The vehicles keep
following the last plan they hold until it runs out (Nu control periods after
its stamp), hold position in failsafe (UavState.failsafe) until the first
sequence sent after the cut arrives (cut end + uplink delay), then follow the
plan again. The ground station keeps planning throughout.

The same scenario runs in the in-process simulator (fast, exact numbers) and
in the real graph (scripts/run_graph.sh), where it is checked from the bag.
"""

from __future__ import annotations

import re
import subprocess
import time

import numpy as np
import pytest
from support.processes import REPO, ros_env, run_script
from support.stamps import stamp_seconds

RUN_GRAPH = REPO / "scripts" / "run_graph.sh"
PERIOD = 0.1
NU = 20
UP, DOWN = 0.2, 0.3  # constant delays, s
CUT = (8.0, 12.0)



def _scenario_text(cut_up: list[float] | None = None, cut_down: list[float] | None = None,
                   duration: float = 20.0) -> str:
    def windows(w):
        return f"      cut_windows: [{', '.join(f'{v:.3f}' for v in w)}]\n" if w else ""
    return (
        "/**:\n  ros__parameters:\n    n_uav: 2\n    control_period: 0.1\n    planning_gain: 0.05\n    seed: 3\n"
        "    initial_positions: [0.0, 0.0, 0.0, 0.0]\n"
        "/ground_station:\n  ros__parameters:\n    compensation: linear\n"
        f"    mpc:\n      horizon: 20\n      control_horizon: {NU}\n"
        "    learner:\n      episode_length: 0.0\n"
        "    reference:\n      type: step\n      target: [2.0, -2.0]\n"
        "/**/vehicle:\n  ros__parameters:\n    profiles: [crazyflie_agile, crazyflie_sluggish]\n"
        "    altitude: 1.0\n"
        f"/delay_relay:\n  ros__parameters:\n    uplink:\n      delay: {{type: constant, value: {UP}}}\n"
        + windows(cut_up)
        + f"    downlink:\n      delay: {{type: constant, value: {DOWN}}}\n"
        + windows(cut_down)
        + f"/simulation:\n  ros__parameters:\n    duration: {duration}\n    episodes: 1\n")


def _intervals(times: np.ndarray, flags: np.ndarray) -> list[tuple[float, float]]:
    """[first, last] sample times of every run of True flags."""
    out: list[tuple[float, float]] = []
    start = None
    for k, (t, f) in enumerate(zip(times, flags)):
        if f and start is None:
            start = t
        if not f and start is not None:
            out.append((start, times[k - 1]))
            start = None
    if start is not None:
        out.append((start, times[-1]))
    return out


# ----------------------------------------------------------------- simulator
def test_simulator_uplink_cut_failsafe_and_recovery(tmp_path):
    from netuav_sim.scenario import Scenario
    from netuav_sim.simulator import Simulator

    path = tmp_path / "cut.yaml"
    path.write_text(_scenario_text(cut_up=list(CUT)))
    result = Simulator(Scenario.from_file(path)).run_episode()
    t = result.times
    # The last sequence delivered was sent at the last tick before the cut
    # (7.9 s); element Nu runs out Nu periods after its stamp.
    expected_start = CUT[0] - PERIOD + NU * PERIOD
    expected_end = CUT[1] + UP  # first post-cut sequence arrives at the first tick >= this
    for q in range(2):
        late = t > 1.0  # the first sequence arrives after the downlink + uplink delay
        runs = _intervals(t[late], result.failsafe[late, q])
        assert len(runs) == 1, runs
        start, last = runs[0]
        assert start == pytest.approx(expected_start, abs=1e-6), runs
        # Back to the plan within one control period of cut end + uplink delay.
        assert expected_end - PERIOD - 1e-6 <= last < expected_end + 1e-6, runs
        # Hold position during failsafe: zero inputs, and the UAV stays put.
        hold = result.failsafe[:, q] & (t > 1.0)
        assert np.all(result.applied_inputs[hold, q] == 0.0)
        k0, k1 = np.searchsorted(t, start + 0.5), np.searchsorted(t, last)
        drift = np.linalg.norm(result.positions[k1, q, :2] - result.positions[k0, q, :2])
        assert drift < 0.05, drift
    # The ground station planned at every tick, from the known start before the first
    # observation arrived (downlink delay 0.3 s), and both UAVs still arrive.
    assert np.isfinite(result.estimates).all()
    assert all(s in ("solved", "solved inaccurate") for s in result.mpc_status)
    assert np.all(result.final_distance() < 0.3), result.final_distance()


def test_simulator_downlink_cut_keeps_estimating(tmp_path):
    from netuav_sim.scenario import Scenario
    from netuav_sim.simulator import Simulator

    path = tmp_path / "cut_down.yaml"
    path.write_text(_scenario_text(cut_down=list(CUT)))
    result = Simulator(Scenario.from_file(path)).run_episode()
    t = result.times
    # The uplink works: no failsafe once the first sequence arrived.
    assert not result.failsafe[t > 1.0].any()
    # The ground keeps estimating from the last observation + its inputs
    # (linear compensation over the growing delay): estimates stay finite and
    # close to the true positions despite 4 s without observations.
    during = (t > CUT[0] + 0.5) & (t < CUT[1] + DOWN)
    est = result.estimates[during]
    assert np.isfinite(est).all()
    err = np.linalg.norm(est - result.positions[during, :, :2], axis=2)
    assert err.max() < 0.5, err.max()
    assert np.all(result.final_distance() < 0.3), result.final_distance()


# ----------------------------------------------------------------- real graph
def test_graph_uplink_cut_failsafe_and_recovery(tmp_path, ros_domain):
    """scripts/run_graph.sh with both UAVs' uplink cut from 8 s to 12 s, checked from the bag.

    Cut windows are seconds since the relay started; the relay's records in
    the bag say when it actually dropped packets as link_cut.
    """
    # Build first (a no-op when up to date), so run_graph.sh starts the graph at once.
    prepare = subprocess.run(["bash", "-c", f"source {REPO / 'scripts' / 'env.sh'}"], env=ros_env(ros_domain),
                             capture_output=True, text=True, timeout=300)
    assert prepare.returncode == 0, prepare.stderr[-2000:]
    path = tmp_path / "cut_graph.yaml"
    path.write_text(_scenario_text(cut_up=list(CUT)))
    out = tmp_path / "run"
    launched = time.time()
    proc = run_script([str(RUN_GRAPH), "--config", str(path), "--duration", "22", "--out", str(out)],
                      env=ros_env(ros_domain), timeout=100)
    assert proc.returncode == 0, proc.stderr[-3000:]

    from netuav_bag.rosbag2 import Rosbag2McapReader
    from netuav_sim.bag_evaluation import load_bag_run, summarize

    reader = Rosbag2McapReader(out / "bag")
    cut_sent, delivered_sent = [], []
    # per UAV: (sent, scheduled release, actual release) of the delivered uplink packets
    released: dict[int, list[tuple[float, float, float]]] = {1: [], 2: []}
    for _topic, msg, _ns in reader.decoded(["/netem/records"]):
        if msg.direction == 0:
            sent = stamp_seconds(msg.sent)
            (cut_sent if msg.reason == "link_cut" else delivered_sent).append(sent)
            if not msg.dropped:
                released[msg.uav_id].append(
                    (sent, stamp_seconds(msg.scheduled_release), stamp_seconds(msg.actual_release)))
    assert cut_sent, "the relay dropped no uplink packet as link_cut"
    c0, c1 = min(cut_sent), max(cut_sent)
    # The window counts from the relay's start (its log says when): packets
    # sent in [8, 12) s were cut.
    relay_log = (out / "logs" / "delay_relay.log").read_text()
    started = re.search(r"link time 0 at (\d+\.\d+) s", relay_log)
    assert started, relay_log[-2000:]
    t_relay = float(started.group(1))
    eps = 1e-5  # the log's microseconds
    assert launched <= t_relay <= min(cut_sent + delivered_sent), (launched, t_relay)
    assert CUT[0] - eps <= c0 - t_relay <= CUT[0] + 0.5, (c0 - t_relay, c1 - t_relay)
    assert CUT[1] - 0.5 <= c1 - t_relay <= CUT[1] + eps, (c0 - t_relay, c1 - t_relay)
    run = load_bag_run(out / "bag")
    summary = summarize(run)
    report = {}
    for uav in (1, 2):
        truth = run.truth[uav]
        times, failsafe = truth[:, 0], truth[:, 4] > 0.5
        # Failsafe the whole time between "last plan ran out" and the cut's end.
        last_plan = max(s for s in delivered_sent if s < c0)
        exhausted = last_plan + NU * PERIOD
        during = (times > exhausted + 2 * PERIOD) & (times < c1)
        assert during.sum() >= 10 and failsafe[during].all(), (uav, exhausted, c1)
        # Following the plan just before the cut (the ground station ran by then).
        before = (times > c0 - 1.0) & (times < exhausted - 3 * PERIOD)
        assert before.sum() >= 5 and not failsafe[before].any(), uav
        # Recovery: the first plan sent after the cut reaches the vehicle one
        # uplink delay later, and it follows it within a few periods of that.
        first_sent, first_scheduled, first_release = min(p for p in released[uav] if p[0] > c1)
        assert first_sent - c1 < 1.0 and first_scheduled - first_sent == pytest.approx(UP, abs=1e-6), \
            (first_sent, first_scheduled)
        assert 0.0 <= first_release - first_scheduled < 0.5, (first_scheduled, first_release)
        first_ok = times[(times > c1) & ~failsafe][0]
        recovery = first_ok - first_release
        assert 0.0 < recovery < 5 * PERIOD, (uav, recovery)
        # ... and keeps following until the graph shuts down (the last plan then lasts Nu periods).
        last_release = max(r for _s, _r, r in released[uav])
        following = (times > first_ok) & (times < last_release + PERIOD)
        assert following.sum() >= 30 and not failsafe[following].any(), (uav, following.sum())
        report[uav] = (round(exhausted - c0, 2), round(recovery, 3))
        assert summary["uavs"][uav]["failsafe_ticks"] >= 15
    print(f"cut [{c0 - t_relay:.2f}, {c1 - t_relay:.2f}] s after the relay started; per UAV (failsafe after "
          f"cut start [s], recovery after the first post-cut plan arrived [s]): {report}")
