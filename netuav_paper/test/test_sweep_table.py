"""The results table (streamed rows, resume), the progress bar and the study report (ROS-free)."""

from __future__ import annotations

import csv
import io
import json
import math

import pytest

from netuav_paper.sweep.report import write_study_report
from netuav_paper.sweep.runner import ProgressBar
from netuav_paper.sweep.study import parse_study
from netuav_paper.sweep.table import ResultsTable, read_table


def _rows(path):
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_rows_stream_and_resume_skips_done(tmp_path):
    """Rows stream to csv and json and resume skips the succeeded."""
    table = ResultsTable(tmp_path, ["delay", "mode", "seed"], resume=False)
    table.add("k1", "a", {"delay": 0.5, "mode": "linear", "seed": 1}, "", {"err_m": 1.25, "ok": True},
              {"err_m": 1.25, "series": [1, 2]})
    # Each row is on disk as soon as it is added (a killed study keeps it).
    assert [r["task_key"] for r in _rows(tmp_path / "results.csv")] == ["k1"]
    assert json.loads((tmp_path / "tasks" / "k1.json").read_text())["result"]["series"] == [1, 2]
    table.add("k2", "b", {"delay": 1.5, "mode": "linear", "seed": 1}, "ValueError: boom", {}, {"traceback": "tb"})
    table.add("k3", "c", {"delay": 1.5, "mode": "online", "seed": 1}, "", {"err_m": math.nan, "extra": 2}, {})
    columns, rows = read_table(tmp_path / "results.csv")
    assert columns == ["task_key", "label", "delay", "mode", "seed", "error", "err_m", "ok", "extra"]
    assert [(r["task_key"], r["error"], r["err_m"]) for r in rows] == [
        ("k1", "", "1.25"), ("k2", "ValueError: boom", ""), ("k3", "", "nan")]
    assert float(rows[0]["err_m"]) == 1.25 and rows[0]["delay"] == "0.5"
    with pytest.raises(FileExistsError, match="--resume"):
        ResultsTable(tmp_path, ["delay", "mode", "seed"], resume=False)
    again = ResultsTable(tmp_path, ["delay", "mode", "seed"], resume=True, keep={"k1", "k2", "k3"})
    assert again.done_keys() == {"k1", "k3"}
    assert again.result("k1") == {"err_m": 1.25, "series": [1, 2]} and again.result("k2") is None
    # The failed task reruns; its row is replaced, not repeated.
    again.add("k2", "b", {"delay": 1.5, "mode": "linear", "seed": 1}, "", {"err_m": 2.0}, {"err_m": 2.0})
    rows = _rows(tmp_path / "results.csv")
    assert [(r["task_key"], r["error"], r["err_m"]) for r in rows] == [("k1", "", "1.25"), ("k2", "", "2.0"),
                                                                        ("k3", "", "nan")]
    # Rows of tasks the study no longer has (another code digest) leave the table.
    third = ResultsTable(tmp_path, ["delay", "mode", "seed"], resume=True, keep={"k1"})
    assert third.dropped == 2 and [r["task_key"] for r in _rows(tmp_path / "results.csv")] == ["k1"]


def test_progress_bar_counts_failed_running_and_eta():
    stream = io.StringIO()
    bar = ProgressBar(4, stream, width=8)
    bar.update("fig2 online seed 3", failed=False, running=2)
    bar.update("fig2 none seed 1", failed=True, running=2)
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("[##------] 1/4 fig2 online seed 3 | 0 failed, 2 running, ETA ")
    assert lines[1].startswith("[####----] 2/4 fig2 none seed 1 | 1 failed, 2 running, ETA ")
    bar.update("x")
    bar.update("y")
    assert "4/4 y | 1 failed, 0 running, done" in stream.getvalue().splitlines()[-1]


def test_progress_eta_weighs_the_tasks_by_cost():
    """Heaviest first: half the cost done in 10 s leaves 10 s, not 3 tasks x 10 s."""
    stream = io.StringIO()
    bar = ProgressBar(4, stream, width=8, total_cost=10.0)
    bar.start -= 10.0  # as if 10 s had passed
    bar.update("heavy", cost=5.0)
    assert "ETA 10 s" in stream.getvalue(), stream.getvalue()


def test_report_tables_means_intervals_and_gap_closed(tmp_path):
    doc = {"name": "r", "base": {"paper": "step"}, "grid": {"relay.downlink.delay.mean": [0.5, 1.5]},
           "modes": ["linear", "online", "oracle"], "seeds": 2, "protocol": {"episodes": 0, "duration": 1.0},
           "metrics": ["tracking_error_m"]}
    study = parse_study(doc, "sha256:abc")
    table = ResultsTable(tmp_path, [*study.parameters, "mode", "seed"], resume=False)
    # Errors chosen so that the means and gaps are easy by hand.
    errors = {("linear", 1): 2.0, ("linear", 2): 4.0, ("online", 1): 1.5, ("online", 2): 3.0,
              ("oracle", 1): 1.0, ("oracle", 2): 2.0}
    for task in study.tasks:
        mode, seed = task.params["mode"], task.params["seed"]
        scale = 1.0 if task.params["relay.downlink.delay.mean"] == 0.5 else 2.0
        table.add(task.key, task.label, task.params, "", {"tracking_error_m": scale * errors[(mode, seed)],
                                                          "wall_s": 0.25}, {})
    write_study_report(tmp_path, study, table, plots=True)
    report = (tmp_path / "report.md").read_text()
    # delay 0.5: linear mean 3, t(0.975, 1) = 12.706; std sqrt(2) -> half width 12.706 * sqrt(2) / sqrt(2).
    assert "| 0.5 | 3 [-9.706, 15.71] | 2.25 [-7.28, 11.78] | 1.5 [-4.853, 7.853] |" in report, report
    # Gap closed per seed: (2 - 1.5) / (2 - 1) = 0.5 and (4 - 3) / (4 - 2) = 0.5, the same at delay 1.5.
    assert "| 0.5 | 0.5 [0.5, 0.5] |" in report and "| 1.5 | 0.5 [0.5, 0.5] |" in report
    assert "12 of 12 tasks" in report and "| online | 4 | 0.25 | 1.0 |" in report
    png = (tmp_path / "tracking_error_m.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
