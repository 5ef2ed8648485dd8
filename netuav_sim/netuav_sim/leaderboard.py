"""Every installed compensation method through Fig. 2's protocol, judged by the same numbers.

Per (seed, method), as :func:`netuav_sim.experiments.run_fig2` does for the
paper's modes: the waypoint scenario of
:func:`~netuav_sim.experiments.base_scenario` (downlink N(2.5, 0.2), uplink
N(0.7, 0.2)), ``fig2_train_episodes`` training episodes of
``fig2_duration_s`` if the method learns (each followed by its episode
training), then the test episode at episode index ``test_episode`` (common
random numbers: every method sees the same delays) with learning off.

A row per method (:func:`summarize_leaderboard`):

``tracking_error_m``
    test tracking error, mean and 95 % t interval over seeds (m).
``gap_closed``
    per seed ``(e_linear - e_method) / (e_linear - e_oracle)`` on that test
    episode, mean and 95 % interval (0 is linear, 1 the oracle bound).
``step_ms``
    the method's wall time per control step, fleet-wide (every UAV's
    estimate plus the learning after the step), median over every step of
    the run (training and test), then the mean over seeds, ms.
``episode_update_s``
    mean wall time of one episode training (0 without), s.
``samples_kept``
    samples the method holds after training, summed over UAVs, mean over seeds.

``python3 -m netuav_sim.leaderboard [--quick] [--seeds N] [--methods a,b] [--out FILE.json]``
prints the table (markdown) of every installed method.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from netuav_ground.estimators import installed_estimators

from .experiments import ExperimentConfig, base_scenario
from .simulator import EpisodeResult, Simulator
from .statistics import gap_closed, mean_ci

__all__ = ["REFERENCE_METHODS", "leaderboard", "leaderboard_tasks", "run_method", "summarize_leaderboard",
           "format_leaderboard", "main"]

#: Every leaderboard also runs these: the gap closed is measured between them.
REFERENCE_METHODS = ("linear", "oracle")


def leaderboard_tasks(methods: Sequence[str] | None, config: ExperimentConfig) -> list[tuple[int, str]]:
    """``(seed, method)`` pairs: ``methods`` (default every installed one) plus linear and oracle."""
    chosen = list(installed_estimators() if methods is None else methods)
    chosen += [m for m in REFERENCE_METHODS if m not in chosen]
    return [(seed, m) for seed in config.seeds for m in chosen]


def run_method(seed: int, method: str, config: ExperimentConfig,
               params: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Train (if the method learns) and test one method on Fig. 2's scenario of ``seed``.

    ``params`` are the method's own parameters (``estimator.<key>`` without the prefix).
    """
    scenario = base_scenario(seed, "waypoints", method, config)
    if params:
        scenario = scenario.with_overrides(ground={f"estimator.{k}": v for k, v in params.items()})
    sim = Simulator(scenario)
    learns = sim.ground.estimators[0].uses_learner
    runs: list[EpisodeResult] = []
    updates: list[float] = []
    for _ in range(config.fig2_train_episodes if learns else 0):
        runs.append(sim.run_episode(config.fig2_duration_s))
        t0 = time.perf_counter()
        sim.end_episode()
        updates.append(time.perf_counter() - t0)
    sim.episode = config.test_episode
    sim.ground.learning = False
    try:
        test = sim.run_episode(config.fig2_duration_s)
    finally:
        sim.ground.learning = True
    step_s = np.concatenate([r.estimator_time_s for r in [*runs, test]])
    return {"seed": seed, "method": method, "tracking_error_m": test.tracking_error(),
            "step_ms": float(np.median(step_s[np.isfinite(step_s)]) * 1e3),
            "episode_update_s": float(np.mean(updates)) if updates else 0.0,
            "samples_kept": int(sim.ground.learner_samples), "learns": bool(learns),
            "fallbacks": int(sim.ground.estimator_fallbacks)}


def summarize_leaderboard(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per method (in the order first seen) from :func:`run_method` results."""
    by: dict[str, dict[int, dict[str, Any]]] = {}
    for r in results:
        by.setdefault(r["method"], {})[r["seed"]] = r
    linear, oracle = by.get("linear", {}), by.get("oracle", {})
    rows = []
    for method, seeds in by.items():
        ordered = [seeds[s] for s in sorted(seeds)]
        gaps = [gap_closed(linear[s]["tracking_error_m"], r["tracking_error_m"], oracle[s]["tracking_error_m"])
                for s, r in sorted(seeds.items()) if s in linear and s in oracle]
        rows.append({"method": method, "n_seeds": len(ordered),
                     "tracking_error_m": mean_ci([r["tracking_error_m"] for r in ordered]),
                     "gap_closed": mean_ci(gaps),
                     "step_ms": float(np.mean([r["step_ms"] for r in ordered])),
                     "episode_update_s": float(np.mean([r["episode_update_s"] for r in ordered])),
                     "samples_kept": float(np.mean([r["samples_kept"] for r in ordered])),
                     "fallbacks": int(sum(r["fallbacks"] for r in ordered))})
    return rows


def leaderboard(methods: Sequence[str] | None = None, config: ExperimentConfig | None = None,
                params: Mapping[str, Mapping[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Run every task in this process and summarise (see the module docstring for the columns).

    ``params`` maps a method name to its own parameters.
    """
    cfg = config or ExperimentConfig()
    results = [run_method(seed, m, cfg, (params or {}).get(m)) for seed, m in leaderboard_tasks(methods, cfg)]
    return summarize_leaderboard(results)


def _ci(stat: Mapping[str, Any], digits: int) -> str:
    lo, hi = stat["ci95"]
    return f"{stat['mean']:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def format_leaderboard(rows: Sequence[Mapping[str, Any]]) -> str:
    """A markdown table of :func:`summarize_leaderboard` rows."""
    lines = ["| method | tracking error [m] (95 % CI) | gap closed (95 % CI) | cost per step [ms] | "
             "episode update [s] | samples kept | fallbacks |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['method']} | {_ci(r['tracking_error_m'], 3)} | {_ci(r['gap_closed'], 2)} | "
                     f"{r['step_ms']:.2f} | {r['episode_update_s']:.3f} | {r['samples_kept']:.0f} | {r['fallbacks']} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the leaderboard in this process and print it."""
    parser = argparse.ArgumentParser(description="every installed compensation method through Fig. 2's protocol")
    parser.add_argument("--quick", action="store_true", help="ExperimentConfig.quick (short episodes)")
    parser.add_argument("--seeds", type=int, default=None, help="seeds 1..N (default: 5, quick: 2)")
    parser.add_argument("--methods", default="", help="comma-separated (default: every installed method)")
    parser.add_argument("--out", type=Path, default=None, help="also write the rows as JSON here")
    args = parser.parse_args(argv)
    config = ExperimentConfig.quick(args.seeds or 2) if args.quick else ExperimentConfig.full(args.seeds or 5)
    t0 = time.perf_counter()
    rows = leaderboard([m for m in args.methods.split(",") if m] or None, config)
    print(format_leaderboard(rows))
    print(f"\n{len(config.seeds)} seeds, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    if args.out is not None:
        args.out.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
