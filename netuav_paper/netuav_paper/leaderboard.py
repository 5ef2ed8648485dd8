"""The leaderboard on its own: chosen compensation methods through Fig. 2's protocol.

``scripts/reproduce.sh`` puts every installed method on the leaderboard
(Fig. 2, Fig. 3 and the map; the report's "Leaderboard" section). This is
the quick way for a method's author: only Fig. 2, only the methods named
(plus linear and oracle, between which the gap closed is measured), with
the method's own parameters if given, in this process. The runs are
:func:`netuav_paper.runners.run_fig2`'s and the numbers its summary's
(``fig2.tracking_error_m.<method>``, ``fig2.gap_closed.<method>``,
``fig2.step_ms.<method>``, ``fig2.samples_kept.<method>``,
``fig2.fallbacks.<method>``), so they equal the full report's for the same
seeds.

``python3 -m netuav_paper.leaderboard [--quick] [--seeds N] [--methods a,b] [--params JSON] [--out FILE.json]``
prints the table (markdown).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from netuav_ground.estimators import installed_estimators

from .config import REFERENCE_MODES, ExperimentConfig
from .runners import run_fig2
from .summary import summarize
from .tables import leaderboard_table

__all__ = ["leaderboard_tasks", "leaderboard", "main"]


def leaderboard_tasks(methods: Sequence[str] | None, config: ExperimentConfig) -> list[tuple[int, str]]:
    """``(seed, method)`` pairs: ``methods`` (default every installed one) plus linear and oracle."""
    chosen = list(installed_estimators() if methods is None else methods)
    chosen += [m for m in REFERENCE_MODES if m not in chosen]
    return [(seed, m) for seed in config.seeds for m in chosen]


def leaderboard(methods: Sequence[str] | None = None, config: ExperimentConfig | None = None,
                params: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """Run the tasks in this process; the Fig. 2 summary (flat keys, as in ``summary.json``).

    ``params`` maps a method name to its own parameters.
    """
    cfg = config or ExperimentConfig()
    results = [{**run_fig2(seed, m, cfg, (params or {}).get(m)), "experiment": "fig2", "seed": seed, "variant": m}
               for seed, m in leaderboard_tasks(methods, cfg)]
    return summarize(results, cfg)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the leaderboard in this process and print it."""
    parser = argparse.ArgumentParser(description="chosen compensation methods through Fig. 2's protocol")
    parser.add_argument("--quick", action="store_true", help="ExperimentConfig.quick (short episodes)")
    parser.add_argument("--seeds", type=int, default=None, help="seeds 1..N (default: 5, quick: 2)")
    parser.add_argument("--methods", default="", help="comma-separated (default: every installed method)")
    parser.add_argument("--params", default="{}",
                        help='methods\' own parameters, JSON: {"gp_residual": {"budget": 100}}')
    parser.add_argument("--out", type=Path, default=None, help="also write the summary as JSON here")
    args = parser.parse_args(argv)
    try:
        params = json.loads(args.params)
    except json.JSONDecodeError as exc:
        parser.error(f"--params is not JSON: {exc}")
    config = ExperimentConfig.quick(args.seeds or 2) if args.quick else ExperimentConfig.full(args.seeds or 5)
    t0 = time.perf_counter()
    summary = leaderboard([m for m in args.methods.split(",") if m] or None, config, params)
    print("\n".join(leaderboard_table(summary)))
    print(f"\n{len(config.seeds)} seeds, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    if args.out is not None:
        args.out.write_text(json.dumps(summary, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
