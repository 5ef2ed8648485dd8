"""Lockstep benchmark: the graph on simulated time, every tick acknowledged.

``lockstep.rtf.n<N>`` (N = 2, 10, 50, 100): ``scripts/run_graph.sh --lockstep
--fleet --n-uav N`` on step.yaml (its online LS-SVR) for ``NETUAV_BENCH_GRAPH_S``
(default 30) simulated seconds: simulated seconds per wall second, from the
lockstep clock's ``lockstep.json`` (tick 0 to the last tick; start-up not
counted). ``lockstep.barrier_ms.n<N>`` (N = 2, 50): median wall time per tick
the barrier itself costs (the tick's wall time minus the longest work of each
phase). Each figure carries the run's ticks and each phase's median work
(``phase_work_ms``): where the time goes.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
from pathlib import Path
from typing import Any

from .common import REPO, claim_domain, figure, null_figure, ros_env

NS = (2, 10, 50, 100)
BARRIER_NS = (2, 50)


def _run(n: int, run_dir: Path, duration: float) -> tuple[dict[str, Any] | None, str]:
    with claim_domain() as domain:
        cmd = [str(REPO / "scripts" / "run_graph.sh"), "--lockstep", "--fleet", "--n-uav", str(n),
               "--duration", str(duration), "--out", str(run_dir)]
        proc = subprocess.run(cmd, env=ros_env(domain), capture_output=True, text=True,
                              timeout=duration * 20 + 300, start_new_session=True)
    stats = run_dir / "lockstep.json"
    if proc.returncode != 0 or not stats.exists():
        return None, f"run_graph.sh exit {proc.returncode}: {proc.stderr[-300:]}"
    return json.loads(stats.read_text()), ""


def run(quick: bool, work: Path | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    keys = [f"lockstep.rtf.n{n}" for n in NS] + [f"lockstep.barrier_ms.n{n}" for n in BARRIER_NS]
    if quick:
        return {key: null_figure("skipped in --quick (a lockstep graph run takes >= 20 s)", unit="")
                for key in keys}
    work = work or Path(tempfile.mkdtemp(prefix="netuav-bench-lockstep-"))
    duration = float(os.environ.get("NETUAV_BENCH_GRAPH_S", "30"))
    for n in NS:
        stats, reason = _run(n, work / f"n{n}", duration)
        if stats is None:
            out[f"lockstep.rtf.n{n}"] = null_figure(reason, unit="x real time")
            if n in BARRIER_NS:
                out[f"lockstep.barrier_ms.n{n}"] = null_figure(reason, unit="ms")
            continue
        extra = {"ticks": stats["ticks"], "sim_s": stats["sim_s"], "wall_s": stats["wall_s"],
                 "phase_work_ms": stats["phase_work_ms_median"]}
        out[f"lockstep.rtf.n{n}"] = figure([stats["rtf"]], "x real time", **extra)
        if n in BARRIER_NS:
            out[f"lockstep.barrier_ms.n{n}"] = figure([stats["barrier_ms_median"]], "ms",
                                                      max_ms=stats["barrier_ms_max"], ticks=stats["ticks"])
    return out
