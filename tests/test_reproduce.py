"""scripts/reproduce.sh --quick: every summary key, the plots and the report."""

from __future__ import annotations

import json
import math
import subprocess

from support.processes import REPO

REPRODUCE = REPO / "scripts" / "reproduce.sh"
REQUIRED = (
    [f"fig1.settling_time_s.{d}" for d in ("0.0", "0.5", "1.0", "1.5")]
    + [f"fig1.overshoot_m.{d}" for d in ("0.0", "0.5", "1.0", "1.5")]
    + [f"fig2.tracking_error_m.{m}" for m in ("none", "linear", "batch", "online")]
    + [f"fig2.input_chattering.{m}" for m in ("none", "linear", "batch", "online")]
    + ["fig3.test_tracking_error_m.online", "fig3.test_tracking_error_m.batch",
       "fig3.final_train_samples.online", "fig3.final_train_samples.batch",
       "fig4.recovery_iterations", "fig4.test_tracking_error_m.delay_1.5", "fig4.test_tracking_error_m.delay_2.5"]
)
PLOTS = ("fig1_uplink.png", "fig2_compensation.png", "fig2_bars.png", "fig3_batch_online.png", "fig4_adaptation.png")


def test_quick_reproduce_writes_summary_plots_and_report(tmp_path):
    out = tmp_path / "results"
    proc = subprocess.run([str(REPRODUCE), "--quick", "--out", str(out)], capture_output=True, text=True,
                          timeout=240)
    assert proc.returncode == 0, proc.stderr[-4000:]
    # A progress line per task on stderr.
    assert "] 1/" in proc.stderr and "fig2 online seed" in proc.stderr, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    for key in REQUIRED:
        assert key in summary, key
        stat = summary[key]
        assert set(stat) >= {"mean", "std", "n"}, (key, stat)
        assert all(isinstance(stat[f], (int, float)) and math.isfinite(stat[f]) for f in ("mean", "std", "n")), \
            (key, stat)
        assert stat["n"] == 2, (key, stat)  # --quick runs two seeds
    for stat in summary.values():
        assert math.isfinite(stat["mean"]) and math.isfinite(stat["std"])
    # Quick budget is 120 per UAV: the online learner holds at most that many.
    assert summary["fig3.final_train_samples.online"]["mean"] <= 120
    assert summary["fig3.final_train_samples.batch"]["mean"] > summary["fig3.final_train_samples.online"]["mean"]
    for name in PLOTS:
        path = out / name
        assert path.is_file() and path.stat().st_size > 10_000, name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    report = (out / "report.md").read_text()
    for needle in ("Comparison with the paper", "Fig. 1", "Fig. 2", "Fig. 3", "Fig. 4", "+-", "seeds [1, 2]",
                   *PLOTS):
        assert needle in report, needle
    run = json.loads((out / "run.json").read_text())
    assert run["seeds"] == [1, 2] and run["mode"] == "quick"


def test_reproduce_rejects_bad_arguments(tmp_path):
    proc = subprocess.run([str(REPRODUCE), "--only", "fig9", "--out", str(tmp_path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    assert "fig9" in proc.stderr
