"""Fig. 2's waypoint task under the ns-3 802.11 channel, beside the paper's Gaussian delays.

For every condition (Gaussian: the paper's uplink N(0.7, 0.2), downlink
N(2.5, 0.2); ns-3: the ground station at a distance from the UAVs' start,
with a fleet size), compensation mode and seed: train the learning modes
for ``train_episodes`` episodes, then one test episode at the common test
episode index, as :func:`netuav_sim.experiments.run_fig2` does. Reported:
the test tracking error, mean +- std and a 95 % t-interval over seeds, and
the realized delays and delivered fraction of the links.

Usage::

    python -m netuav_sim.ns3_study [--quick] [--seeds N] [--out DIR]

The ns-3 import is paid once (this process runs every episode).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from .experiments import ExperimentConfig, base_scenario
from .scenario import Scenario
from .simulator import Simulator

__all__ = ["Condition", "CONDITIONS", "MODES", "ns3_scenario", "run_condition", "main"]

MODES = ("none", "linear", "online")


@dataclass(frozen=True)
class Condition:
    """A link condition: the paper's Gaussian delays, or ns-3 at ``distance_m`` with ``n_uav`` UAVs."""

    name: str
    n_uav: int = 2
    distance_m: float | None = None  # None: Gaussian


CONDITIONS = (
    Condition("gaussian"),
    Condition("ns3_10m", 2, 10.0),
    Condition("ns3_40m", 2, 40.0),
    Condition("ns3_55m", 2, 55.0),
    Condition("ns3_10m_n10", 10, 10.0),
)


def ns3_scenario(seed: int, mode: str, condition: Condition, config: ExperimentConfig) -> Scenario:
    """The Fig. 2 scenario, with ns-3 links when ``condition`` has a distance."""
    base = base_scenario(seed, "waypoints", mode, config)
    n = condition.n_uav
    positions = [float(v) for i in range(n) for v in (i % 5 * 0.5, i // 5 * 0.5)]
    overrides: dict[str, dict[str, Any]] = {"shared": {"n_uav": n}, "vehicle": {"initial_positions": positions}}
    if condition.distance_m is not None:
        overrides["relay"] = {"uplink.delay.type": "ns3", "downlink.delay.type": "ns3",
                              "ns3.ground_position": [-float(condition.distance_m), 0.0, 1.5]}
    return base.with_overrides(**overrides)


def run_condition(seed: int, mode: str, condition: Condition, config: ExperimentConfig) -> dict[str, Any]:
    """Train (learning modes), then test; the test episode's error and link figures."""
    sim = Simulator(ns3_scenario(seed, mode, condition, config))
    if mode in ("batch", "online"):
        for _ in range(config.fig2_train_episodes):
            sim.run_episode(config.fig2_duration_s)
            sim.end_episode()
    sim.episode = config.test_episode
    result = sim.run_episode(config.fig2_duration_s)
    sent = len(result.times) * condition.n_uav
    down = np.concatenate([np.asarray(d, dtype=float) for d in result.downlink_delays])
    up = np.concatenate([np.asarray(d, dtype=float) for d in result.uplink_delays])
    return {"condition": condition.name, "mode": mode, "seed": seed, "tracking_error_m": result.tracking_error(),
            "downlink_mean_s": float(down.mean()) if down.size else math.nan,
            "uplink_mean_s": float(up.mean()) if up.size else math.nan,
            "downlink_p99_s": float(np.percentile(down, 99)) if down.size else math.nan,
            "downlink_delivered": float(down.size / sent), "wall_s": result.wall_time_s}


def interval(values: Sequence[float]) -> dict[str, float]:
    """Mean, std and the 95 % t-interval half-width over seeds."""
    v = np.asarray(values, dtype=float)
    half = float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else math.nan, "ci95": half,
            "n": int(len(v))}


def summarize(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per (condition, mode): intervals of the error and the links' figures; gain of online over linear."""
    out: dict[str, dict[str, Any]] = {}
    for c in dict.fromkeys(r["condition"] for r in rows):
        entry: dict[str, Any] = {}
        for m in dict.fromkeys(r["mode"] for r in rows if r["condition"] == c):
            sel = [r for r in rows if r["condition"] == c and r["mode"] == m]
            entry[m] = {k: interval([r[k] for r in sel]) for k in
                        ("tracking_error_m", "downlink_mean_s", "downlink_p99_s", "downlink_delivered")}
        lin = {r["seed"]: r["tracking_error_m"] for r in rows if r["condition"] == c and r["mode"] == "linear"}
        onl = {r["seed"]: r["tracking_error_m"] for r in rows if r["condition"] == c and r["mode"] == "online"}
        paired = [(lin[s] - onl[s]) / lin[s] for s in lin if s in onl]
        if paired:
            entry["online_gain_over_linear"] = interval(paired)
        out[c] = entry
    return out


def markdown(summary: dict[str, dict[str, Any]]) -> str:
    """The results table (error mean +- 95 % half-width over seeds)."""
    lines = ["| condition | downlink delay mean / p99 [ms] | delivered | none [m] | linear [m] | online [m] | "
             "online vs linear |", "|---|---|---|---|---|---|---|"]
    for c, e in summary.items():
        ref = e.get("linear") or next(iter(v for k, v in e.items() if k in MODES))
        cells = [f"{e[m]['tracking_error_m']['mean']:.3f} +- {e[m]['tracking_error_m']['ci95']:.3f}"
                 if m in e else "-" for m in MODES]
        gain = e.get("online_gain_over_linear")
        g = f"{100 * gain['mean']:+.1f} % +- {100 * gain['ci95']:.1f}" if gain else "-"
        lines.append(f"| {c} | {1e3 * ref['downlink_mean_s']['mean']:.1f} / {1e3 * ref['downlink_p99_s']['mean']:.1f}"
                     f" | {ref['downlink_delivered']['mean']:.3f} | " + " | ".join(cells) + f" | {g} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="ns3_study", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="20 s episodes, 2 training episodes")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--conditions", default=",".join(c.name for c in CONDITIONS))
    ap.add_argument("--out", type=Path, default=Path("results/ns3_study"))
    args = ap.parse_args(argv)
    config = ExperimentConfig.quick(args.seeds) if args.quick else ExperimentConfig.full(args.seeds)
    wanted = args.conditions.split(",")
    unknown = set(wanted) - {c.name for c in CONDITIONS}
    if unknown:
        print(f"ns3_study: unknown condition(s) {sorted(unknown)}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    start = time.perf_counter()
    for condition in (c for c in CONDITIONS if c.name in wanted):
        for mode in MODES:
            for seed in config.seeds:
                rows.append(run_condition(seed, mode, condition, config))
                print(f"{condition.name} {mode} seed {seed}: {rows[-1]['tracking_error_m']:.3f} m "
                      f"({time.perf_counter() - start:.0f} s)", flush=True)
    summary = summarize(rows)
    (args.out / "ns3_study.json").write_text(json.dumps({"config": config.to_dict(), "rows": rows,
                                                         "summary": summary}, indent=1))
    table = markdown(summary)
    (args.out / "ns3_study.md").write_text(table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
