"""The report's ns-3 experiment (run_ns3_cell) on a tiny cell, its summary, table and finding."""

from __future__ import annotations

from dataclasses import replace

import pytest

from netuav_paper.claims import ns3_findings
from netuav_paper.config import ExperimentConfig
from netuav_paper.runners import run_ns3_cell
from netuav_paper.summary import summarize
from netuav_paper.tables import ns3_table


def test_map_cell_under_ns3_runs_every_mode_and_reports():
    """The report's ns-3 experiment on a tiny cell: same seed, same numbers; the summary and table follow."""
    config = replace(ExperimentConfig.quick(1), map_duration_s=6.0, map_train_episodes=1, budget=20,
                     ns3_cells=("20/2",), ns3_seeds=1)
    a, b = run_ns3_cell(1, "20/2", config), run_ns3_cell(1, "20/2", config)
    assert a == b
    assert set(a["tracking_error_m"]) == {"linear", "oracle", "batch", "online"}
    assert 0.9 < a["downlink_delivered"] <= 1.0 and 0.0 < a["downlink_delay_mean_s"] < 0.05
    # The observation of a tick arrives after that tick's step: it is used one control period old, or older,
    # except at the first step, where the known start state stands in at age 0.
    ticks = round(config.map_duration_s / 0.1)
    assert a["observation_age_mean_s"] >= 0.1 * (ticks - 1) / ticks - 1e-9
    summary = summarize([{**a, "experiment": "ns3", "seed": 1, "variant": "20/2"}], config)
    assert summary["ns3.downlink_delivered.20.n2"]["mean"] == a["downlink_delivered"]
    assert summary["ns3.paired_minus_linear_m.online.20.n2"]["mean"] == pytest.approx(
        a["planner_tracking_error_m"]["online"] - a["planner_tracking_error_m"]["linear"])
    table = ns3_table(summary, config.to_dict())
    assert len(table) == 3 and "20 m away, 2 UAVs" in table[2]
    assert len(ns3_findings(summary, config.to_dict())) == 1
