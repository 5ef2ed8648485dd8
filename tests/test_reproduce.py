"""scripts/reproduce.sh --quick: every summary key, the plots and the report; the committed report is the code's."""

from __future__ import annotations

import json
import math
import subprocess
import sys

from support.processes import REPO

REPRODUCE = REPO / "scripts" / "reproduce.sh"
MODES = ("none", "linear", "batch", "online", "oracle")
REQUIRED = (
    [f"fig1.settling_time_s.{d}" for d in ("0.0", "1.0")]
    + [f"fig1.overshoot_m.{d}" for d in ("0.0", "1.0")]
    + [f"fig2.tracking_error_m.{m}" for m in MODES]
    + [f"fig2.planner_tracking_error_m.{m}" for m in (*MODES, "nodelay")]
    + [f"fig2.input_chattering.{m}" for m in MODES]
    + [f"fig2.estimation_error_m.{m}" for m in MODES]
    + ["fig3.test_tracking_error_m.online", "fig3.test_tracking_error_m.batch", "fig3.test_tracking_error_m.oracle",
       "fig3.final_train_samples.online", "fig3.final_train_samples.batch", "fig3.pruned_fraction.online",
       "fig3.iterations_at_budget.online", "fig3.fill_iteration.online",
       "fig4.back_under_0p4_m.iteration", "fig4.recovery_iterations",
       "fig4.test_tracking_error_m.online.delay_1.5", "fig4.test_tracking_error_m.online.delay_2.5",
       "observation_age_s.downlink.mean", "downlink_delay_s.mean", "ages.fifo.observation_age_mean_s",
       "profiles.crazyflie_agile.settling_time_s", "profiles.crazyflie_sluggish.ramp_lag_m"]
)
WITH_INTERVAL = (
    [f"fig2.gap_closed.{m}" for m in ("linear", "batch", "online", "online_extended")]
    + ["fig3.gap_closed.online", "fig3.gap_closed.batch", "fig2.chattering_paired_minus_linear.online",
       "fig4.paired_online_minus_linear_m.iter_01", "fig4.paired_online_minus_linear_m.iter_06"]
    + [f"map.gap_closed.{m}.{s}.{v}.1" for m in ("online", "batch") for s in ("reference", "position")
       for v in ("crazyflie_agile", "crazyflie_sluggish", "mismatched")]
    + ["fig2.linear_minus_oracle_m", "fig2.oracle_minus_nodelay_m", "fig2.none_minus_linear_m",
       "fig2.mode_minus_oracle_m.online", "map.reference.mismatched.1.linear_minus_oracle_m"]
)
PLOTS = ("fig1_uplink.png", "fig2_compensation.png", "fig2_bars.png", "fig3_batch_online.png", "fig4_adaptation.png",
         "map_gap_closed.png")


def _current_digest() -> str:
    out = subprocess.run([sys.executable, "-m", "netuav_paper.source_digest"], capture_output=True, text=True,
                         timeout=120, check=True)
    return out.stdout.strip().splitlines()[-1]


def test_quick_reproduce_writes_summary_plots_and_report(tmp_path):
    out = tmp_path / "results"
    # CPU-bound: 2-3 min on two idle cores; the timeout is for a hang, not for the machine's load.
    proc = subprocess.run([str(REPRODUCE), "--quick", "--out", str(out)], capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    # A progress line per task on stderr.
    assert "] 1/" in proc.stderr and "fig2 online seed" in proc.stderr, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    for key in REQUIRED:
        stat = summary[key]
        assert set(stat) >= {"mean", "std", "n"}, (key, stat)
        assert all(isinstance(stat[f], (int, float)) and math.isfinite(stat[f]) for f in ("mean", "std", "n")), \
            (key, stat)
    for key in WITH_INTERVAL:
        stat = summary[key]
        assert len(stat["ci95"]) == 2, (key, stat)
        if stat["mean"] is not None:  # None: every seed's linear-to-oracle gap was under 1 mm
            assert stat["ci95"][0] <= stat["mean"] <= stat["ci95"][1], (key, stat)
    assert summary["fig2.gap_closed.linear"]["mean"] in (0.0, None)  # linear closes nothing, by definition
    assert summary["fig3.test_tracking_error_m.online"]["n"] == 2
    # Quick budget is 60 per UAV: the online learner holds that many, prunes the rest, and stays at the
    # budget at least as long as it took to fill it.
    assert summary["fig3.final_train_samples.online"]["mean"] == 60
    assert summary["fig3.final_train_samples.batch"]["mean"] > 60
    assert 0 < summary["fig3.pruned_fraction.online"]["mean"] < 1
    assert summary["fig3.iterations_at_budget.online"]["mean"] >= summary["fig3.fill_iteration.online"]["mean"]
    # Delay as seen: keep-newest uses younger observations than the per-packet delay; FIFO does not reorder.
    assert summary["observation_age_s.downlink.mean"]["mean"] < summary["downlink_delay_s.mean"]["mean"]
    assert summary["ages.fifo.observation_age_mean_s"]["mean"] > summary["observation_age_s.downlink.mean"]["mean"]
    assert summary["fig2.estimation_error_m.oracle"]["mean"] == 0.0  # the oracle's estimate is the true state
    # The instrument's validity checks (netuav_paper.validity) hold on the quick protocol: none fails, and the
    # zero-delay step and the oracle bound are judged.
    checks = json.loads((out / "validity.json").read_text())
    failed = [c for c in checks if c["passed"] is False]
    assert not failed, failed
    judged = {c["check"] for c in checks if c["passed"] is True}
    assert judged >= {"a", "b", "c"}, checks
    assert summary["fig2.estimation_error_m.linear"]["mean"] < summary["fig2.estimation_error_m.none"]["mean"]
    assert summary["source_digest"] == _current_digest()
    for name in PLOTS:
        path = out / name
        assert path.is_file() and path.stat().st_size > 10_000, name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    claims = (out / "claims.md").read_text().splitlines()
    assert claims[0].startswith("| paper's finding") and len(claims) > 4, claims
    report = (out / "report.md").read_text()
    for needle in ("Validity of the instrument", "The paper's claims", "What bounds the gain", "Fig. 1", "Fig. 2",
                   "Fig. 3", "Fig. 4",
                   "gap closed", "95 %", "seeds [1, 2]", "reproduced", *PLOTS):
        assert needle in report, needle
    run = json.loads((out / "run.json").read_text())
    assert run["seeds"] == [1, 2] and run["mode"] == "quick"


def test_committed_report_is_the_codes():
    """docs/reproduce was generated by today's sources: regenerate it (scripts/reproduce.sh --out docs/reproduce)."""
    committed = json.loads((REPO / "docs" / "reproduce" / "summary.json").read_text())
    assert committed.get("source_digest") == _current_digest(), (
        "docs/reproduce/summary.json is stale: code it depends on changed; rerun scripts/reproduce.sh --out "
        "docs/reproduce")


def test_reproduce_rejects_bad_arguments(tmp_path):
    proc = subprocess.run([str(REPRODUCE), "--only", "fig9", "--out", str(tmp_path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    assert "fig9" in proc.stderr


def test_readme_quotes_the_committed_claims():
    """README.md's table of the paper's findings is docs/reproduce/claims.md, the report's own, verbatim."""
    readme = (REPO / "README.md").read_text()
    begin, end = "<!-- claims: docs/reproduce/claims.md -->\n", "<!-- end of claims -->"
    assert begin in readme and end in readme, "README.md lost its claims block"
    quoted = readme.split(begin, 1)[1].split(end, 1)[0]
    assert quoted == (REPO / "docs" / "reproduce" / "claims.md").read_text(), (
        "README.md's claims differ from docs/reproduce/claims.md: copy the file into the block")
