"""The leaderboard: Fig. 2's protocol for any installed method, with the oracle's gap closed."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from netuav_sim.experiments import ExperimentConfig, run_fig2
from netuav_sim.leaderboard import leaderboard, leaderboard_tasks

CONFIG = replace(ExperimentConfig.quick(seeds=2), fig2_duration_s=12.0, fig2_train_episodes=1, budget=40)


def test_tasks_cover_the_reference_methods():
    tasks = leaderboard_tasks(["gp_residual"], CONFIG)
    assert tasks == [(s, m) for s in (1, 2) for m in ("gp_residual", "linear", "oracle")]
    assert {m for _s, m in leaderboard_tasks(None, CONFIG)} >= {"none", "batch", "model_predictor", "gp_residual"}


def test_rows_follow_fig2_and_measure_cost_and_samples():
    """Linear and online rows equal run_fig2's numbers for the same seeds; the gap is 0 at linear, 1 at oracle."""
    rows = {r["method"]: r for r in leaderboard(["online", "gp_residual", "model_predictor"], CONFIG,
                                                params={"gp_residual": {"budget": 30}})}
    assert list(rows) == ["online", "gp_residual", "model_predictor", "linear", "oracle"]
    for method in ("linear", "online"):
        fig2 = [run_fig2(seed, method, CONFIG)["tracking_error_m"] for seed in CONFIG.seeds]
        assert math.isclose(rows[method]["tracking_error_m"]["mean"], float(np.mean(fig2)), rel_tol=1e-12)
    assert rows["linear"]["gap_closed"]["mean"] == 0.0 and rows["oracle"]["gap_closed"]["mean"] == 1.0
    assert rows["gp_residual"]["samples_kept"] == 2 * 30  # its budget per UAV, filled by one 12 s episode
    assert rows["model_predictor"]["samples_kept"] == 0 and rows["model_predictor"]["episode_update_s"] == 0.0
    assert rows["gp_residual"]["episode_update_s"] > 0.0
    for row in rows.values():
        assert row["n_seeds"] == 2 and row["fallbacks"] == 0
        assert 0.0 < row["step_ms"] < 1e3
        assert len(row["gap_closed"]["ci95"]) == 2
