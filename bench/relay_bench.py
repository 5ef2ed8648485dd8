"""Delay relay benchmark: the real ``delay_relay`` node over DDS, with separate load processes.

* Latency: ``n_uav`` = 10, constant delay 0.2 s both ways, 10 Hz per topic
  (200 msg/s in, 200 out, 200 DelayRecords).  ``relay.added_latency_ms`` is
  ``actual_release - scheduled_release`` from the DelayRecords;
  ``relay.subscriber_latency_ms`` is the sink's receive time minus the
  record's ``scheduled_release`` (the same packet: per-topic relay seq ==
  the generator's index, checked).  Keys ``.p50`` / ``.p99``: the per-run
  percentiles; median / p99 over repeated runs.
* Pass-through: zero delay, no loss, offered rate ramped (round-robin over the
  20 input topics, records subscribed as the recorder would).
  ``relay.max_passthrough_msgs_per_s``: the highest offered rate at which
  every packet reached the sink (and every lower rate too).
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from .common import (
    Processes,
    claim_domain,
    figure,
    highest_lossless_rate,
    null_figure,
    python_command,
    ros2_run_command,
    ros_env,
)

PHASE_BASE = 1_000_000_000


def _params(path: Path, n_uav: int, delay: float) -> Path:
    path.write_text(
        "/**:\n  ros__parameters:\n"
        f"    n_uav: {n_uav}\n    control_period: 0.1\n    seed: 1\n"
        "/delay_relay:\n  ros__parameters:\n"
        # The relay's own capacity is measured: its per-link overload guard (200/s, 500 held) is lifted.
        "    overload: {max_rate: 1000000.0, max_held: 1000000}\n"
        f"    uplink:\n      delay: {{type: constant, value: {delay}}}\n"
        f"    downlink:\n      delay: {{type: constant, value: {delay}}}\n")
    return path


def _wait_line(log: Path, text: str, timeout: float, proc) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if log.exists() and text in log.read_text():
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.1)
    return False


def run_relay_session(work: Path, n_uav: int, delay: float, phases: str, tag: str) -> dict[str, Any]:
    """One relay + sink + generator session; returns raw results."""
    from rclpy.serialization import deserialize_message

    from netuav_msgs.msg import DelayRecord

    work.mkdir(parents=True, exist_ok=True)
    with claim_domain() as domain, Processes() as procs:
        env = ros_env(domain)
        params = _params(work / f"{tag}.yaml", n_uav, delay)
        relay = procs.start(ros2_run_command("netuav_netem", "delay_relay", ["--ros-args", "--params-file",
                                                                              str(params)]),
                            env, work / f"{tag}_relay.log")
        sub_log = work / f"{tag}_sub.log"
        sub_out = work / f"{tag}_sub.npz"
        sub = procs.start(python_command("relay_load.py", "sub", "--n-uav", str(n_uav), "--records",
                                         "--out", str(sub_out)), env, sub_log)
        if not _wait_line(sub_log, "sub: matched", 40.0, sub):
            raise RuntimeError(f"relay outputs did not match the sink: {sub_log.read_text()[-500:]} / "
                               f"{(work / f'{tag}_relay.log').read_text()[-500:]}")
        pub_out = work / f"{tag}_pub.json"
        pub = procs.start(python_command("relay_load.py", "pub", "--n-uav", str(n_uav), "--phases", phases,
                                         "--out", str(pub_out)), env, work / f"{tag}_pub.log")
        total_s = sum(float(p.split(":")[1]) + 1.0 for p in phases.split(","))
        pub.wait(timeout=total_s + 60)
        if pub.returncode != 0:
            raise RuntimeError(f"load generator failed: {(work / f'{tag}_pub.log').read_text()[-500:]}")
        time.sleep(delay + 1.0)
        procs.stop(sub)
        procs.stop(relay)
        data = np.load(sub_out, allow_pickle=True)
        pubres = json.loads(pub_out.read_text())
    rows = data["rows"]
    topics = [str(t) for t in data["topics"]]
    recs = [deserialize_message(bytes(b), DelayRecord) for b in data["records"]]
    return {"rows": rows, "topics": topics, "records": recs, "pub": pubres,
            "relay_log": (work / f"{tag}_relay.log").read_text()[-300:]}


def _ns(t) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def latency_run(work: Path, seconds: float, tag: str) -> dict[str, Any]:
    res = run_relay_session(work, 10, 0.2, f"200:{seconds}", tag)
    rows, topics, recs = res["rows"], res["topics"], res["records"]
    added = np.array([(_ns(r.actual_release) - _ns(r.scheduled_release)) * 1e-6 for r in recs if not r.dropped])
    sched = {(r.output_topic, int(r.seq)): _ns(r.scheduled_release) for r in recs}
    sub_lat = []
    for idx, seq, recv, _stamp in rows:
        key = (topics[idx], int(seq) - PHASE_BASE)
        if key in sched:
            sub_lat.append((recv - sched[key]) * 1e-6)
    sent = res["pub"]["phases"][0]["sent"]
    return {"added": added, "sub": np.array(sub_lat), "sent": sent, "received": len(rows),
            "records": len(recs), "matched": len(sub_lat)}


def passthrough_run(work: Path, rates: list[int], seconds: float, tag: str) -> dict[str, Any]:
    phases = ",".join(f"{r}:{seconds}" for r in rates)
    res = run_relay_session(work, 10, 0.0, phases, tag)
    rows = res["rows"]
    phase_of = rows[:, 1] // PHASE_BASE if len(rows) else np.zeros(0, dtype=np.int64)
    out = []
    for i, ph in enumerate(res["pub"]["phases"]):
        mask = phase_of == i + 1
        uniq = len({(int(a), int(b)) for a, b in rows[mask][:, :2]}) if mask.any() else 0
        out.append({"offered": ph["rate"], "achieved": ph["sent"] / ph["elapsed"], "sent": ph["sent"],
                    "received": uniq, "lost": ph["sent"] - uniq})
    return {"phases": out, "records": len(res["records"])}


def run(quick: bool, work: Path | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    work = work or Path(tempfile.mkdtemp(prefix="netuav-bench-relay-"))
    repeats, seconds = (1, 1.5) if quick else (3, 15.0)
    p50a, p99a, p50s, p99s, notes = [], [], [], [], []
    for k in range(repeats):
        r = latency_run(work, seconds, f"lat{k}")
        notes.append({"sent": r["sent"], "received": r["received"], "records": r["records"], "matched": r["matched"]})
        if len(r["added"]):
            p50a.append(float(np.percentile(r["added"], 50)))
            p99a.append(float(np.percentile(r["added"], 99)))
        if len(r["sub"]):
            p50s.append(float(np.percentile(r["sub"], 50)))
            p99s.append(float(np.percentile(r["sub"], 99)))
    common = {"runs": notes, "load": "10 UAVs x 2 directions x 10 Hz, constant delay 0.2 s", "seconds": seconds}
    out["relay.added_latency_ms.p50"] = figure(p50a, "ms", **common)
    out["relay.added_latency_ms.p99"] = figure(p99a, "ms")
    out["relay.subscriber_latency_ms.p50"] = figure(p50s, "ms")
    out["relay.subscriber_latency_ms.p99"] = figure(p99s, "ms")
    rates = [2000] if quick else [2000, 3000, 4000, 5000, 6000, 7000, 8000, 10000, 12000]
    pt_seconds = 1.5 if quick else 3.0
    pt_repeats = 1 if quick else 2
    best, ramps = [], []
    for k in range(pt_repeats):
        r = passthrough_run(work, rates, pt_seconds, f"pass{k}")
        ramps.append(r)
        best.append(highest_lossless_rate(r["phases"]))
    if best:
        out["relay.max_passthrough_msgs_per_s"] = figure(best, "msg/s", ramps=ramps, seconds_per_rate=pt_seconds,
                                                         note="highest offered rate (msg/s into the relay) with "
                                                              "every packet delivered at it and below")
    else:
        out["relay.max_passthrough_msgs_per_s"] = null_figure("no pass-through run", unit="msg/s")
    return out
