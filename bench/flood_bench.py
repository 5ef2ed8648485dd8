"""Flood benchmark: resident memory of the relay and the ground station while one UAV's state is flooded.

``scripts/run_graph.sh`` (step.yaml, 2 UAVs, linear compensation, 30 s)
runs while a separate process (``tests/support/flood.py``, unpaced: as fast
as one Python process publishes here) floods ``/uav1/state`` with valid
``UavState`` messages for 10 s, from 8 s after the ground station started.
VmRSS of both nodes is sampled every 0.5 s from /proc.

* ``flood.rate_msgs_per_s``: the rate the flooding process reached.
* ``flood.rss_growth_mib.delay_relay`` / ``.ground_station``: the most RSS
  during the flood (and 2 s after) minus the last sample before it.

One run per figure (``--quick``: not run, null with the reason).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from .common import REPO, claim_domain, figure, null_figure, ros_env

sys.path.insert(0, str(REPO / "tests"))
from support.procstat import RssSampler  # noqa: E402

FLOOD_S = 10.0
NODES = ["delay_relay", "ground_station"]
KEYS = ["flood.rate_msgs_per_s", *(f"flood.rss_growth_mib.{n}" for n in NODES)]


def run(quick: bool, work: Path) -> dict[str, Any]:
    if quick:
        return {k: null_figure("not run in --quick (a 30 s graph run)") for k in KEYS}
    work.mkdir(parents=True, exist_ok=True)
    out = work / "run"
    with claim_domain() as domain:
        env = ros_env(domain)
        graph = subprocess.Popen([str(REPO / "scripts" / "run_graph.sh"), "--mode", "linear", "--duration", "30",
                                  "--out", str(out)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                 start_new_session=True)
        try:
            with RssSampler(graph.pid, NODES) as rss:
                ground_log = out / "logs" / "ground_station.log"
                deadline = time.monotonic() + 90
                while time.monotonic() < deadline and not (
                        ground_log.is_file() and "ground station:" in ground_log.read_text(errors="replace")):
                    time.sleep(0.2)
                time.sleep(8.0)
                t0 = time.monotonic()
                flood = subprocess.run([sys.executable, str(REPO / "tests" / "support" / "flood.py"), "/uav1/state",
                                        "netuav_msgs/msg/UavState", '{"uav_id": 1, "header.stamp": "$now"}',
                                        str(FLOOD_S)], env=env, capture_output=True, text=True, timeout=FLOOD_S + 60)
                t1 = time.monotonic()
                time.sleep(2.0)
            graph.wait(timeout=150)
        finally:
            if graph.poll() is None:
                os.killpg(graph.pid, signal.SIGINT)
                graph.wait(timeout=60)
    line = next((x for x in flood.stdout.splitlines() if " msg/s" in x), "")
    if not line:
        return {k: null_figure(f"flood process failed: {flood.stderr[-300:]}") for k in KEYS}
    rate = float(line.split("(")[1].split()[0])
    results: dict[str, Any] = {"flood.rate_msgs_per_s": figure([rate], "msg/s", note=line)}
    for name in NODES:
        try:
            before, most, growth = rss.growth_mib(name, t0, t1 + 2.0)
        except ValueError as exc:
            results[f"flood.rss_growth_mib.{name}"] = null_figure(str(exc), unit="MiB")
            continue
        results[f"flood.rss_growth_mib.{name}"] = figure([growth], "MiB", before_mib=round(before, 1),
                                                         max_during_mib=round(most, 1))
    return results
