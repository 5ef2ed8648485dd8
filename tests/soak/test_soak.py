"""Soak: four UAVs for ten minutes; memory, deadlines, bag.

Skipped unless ``NETUAV_SOAK=1`` (``scripts/soak.sh`` sets it).  Knobs:
``NETUAV_SOAK_MINUTES`` (default 10), ``NETUAV_SOAK_UAVS`` (4),
``NETUAV_SOAK_MODE`` (compensation, default ``linear``),
``NETUAV_SOAK_REPORT`` (also write the JSON report there).

Criteria, and why:

* Memory: VmRSS of every node (``/proc/<pid>/status``) sampled every
  ``SAMPLE_S``; warm-up is the first half of the run (5 min of 10; at least
  30 s).  Over the rest, the least-squares slope of RSS against time must be
  <= ``MAX_SLOPE_MIB_PER_MIN`` = 0.5 MiB/min per node.  A node handles some
  40-120 messages/s here, so a leak of ~100 B per message would show as
  0.25-0.7 MiB/min; 0.5 MiB/min also stays above CPython's allocator
  noise (RSS moves in 256 KiB arena steps), and bounds a 10-minute run's
  post-warm-up growth to 2.5 MiB, ~2 % of a node's RSS.  (With
  ``online`` compensation the learner's kernel matrices legitimately grow
  until the sample budget is full -- budget 3000 at 10 Hz: 5 min -- so
  online soaks need a run long enough that warm-up covers that.)
* Deadline misses: the ground station stamps every control step's
  GroundDiagnostics; a gap between consecutive stamps > 1.5 control periods
  is a miss.  Misses in the second half of the measured window must not
  exceed those of the first half by more than max(3, 50 %) (not growing),
  and the total miss rate must stay < 10 % (2 shared cores).
* Bag complete: the recorder (stopped last, SIGINT) exits 0; metadata.yaml
  exists; per-topic counts from mcap's indexed reader equal metadata.yaml's
  and the recorder's own log; every UAV's state topic has >= 90 % of
  ``10 Hz * duration`` messages.
"""

from __future__ import annotations

import json
import os
import re
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from support.processes import REPO, ros2_run_command, ros_env, wait_until
from support.procstat import rss_kib

pytestmark = [
    pytest.mark.soak,
    pytest.mark.skipif(os.environ.get("NETUAV_SOAK") != "1",
                       reason="soak test: set NETUAV_SOAK=1 or run scripts/soak.sh"),
]

STEP = REPO / "netuav_sim" / "config" / "step.yaml"
MINUTES = float(os.environ.get("NETUAV_SOAK_MINUTES", "10"))
N_UAV = int(os.environ.get("NETUAV_SOAK_UAVS", "4"))
MODE = os.environ.get("NETUAV_SOAK_MODE", "linear")
SAMPLE_S = 5.0
MAX_SLOPE_MIB_PER_MIN = 0.5
CONTROL_PERIOD_S = 0.1
MISS_FACTOR = 1.5


def slope_mib_per_min(samples: list[tuple[float, int]]) -> float:
    t = np.array([s[0] for s in samples]) / 60.0
    y = np.array([s[1] for s in samples]) / 1024.0
    return float(np.polyfit(t, y, 1)[0]) if len(samples) >= 3 and np.ptp(t) > 0 else 0.0


def sample_nodes(nodes: dict, samples: dict[str, list[tuple[float, int]]], elapsed: float, logs: Path,
                 skip: frozenset[str] = frozenset()) -> None:
    """Every node (but ``skip``) must still run; append its RSS (KiB) at ``elapsed`` s."""
    for name, proc in nodes.items():
        if name in skip:
            continue
        assert proc.poll() is None, f"{name} exited after {elapsed:.0f} s: " \
                                    f"{(logs / f'{name}.log').read_text()[-2000:]}"
        kib = rss_kib(proc.pid)
        if kib is not None:
            samples[name].append((elapsed, kib))


def diagnostics_misses(stamps_ns: list[int]) -> list[float]:
    """Times (s, relative to the first stamp) where the gap to the previous stamp was a deadline miss."""
    s = np.sort(np.array(stamps_ns, dtype=np.int64)) * 1e-9
    gaps = np.diff(s)
    return [float(s[i + 1] - s[0]) for i in np.nonzero(gaps > MISS_FACTOR * CONTROL_PERIOD_S)[0]]


def test_soak(tmp_path, ros_domain, processes):
    duration = MINUTES * 60.0
    env = ros_env(ros_domain)
    logs = tmp_path / "logs"
    logs.mkdir()
    bag = tmp_path / "bag"
    rec_log = logs / "recorder.log"
    rec = processes.start(ros2_run_command("netuav_bag", "recorder", ["--ros-args", "-p", f"output:={bag}"]),
                          env=env, log=rec_log)
    assert wait_until(lambda: "recorder ready" in rec_log.read_text() or rec.poll() is not None, 60.0)
    assert rec.poll() is None, rec_log.read_text()
    common = ["--ros-args", "--params-file", str(STEP), "-p", f"n_uav:={N_UAV}"]
    nodes = {"recorder": rec}
    nodes["delay_relay"] = processes.start(ros2_run_command("netuav_netem", "delay_relay", common), env=env,
                                           log=logs / "delay_relay.log")
    for i in range(1, N_UAV + 1):
        nodes[f"vehicle_uav{i}"] = processes.start(
            ros2_run_command("netuav_vehicle", "vehicle", [*common, "-r", f"__ns:=/uav{i}", "-p", f"uav_id:={i}"]),
            env=env, log=logs / f"vehicle_uav{i}.log")
    nodes["ground_station"] = processes.start(
        ros2_run_command("netuav_ground", "ground_station", [*common, "-p", f"ground_station:compensation:={MODE}"]),
        env=env, log=logs / "ground_station.log")
    assert wait_until(lambda: "recording /ground/diagnostics " in rec_log.read_text(), 120.0, 0.5), \
        rec_log.read_text()[-2000:]

    t0 = time.monotonic()
    wall0 = time.time()
    samples: dict[str, list[tuple[float, int]]] = {name: [] for name in nodes}
    while (elapsed := time.monotonic() - t0) < duration:
        sample_nodes(nodes, samples, elapsed, logs)
        time.sleep(min(SAMPLE_S, max(0.0, duration - elapsed)))

    # Stop like run_graph.sh: ground station first, recorder last.
    codes = {}
    for name in reversed(list(nodes)):
        codes[name] = processes.stop(nodes[name], signal.SIGINT, timeout=30.0)
    assert codes["recorder"] == 0, rec_log.read_text()[-3000:]

    # -- memory
    warmup = max(30.0, duration / 2)
    memory = {}
    for name, ss in samples.items():
        window = [s for s in ss if s[0] >= warmup]
        memory[name] = {
            "rss_start_mib": round(ss[0][1] / 1024, 1),
            "rss_after_warmup_mib": round(window[0][1] / 1024, 1),
            "rss_end_mib": round(ss[-1][1] / 1024, 1),
            "slope_after_warmup_mib_per_min": round(slope_mib_per_min(window), 3),
            "samples": len(ss),
        }

    # -- bag
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    mcap_path = next(bag.glob("*.mcap"))
    counts: dict[str, int] = {}
    stamps: list[int] = []
    with open(mcap_path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        stats = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
        for _schema, _channel, _message, decoded in reader.iter_decoded_messages(
                topics=["/ground/diagnostics"]):
            stamps.append(decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec)
        for _schema, channel, _message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    meta_counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    logged = {m.group(1): int(m.group(2)) for m in re.finditer(r"  (/\S+): (\d+) messages", rec_log.read_text())}

    # -- deadline misses, over the measured window (after warm-up, relative to the first diagnostics)
    first_diag = min(stamps) * 1e-9
    measured_from = max(0.0, wall0 + warmup - first_diag)
    misses = [m for m in diagnostics_misses(stamps) if m >= measured_from]
    span = (max(stamps) - min(stamps)) * 1e-9 - measured_from
    mid = measured_from + span / 2
    first_half = sum(1 for m in misses if m < mid)
    second_half = len(misses) - first_half
    steps_in_window = sum(1 for s in stamps if s * 1e-9 - first_diag >= measured_from)

    report = {
        "minutes": MINUTES, "n_uav": N_UAV, "mode": MODE, "warmup_s": warmup,
        "memory": memory,
        "deadline": {"control_steps": len(stamps), "steps_measured": steps_in_window,
                     "misses_measured": len(misses), "first_half": first_half, "second_half": second_half,
                     "misses_total_run": len(diagnostics_misses(stamps)),
                     "miss_rate_measured": round(len(misses) / max(1, steps_in_window), 4)},
        "bag": {"messages": sum(counts.values()), "per_topic": counts, "recorder_exit": codes["recorder"]},
        "exit_codes": codes,
    }
    text = json.dumps(report, indent=2)
    (tmp_path / "soak_report.json").write_text(text)
    if os.environ.get("NETUAV_SOAK_REPORT"):
        Path(os.environ["NETUAV_SOAK_REPORT"]).write_text(text)
    print(f"soak report ({tmp_path / 'soak_report.json'}):\n{text}")

    assert {t: n for t, n in meta_counts.items() if n} == counts
    assert {t: n for t, n in stats.items() if n} == counts
    assert meta["message_count"] == sum(counts.values())
    assert {t: n for t, n in logged.items() if n} == counts, "recorder's log and bag disagree"
    for i in range(1, N_UAV + 1):
        assert counts.get(f"/uav{i}/state", 0) >= 0.9 * 10 * duration, (i, counts.get(f"/uav{i}/state"))
    for name, m in memory.items():
        assert m["slope_after_warmup_mib_per_min"] <= MAX_SLOPE_MIB_PER_MIN, (name, m)
    assert second_half <= first_half + max(3, first_half // 2), report["deadline"]
    assert report["deadline"]["miss_rate_measured"] < 0.10, report["deadline"]
