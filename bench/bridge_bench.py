"""Foxglove bridge benchmark: the real ``foxglove_bridge`` node, a load process, a protocol client.

The load process (relay_load.py ``pub --topics flat:4``) publishes UavState
round-robin on ``/bench/t0..3``; the bridge forwards ``/bench``; a client
written from the protocol spec (tests/support/foxglove_client.py) subscribes
to the four channels and notes each frame's arrival time.

* ``bridge.added_latency_ms.p50`` / ``.p99``: at 200 msg/s (the relay
  benchmark's 10 UAVs x 2 directions x 10 Hz), the client's receive time
  minus the frame's log time, which the bridge takes when its DDS callback
  gets the message (both ``time.time_ns()`` on this machine): what the bridge
  and its WebSocket add after DDS.  Per-run percentiles; median / p99 over
  repeated runs.
* ``bridge.max_msgs_per_s``: offered rate ramped; the highest rate at which
  the client received every message (and at every lower rate), capped by
  what the generator achieved.
"""

from __future__ import annotations

import json
import socket
import struct
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from .common import Processes, claim_domain, figure, highest_lossless_rate, python_command, ros2_run_command, ros_env

PHASE_BASE = 1_000_000_000
TOPICS = [f"/bench/t{k}" for k in range(4)]
LATENCY_RATE = 200


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def session(work: Path, phases: list[tuple[int, float]], tag: str) -> dict[str, Any]:
    from support.foxglove_client import FoxgloveClient

    work.mkdir(parents=True, exist_ok=True)
    port = _free_port()
    with claim_domain() as domain, Processes() as procs:
        env = ros_env(domain)
        log = work / f"{tag}_bridge.log"
        bridge = procs.start(ros2_run_command("netuav_bag", "foxglove_bridge", [
            "--ros-args", "-p", f"port:={port}", "-p", "topic_prefixes:=['/bench']"]), env, log)
        deadline = time.monotonic() + 60
        while not (log.exists() and "listening on" in log.read_text()):
            if time.monotonic() > deadline or bridge.poll() is not None:
                raise RuntimeError(f"bridge did not start: {log.read_text()[-400:] if log.exists() else ''}")
            time.sleep(0.1)
        client = FoxgloveClient(f"ws://127.0.0.1:{port}").connect()
        pub_out = work / f"{tag}_pub.json"
        spec = ",".join(f"{r}:{s}" for r, s in [(20, 2.0), *phases])  # phase 1 warms up, uncounted
        pub = procs.start(python_command("relay_load.py", "pub", "--topics", "flat:4", "--phases", spec,
                                         "--pause", "1", "--depth", "1000", "--out", str(pub_out)),
                          env, work / f"{tag}_pub.log")
        if not client.wait_for_channels(TOPICS, 30.0):
            raise RuntimeError(f"channels not advertised: {sorted(client.channels)}")
        client.subscribe(TOPICS)
        done = threading.Event()

        def read() -> None:
            while not done.is_set():
                client.pump(0.2)

        reader = threading.Thread(target=read)
        reader.start()
        pub.wait(timeout=sum(s + 1 for _r, s in phases) + 90)
        time.sleep(1.0)
        done.set()
        reader.join()
        client.close()
        if pub.returncode != 0:
            raise RuntimeError(f"generator failed: {(work / f'{tag}_pub.log').read_text()[-400:]}")
        pubres = json.loads(pub_out.read_text())
    per_phase: dict[int, dict[tuple[str, int], float]] = {}
    for f in client.frames:
        seq = struct.unpack_from("<Q", f.payload, 28)[0]
        per_phase.setdefault(seq // PHASE_BASE, {})[(f.topic, seq)] = (f.received_ns - f.log_time) * 1e-6
    out = []
    for i, ph in enumerate(pubres["phases"][1:], start=2):
        got = per_phase.get(i, {})
        lat = np.array(list(got.values())) if got else np.array([np.nan])
        out.append({"offered": ph["rate"], "achieved": ph["sent"] / ph["elapsed"], "sent": ph["sent"],
                    "received": len(got), "lost": ph["sent"] - len(got),
                    "latency_ms_p50": float(np.median(lat)), "latency_ms_p99": float(np.percentile(lat, 99))})
    return {"phases": out}


def run(quick: bool, work: Path | None = None) -> dict[str, Any]:
    work = work or Path(tempfile.mkdtemp(prefix="netuav-bench-bridge-"))
    rates = [1000] if quick else [1000, 2000, 4000, 6000, 8000, 10000]
    seconds = 1.0 if quick else 3.0
    repeats = 1 if quick else 3
    p50, p99, best, ramps = [], [], [], []
    for k in range(repeats):
        r = session(work, [(LATENCY_RATE, 2.0 if quick else 10.0), *((x, seconds) for x in rates)], f"b{k}")
        latency, *ramp = r["phases"]
        p50.append(latency["latency_ms_p50"])
        p99.append(latency["latency_ms_p99"])
        ramps.append(r["phases"])
        best.append(highest_lossless_rate(ramp))
    note = f"{LATENCY_RATE} msg/s on 4 topics; client receive time - bridge log time (its DDS callback)"
    return {
        "bridge.added_latency_ms.p50": figure(p50, "ms", note=note),
        "bridge.added_latency_ms.p99": figure(p99, "ms", note=note),
        "bridge.max_msgs_per_s": figure(best, "msg/s", ramps=ramps, seconds_per_rate=seconds,
                                        note="highest rate with every message at the client, at it and below; "
                                             "capped by what the generator achieved"),
    }
