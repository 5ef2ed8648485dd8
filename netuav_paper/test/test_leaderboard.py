"""The leaderboard: Fig. 2's protocol for any installed method, with the oracle's gap closed."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from netuav_paper.config import ExperimentConfig
from netuav_paper.leaderboard import leaderboard, leaderboard_tasks
from netuav_paper.runners import run_fig2
from netuav_paper.statistics import gap_closed
from netuav_paper.tables import leaderboard_table

CONFIG = replace(ExperimentConfig.quick(seeds=2), fig2_duration_s=12.0, fig2_train_episodes=1, budget=40)


def test_tasks_cover_the_reference_methods():
    tasks = leaderboard_tasks(["gp_residual"], CONFIG)
    assert tasks == [(s, m) for s in (1, 2) for m in ("gp_residual", "linear", "oracle")]
    assert {m for _s, m in leaderboard_tasks(None, CONFIG)} >= {"none", "batch", "model_predictor", "gp_residual"}


def test_rows_follow_fig2_and_measure_cost_and_samples():
    """The numbers are run_fig2's for the same seeds; gap closed is formed per seed from them."""
    s = leaderboard(["online", "gp_residual", "model_predictor"], CONFIG, params={"gp_residual": {"budget": 30}})
    fig2 = {m: [run_fig2(seed, m, CONFIG) for seed in CONFIG.seeds] for m in ("linear", "online", "oracle")}
    for method in ("linear", "online"):
        assert math.isclose(s[f"fig2.tracking_error_m.{method}"]["mean"],
                            float(np.mean([r["tracking_error_m"] for r in fig2[method]])), rel_tol=1e-12)
    # Gap closed is formed on the planner-state error, the quantity the oracle bounds.
    runs = {m: [r["planner_tracking_error_m"] for r in rows] for m, rows in fig2.items()}
    gaps = [gap_closed(lin, onl, orc) for lin, onl, orc in zip(runs["linear"], runs["online"], runs["oracle"])]
    assert math.isclose(s["fig2.gap_closed.online"]["mean"], float(np.nanmean(gaps)), rel_tol=1e-9)
    assert s["fig2.samples_kept.gp_residual"]["mean"] == 2 * 30  # its budget per UAV, filled by one 12 s episode
    assert s["fig2.samples_kept.model_predictor"]["mean"] == 0
    for method in ("online", "gp_residual", "model_predictor", "linear", "oracle"):
        assert s[f"fig2.tracking_error_m.{method}"]["n"] == 2 and s[f"fig2.fallbacks.{method}"]["mean"] == 0
        assert 0.0 < s[f"fig2.step_ms.{method}"]["mean"] < 1e3
    table = leaderboard_table(s)
    assert len(table) == 2 + 5 and any(row.startswith("| gp_residual |") for row in table)
