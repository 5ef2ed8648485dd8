"""Recorder benchmark: the real ``recorder`` node (``-p keep_all:=true``) writing small messages to MCAP.

A load process publishes UavState (about 180 bytes serialized) round-robin
on 4 topics ``/bench/t<k>`` (reliable, keep-last 1000: with the graph's
keep-last 10 a 2.5 kHz topic has 4 ms of writer history, and a scheduling
stall on a busy machine overwrites unacknowledged samples before any
recorder could take them) at increasing total rates (a few seconds each);
the recorder records ``/bench``.  After it stops, the bag's messages are
counted per rate phase (the phase is encoded in each message's ``seq``).
``recorder.max_msgs_per_s``: the highest offered rate with every message in
the bag (and at every lower rate); ``recorder.ramp`` lists what the
generator achieved (one Python process; above its limit the offered rate is
what it managed).
"""

from __future__ import annotations

import json
import struct
import tempfile
import time
from pathlib import Path
from typing import Any

from .common import Processes, claim_domain, figure, highest_lossless_rate, python_command, ros2_run_command, ros_env

PHASE_BASE = 1_000_000_000


def session(work: Path, rates: list[int], seconds: float, tag: str) -> dict[str, Any]:
    from netuav_bag.rosbag2 import Rosbag2McapReader

    work.mkdir(parents=True, exist_ok=True)
    bag = work / f"{tag}_bag"
    with claim_domain() as domain, Processes() as procs:
        env = ros_env(domain)
        rec = procs.start(ros2_run_command("netuav_bag", "recorder", [
            "--ros-args", "-p", f"output:={bag}", "-p", "keep_all:=true", "-p", "topic_prefixes:=['/bench']"]),
            env, work / f"{tag}_recorder.log")
        time.sleep(1.0)
        pub_out = work / f"{tag}_pub.json"
        phases = ",".join(f"{r}:{seconds}" for r in rates)
        cmd = python_command("relay_load.py", "pub", "--topics", "flat:4", "--phases", phases,
                             "--pause", "0.5", "--depth", "1000", "--out", str(pub_out))
        pub = procs.start(cmd, env, work / f"{tag}_pub.log")
        pub.wait(timeout=len(rates) * (seconds + 0.5) + 60)
        if pub.returncode != 0:
            raise RuntimeError(f"generator failed: {(work / f'{tag}_pub.log').read_text()[-400:]}")
        time.sleep(1.0)
        procs.stop(rec, timeout=30)
        pubres = json.loads(pub_out.read_text())
    counts: dict[int, set] = {}
    for topic, data, _lt, _pt in Rosbag2McapReader(bag).messages():
        seq = struct.unpack_from("<Q", data, 28)[0]
        counts.setdefault(seq // PHASE_BASE, set()).add((topic, seq))
    out = []
    for i, ph in enumerate(pubres["phases"]):
        got = len(counts.get(i + 1, ()))
        out.append({"offered": ph["rate"], "achieved": ph["sent"] / ph["elapsed"], "sent": ph["sent"],
                    "in_bag": got, "lost": ph["sent"] - got})
    return {"phases": out}


def run(quick: bool, work: Path | None = None) -> dict[str, Any]:
    work = work or Path(tempfile.mkdtemp(prefix="netuav-bench-recorder-"))
    rates = [5000] if quick else [5000, 10000, 15000, 20000, 25000, 30000]
    seconds = 1.0 if quick else 3.0
    repeats = 1 if quick else 2
    best, ramps = [], []
    for k in range(repeats):
        r = session(work, rates, seconds, f"rec{k}")
        ramps.append(r["phases"])
        best.append(highest_lossless_rate(r["phases"]))
    return {"recorder.max_msgs_per_s": figure(best, "msg/s", ramps=ramps, seconds_per_rate=seconds,
                                              note="highest rate with every message in the bag, at it and below; "
                                                   "capped by what the generator achieved")}
