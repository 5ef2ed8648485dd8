"""ROS graph benchmark: ``scripts/run_graph.sh --n-uav N`` in real time, evaluated from its bag.

Deadline misses: for the ground station's ``/ground/diagnostics`` stamps and
every vehicle's ``/uav<i>/state`` stamps (one per control period T = 0.1 s),
a miss is a gap > 1.5 T between consecutive stamps; the first 3 s (start-up)
are skipped.  ``graph.deadline_miss_fraction.n<N>`` = misses / intervals,
all streams pooled.  Backlog: the relay's release lateness (DelayRecord
``actual - scheduled``) in the last third of the run minus the first third
(medians); growing if > 5 ms; ``graph.release_lateness_ms.n<N>``: that lateness over every
packet of the run (median and p99).  ``graph.realtime_ok.n<N>`` is 1 when the miss
fraction is < 1 % and there is no growing backlog, else 0.  The ``n10_bridge``
variant runs the same 10-UAV graph with ``--foxglove`` and a WebSocket client
subscribed to the topics of the shipped layout (netuav_bag/config/
foxglove_layout.json), as the Foxglove app would be, to show what the bridge
costs the graph.  ``n30`` and ``n50`` run 30 and 50 UAVs with ``--fleet``: every
vehicle a node of one ``netuav_vehicle fleet`` process on one executor; side by
side they show where real time ends on a 2-core machine (docs/design.md, "The fleet process").
"""

from __future__ import annotations

import os
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from .common import REPO, claim_domain, figure, null_figure, ros_env

NS = (2, 5, 10)
PERIOD = 0.1
SKIP_S = 3.0


def _gaps(stamps: list[float]) -> tuple[int, int]:
    s = np.sort(np.asarray(stamps))
    if s.size < 2:
        return 0, 0
    s = s[s >= s[0] + SKIP_S]
    d = np.diff(s)
    return int((d > 1.5 * PERIOD).sum()), int(d.size)


def evaluate(bag: Path, n: int) -> dict[str, Any]:
    from netuav_bag.rosbag2 import Rosbag2McapReader

    reader = Rosbag2McapReader(bag)
    streams: dict[str, list[float]] = {}
    late: list[tuple[float, float]] = []
    topics = ["/ground/diagnostics", "/netem/records"] + [f"/uav{i}/state" for i in range(1, n + 1)]
    for topic, msg, _log in reader.decoded(topics):
        if topic == "/netem/records":
            if not msg.dropped:
                t_s = msg.scheduled_release.sec + msg.scheduled_release.nanosec * 1e-9
                t_a = msg.actual_release.sec + msg.actual_release.nanosec * 1e-9
                late.append((t_s, (t_a - t_s) * 1e3))
        else:
            st = msg.header.stamp
            streams.setdefault(topic, []).append(st.sec + st.nanosec * 1e-9)
    misses = intervals = 0
    per_stream = {}
    for topic, stamps in streams.items():
        m, k = _gaps(stamps)
        misses += m
        intervals += k
        per_stream[topic] = m
    lat = np.array(late) if late else np.zeros((0, 2))
    growth = float("nan")
    if len(lat) > 30:
        lat = lat[np.argsort(lat[:, 0])]
        third = len(lat) // 3
        growth = float(np.median(lat[-third:, 1]) - np.median(lat[:third, 1]))
    return {"misses": misses, "intervals": intervals, "per_stream_misses": per_stream,
            "missing_streams": n + 1 - len(streams), "lateness_growth_ms": growth,
            "lateness_p99_ms": float(np.percentile(lat[:, 1], 99)) if len(lat) else float("nan"),
            "lateness_ms": lat[:, 1].tolist()}


LAYOUT = REPO / "netuav_bag" / "config" / "foxglove_layout.json"


def _watch(port: int, stop: threading.Event, seen: dict[str, int]) -> None:
    """The Foxglove app with the shipped layout: subscribe to its topics as they appear, read until ``stop``."""
    from support.foxglove_client import FoxgloveClient, layout_topics

    wanted = layout_topics(LAYOUT)

    deadline = time.monotonic() + 60
    while True:
        try:
            client = FoxgloveClient(f"ws://127.0.0.1:{port}").connect()
            break
        except OSError:
            if time.monotonic() > deadline or stop.is_set():
                return
            time.sleep(0.5)
    from websockets.exceptions import ConnectionClosed

    subscribed: set[str] = set()
    try:
        while not stop.is_set():
            client.pump(0.5)
            new = sorted((set(client.channels) & wanted) - subscribed)
            if new:
                client.subscribe(new)
                subscribed.update(new)
        client.close()
    except ConnectionClosed:  # the graph (and its bridge) stopped first
        pass
    seen["frames"] = len(client.frames)
    seen["topics"] = len(subscribed)


def _graph_run(n: int, run_dir: Path, duration: float, bridge: bool,
               fleet: bool = False) -> tuple[subprocess.CompletedProcess, dict]:
    seen: dict[str, int] = {}
    with claim_domain() as domain:
        cmd = [str(REPO / "scripts" / "run_graph.sh"), "--n-uav", str(n), "--duration", str(duration),
               "--out", str(run_dir)] + (["--fleet"] if fleet else [])
        stop = threading.Event()
        watcher = None
        if bridge:
            with socket.socket() as s:
                s.bind(("127.0.0.1", 0))
                port = s.getsockname()[1]
            cmd += ["--foxglove", str(port)]
            watcher = threading.Thread(target=_watch, args=(port, stop, seen))
            watcher.start()
        try:
            proc = subprocess.run(cmd, env=ros_env(domain), capture_output=True, text=True,
                                  timeout=duration + 120, start_new_session=True)
        finally:
            stop.set()
            if watcher is not None:
                watcher.join()
    return proc, seen


def run(quick: bool, work: Path | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    variants = [(n, f"n{n}", False, False) for n in NS] + [(10, "n10_bridge", True, False),
                                                     (30, "n30", False, True), (50, "n50", False, True)]
    if quick:
        for _n, tag, _bridge, _fleet in variants:
            for key in (f"graph.realtime_ok.{tag}", f"graph.deadline_miss_fraction.{tag}",
                        f"graph.release_lateness_ms.{tag}"):
                out[key] = null_figure("skipped in --quick (a graph run takes >= 30 s)", unit="")
        return out
    work = work or Path(tempfile.mkdtemp(prefix="netuav-bench-graph-"))
    duration = float(os.environ.get("NETUAV_BENCH_GRAPH_S", "30"))
    for n, tag, bridge, fleet in variants:
        run_dir = work / tag
        proc, seen = _graph_run(n, run_dir, duration, bridge, fleet)
        if proc.returncode != 0 or not (run_dir / "bag").exists() or (bridge and not seen.get("frames")):
            reason = f"run_graph.sh exit {proc.returncode}: {proc.stderr[-300:]}; client {seen}"
            out[f"graph.realtime_ok.{tag}"] = null_figure(reason, unit="")
            out[f"graph.deadline_miss_fraction.{tag}"] = null_figure(reason, unit="")
            out[f"graph.release_lateness_ms.{tag}"] = null_figure(reason, unit="ms")
            continue
        ev = evaluate(run_dir / "bag", n)
        out[f"graph.release_lateness_ms.{tag}"] = figure(ev.pop("lateness_ms"), "ms")
        frac = ev["misses"] / ev["intervals"] if ev["intervals"] else float("nan")
        growing = bool(ev["lateness_growth_ms"] > 5.0)
        ok = float(frac < 0.01 and not growing and ev["missing_streams"] == 0)
        extra = {"client": seen} if bridge else {}
        out[f"graph.deadline_miss_fraction.{tag}"] = figure([frac], "fraction", duration_s=duration, **ev, **extra)
        out[f"graph.realtime_ok.{tag}"] = figure([ok], "bool", backlog_growing=growing)
    return out
