"""Soak under faults: the 4-UAV graph for ten minutes while seeded faults are injected.

Skipped unless ``NETUAV_SOAK=1`` and ``NETUAV_SOAK_FAULTS=1`` (``scripts/soak.sh --faults`` sets
both).  Knobs: ``NETUAV_SOAK_MINUTES`` (10), ``NETUAV_SOAK_UAVS`` (4), ``NETUAV_SOAK_MODE``
(linear), ``NETUAV_SOAK_SEED`` (15: the fault times), ``NETUAV_SOAK_REPORT``.

Every node but the recorder runs on ``use_sim_time`` with ``netuav_bag player --clock`` as the
clock: it plays a bag of one harmless topic whose clock runs from 1 s for ``L`` s, then is
restarted on a longer one from 1 s again, so ROS time jumps back once, at about ``L``.
Faults, at times drawn from the seed (s from the start):

* an uplink cut and a downlink cut of 3 s each on random UAVs (``uav<i>.<direction>.cut_windows``
  in the scenario, link time = ROS time);
* a vehicle killed (SIGKILL) and restarted 3 s later, a flood burst (5 s at 5,000 msg/s of a
  UAV's state, ``tests/support/flood.py``) and the clock jump back, all inside the warm-up (the
  first half): each costs a node a one-off step of memory (in a first run with the jump after
  warm-up, every vehicle's fitted slope was the same 0.90 MiB/min, which a step inside the
  window gives), and the criterion is that memory stays flat after them.

Criteria: every node exits 0 on SIGINT (the killed vehicle's restart included); the bag is
complete up to the faults the report names (counts agree between mcap's summary, metadata.yaml
and the recorder's log; every UAV's state topic has >= 90 % of 10 Hz over the run less the
killed vehicle's downtime); RSS slope after warm-up <= 0.5 MiB/min per node (as test_soak.py).
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from support.bags import bag_counts
from support.processes import REPO, node_command, ros2_run_command, ros_env, wait_until
from test_soak import MAX_SLOPE_MIB_PER_MIN, MINUTES, MODE, N_UAV, SAMPLE_S, STEP, sample_nodes, slope_mib_per_min

from netuav_sim.graph import graph_description

pytestmark = [
    pytest.mark.soak,
    pytest.mark.skipif(os.environ.get("NETUAV_SOAK") != "1" or os.environ.get("NETUAV_SOAK_FAULTS") != "1",
                       reason="soak under faults: run scripts/soak.sh --faults"),
]

SEED = int(os.environ.get("NETUAV_SOAK_SEED", "15"))
CUT_S = 3.0
RESTART_AFTER_S = 3.0
FLOOD_S, FLOOD_RATE = 5.0, 5000.0
CLOCK_START_S = 1.0
FLOOD = REPO / "tests" / "support" / "flood.py"


def fault_schedule(duration: float, n_uav: int, seed: int) -> dict:
    """Fault times (s from the start) and targets, drawn from ``seed``."""
    rng = np.random.default_rng([seed, n_uav, round(duration)])
    warmup = max(30.0, duration / 2)
    uav = lambda: int(rng.integers(1, n_uav + 1))  # noqa: E731
    kill_at = float(rng.uniform(0.15, 0.3) * duration)
    return {
        "uplink_cut": {"uav": uav(), "start_s": round(float(rng.uniform(0.1, 0.9) * duration), 1)},
        "downlink_cut": {"uav": uav(), "start_s": round(float(rng.uniform(0.1, 0.9) * duration), 1)},
        "vehicle_kill": {"uav": uav(), "at_s": round(kill_at, 1), "restart_s": round(kill_at + RESTART_AFTER_S, 1)},
        "flood": {"uav": uav(), "at_s": round(float(rng.uniform(0.32, 0.42) * duration), 1), "seconds": FLOOD_S,
                  "rate": FLOOD_RATE},
        "clock_jump": {"at_s": round(float(rng.uniform(0.43, 0.48) * duration), 1)},
        "warmup_s": warmup,
    }


def _clock_bag(bag: Path, length_s: float) -> None:
    from mcap_ros2._dynamic import serialize_dynamic

    from netuav_bag import msg_definitions as md
    from netuav_bag.rosbag2 import Rosbag2McapWriter, offered_qos_yaml

    name = "std_msgs/msg/String"
    encode = serialize_dynamic(name, md.message_definition(name))[name]
    with Rosbag2McapWriter(bag) as w:
        w.add_topic("/clock_source", name, md.message_definition(name), md.type_hash(name), offered_qos_yaml())
        for k in range(int(length_s) + 1):
            w.write("/clock_source", encode({"data": str(k)}), round((CLOCK_START_S + k) * 1e9))


def test_soak_under_faults(tmp_path: Path, ros_domain, processes):
    duration = MINUTES * 60.0
    faults = fault_schedule(duration, N_UAV, SEED)
    print(f"faults (seed {SEED}): {json.dumps(faults)}", flush=True)
    doc = yaml.safe_load(STEP.read_text())
    relay = doc["/**/delay_relay"]["ros__parameters"]
    for direction in ("uplink", "downlink"):
        cut = faults[f"{direction}_cut"]
        t = CLOCK_START_S + cut["start_s"]  # link time is ROS time, which the player starts at 1 s
        relay[f"uav{cut['uav']}"] = {**relay.get(f"uav{cut['uav']}", {}), direction: {"cut_windows": [t, t + CUT_S]}}
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    first_clock, second_clock = tmp_path / "clock_bag_1", tmp_path / "clock_bag_2"
    _clock_bag(first_clock, faults["clock_jump"]["at_s"])  # played once, then restarted: time goes back once
    _clock_bag(second_clock, duration + 120.0)

    env = ros_env(ros_domain)
    logs = tmp_path / "logs"
    logs.mkdir()
    nodes = graph_description(scenario, tmp_path, N_UAV, MODE)
    nodes = [n if n.executable == "recorder" else dataclasses.replace(n, overrides=(*n.overrides,
                                                                                   ("use_sim_time", True)))
             for n in nodes]
    procs = {n.name: processes.start(node_command(n), env=env, log=logs / f"{n.name}.log") for n in nodes}
    by_name = {n.name: n for n in nodes}
    rec_log = logs / "recorder.log"
    assert wait_until(lambda: "recorder ready" in rec_log.read_text(), 60.0), rec_log.read_text()[-2000:]
    def play(bag: Path, log: str):
        return processes.start(ros2_run_command("netuav_bag", "player", [
            str(bag), "--clock", "--wait-subscribers", "0"]), env=env, log=logs / log)

    player = play(first_clock, "player.log")
    assert wait_until(lambda: "recording /ground/diagnostics " in rec_log.read_text(), 120.0, 0.5), \
        rec_log.read_text()[-2000:]

    killed = f"vehicle_uav{faults['vehicle_kill']['uav']}"
    t0 = time.monotonic()
    samples: dict[str, list[tuple[float, int]]] = {name: [] for name in procs}
    done: set[str] = set()
    flood = None
    while (elapsed := time.monotonic() - t0) < duration:
        if "kill" not in done and elapsed >= faults["vehicle_kill"]["at_s"]:
            os.killpg(procs[killed].pid, signal.SIGKILL)
            procs[killed].wait(10)
            done.add("kill")
        if "restart" not in done and elapsed >= faults["vehicle_kill"]["restart_s"]:
            procs[killed] = processes.start(node_command(by_name[killed]), env=env, log=logs / f"{killed}.restart.log")
            samples[killed] = []  # the restarted process's memory from now on
            done.add("restart")
        if "jump" not in done and player.poll() is not None:  # the first bag ended: the player restarts
            assert player.returncode == 0, (logs / "player.log").read_text()[-2000:]
            player = play(second_clock, "player_restarted.log")
            done.add("jump")
        if "flood" not in done and elapsed >= faults["flood"]["at_s"]:
            flood = processes.start([sys.executable, str(FLOOD), f"/uav{faults['flood']['uav']}/state",
                                     "netuav_msgs/msg/UavState",
                                     json.dumps({"uav_id": faults["flood"]["uav"], "header.stamp": "$now"}),
                                     str(FLOOD_S), f"--rate={FLOOD_RATE:g}"], env=env, log=logs / "flood.log")
            done.add("flood")
        down = frozenset({killed}) if "kill" in done and "restart" not in done else frozenset()
        sample_nodes(procs, samples, elapsed, logs, down)
        time.sleep(min(SAMPLE_S, max(0.0, duration - elapsed)))
    if flood is not None:
        flood.wait(30)

    player.send_signal(signal.SIGINT)
    player_code = player.wait(30)
    codes = {}
    for name in reversed(list(procs)):  # ground station first, recorder last
        codes[name] = processes.stop(procs[name], signal.SIGINT, timeout=30.0)

    warmup = faults["warmup_s"]
    memory = {name: {"slope_after_warmup_mib_per_min": round(slope_mib_per_min([s for s in ss if s[0] >= warmup]), 3),
                     "rss_end_mib": round(ss[-1][1] / 1024, 1) if ss else None, "samples": len(ss),
                     "rss_mib_every_30s": [round(kib / 1024, 1) for t, kib in ss[::max(1, round(30 / SAMPLE_S))]]}
              for name, ss in samples.items()}
    bag = bag_counts(tmp_path / "bag")
    counts = bag.read
    logged = {m.group(1): int(m.group(2)) for m in re.finditer(r"  (/\S+): (\d+) messages", rec_log.read_text())}
    jumps = {name: sum(p.read_text(errors="replace").count("ROS time jumped back") for p in logs.glob(f"{name}*.log"))
             for name in procs if name != "recorder"}
    report = {"minutes": MINUTES, "n_uav": N_UAV, "mode": MODE, "seed": SEED, "faults": faults,
              "exit_codes": {**codes, "player": player_code}, "memory": memory, "clock_jumps_logged": jumps,
              "bag": {"messages": sum(counts.values()),
                      "states": {i: counts.get(f"/uav{i}/state", 0) for i in range(1, N_UAV + 1)}}}
    text = json.dumps(report, indent=2)
    (tmp_path / "soak_faults_report.json").write_text(text)
    if os.environ.get("NETUAV_SOAK_REPORT"):
        Path(os.environ["NETUAV_SOAK_REPORT"]).write_text(text)
    print(f"soak under faults report ({tmp_path / 'soak_faults_report.json'}):\n{text}")

    assert all(code == 0 for code in report["exit_codes"].values()), report["exit_codes"]
    assert bag.metadata == counts and bag.statistics == counts and bag.metadata_total == sum(counts.values())
    assert {t: n for t, n in logged.items() if n} == counts, "recorder's log and bag disagree"
    for i in range(1, N_UAV + 1):  # (the flooded UAV's topic also has the flood's messages)
        # ROS time stands still while the player restarts (no /clock for its start-up, ~2 s; 5 allowed),
        # and the killed vehicle is down for 3 s plus its restart and start-up (15 allowed).
        down = 5.0 + (15.0 if f"vehicle_uav{i}" == killed else 0.0)
        assert counts.get(f"/uav{i}/state", 0) >= 0.9 * 10 * (duration - down), (i, counts.get(f"/uav{i}/state"))
    assert all(n >= 1 for n in jumps.values()), jumps
    for name, m in memory.items():
        assert m["slope_after_warmup_mib_per_min"] <= MAX_SLOPE_MIB_PER_MIN, (name, m)
