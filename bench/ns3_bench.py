"""ns-3 link benchmark: the in-process simulator and the graph with ns3 links.

``ns3.sim_realtime_factor.n<N>``: ``netuav_sim/config/ns3_step.yaml`` with
``n_uav`` N (positions as in ``sim_bench``), linear compensation, one episode
per repeat; the ns-3 import is paid before the first episode and not timed.
``ns3.relay_late_fraction.n10``: ``scripts/run_graph.sh --config ns3_step.yaml
--n-uav 10``; the fraction of the relay's ns-3 deliveries handed on more than
``netuav_netem.ns3_pump.LATE_AFTER_S`` after their release time (the relay's
closing log line).
"""

from __future__ import annotations

import os
import re
import subprocess
import tempfile
from pathlib import Path
from typing import Any

from .common import REPO, claim_domain, figure, null_figure, ros_env
from .sim_bench import realtime_factor
from .sim_bench import scenario as step_scenario

CONFIG = REPO / "netuav_sim" / "config" / "ns3_step.yaml"
NS = (2, 10)
_SUMMARY = re.compile(r"ns-3: (\d+) sent, (\d+) delivered \((\d+) late, max lag ([0-9.]+) ms\), (\d+) lost")


def scenario(n: int):
    from netuav_sim.scenario import Scenario

    base = Scenario.from_file(CONFIG)
    grid = step_scenario(n)
    return base.with_overrides(shared={"n_uav": n, "initial_positions": grid.shared["initial_positions"]},
                               ground={"compensation": "linear"})


def _relay_late(quick: bool, work: Path) -> dict[str, Any]:
    if quick:
        return {"ns3.relay_late_fraction.n10": null_figure("skipped in --quick (a graph run takes >= 60 s)",
                                                           unit="fraction")}
    duration = float(os.environ.get("NETUAV_BENCH_GRAPH_S", "30"))
    run_dir = work / "ns3_n10"
    with claim_domain() as domain:
        cmd = [str(REPO / "scripts" / "run_graph.sh"), "--config", str(CONFIG), "--n-uav", "10",
               "--duration", str(duration), "--out", str(run_dir)]
        proc = subprocess.run(cmd, env=ros_env(domain), capture_output=True, text=True, timeout=duration + 180,
                              start_new_session=True)
    log = run_dir / "logs" / "delay_relay.log"
    m = _SUMMARY.search(log.read_text()) if log.exists() else None
    if proc.returncode != 0 or m is None:
        return {"ns3.relay_late_fraction.n10": null_figure(
            f"run_graph.sh exit {proc.returncode}: {proc.stderr[-300:]}", unit="fraction")}
    sent, delivered, late, lag, lost = (float(x) for x in m.groups())
    return {"ns3.relay_late_fraction.n10": figure([late / delivered if delivered else float("nan")], "fraction",
                                                  duration_s=duration, sent=sent, delivered=delivered, lost=lost,
                                                  max_lag_ms=lag)}


def run(quick: bool, work: Path | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    work = work or Path(tempfile.mkdtemp(prefix="netuav-bench-ns3-"))
    if quick:
        for n in NS:
            out[f"ns3.sim_realtime_factor.n{n}"] = null_figure("skipped in --quick (the ns-3 import takes 11-30 s)",
                                                              unit="x real time")
    else:
        for n in NS:
            out[f"ns3.sim_realtime_factor.n{n}"] = realtime_factor(scenario, n, 20.0, 3)
    out.update(_relay_late(quick, work))
    return out
