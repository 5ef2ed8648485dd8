"""The markdown report of a reproduce run (:mod:`netuav_paper.reproduce`), with its plots.

:func:`write_report` writes ``fig1_uplink.png``, ``fig2_compensation.png``,
``fig3_batch_online.png``, ``fig4_adaptation.png`` and ``report.md`` from
the summary (flat dotted keys -> mean/std/n over seeds), the per-task
results and the run description. Plots show seed-mean curves with a +- std
band, and single-episode trajectories of the first seed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .claims import analysis, claims_table, comparison, ns3_findings, validity_section
from .config import FIG2_FEATURE_VARIANTS, FIG2_MODES, FIG3_MODES, FIG4_REFERENCE, MISMATCHED, NO_DELAY, PROFILES
from .formatting import Summary
from .plots import plot_fig1, plot_fig2, plot_fig3, plot_fig4, plot_map, plot_ns3
from .tables import iteration_table, leaderboard_table, map_table, ns3_table, quantity_table

__all__ = ["write_report"]


def write_report(out: Path, summary: Summary, results: Sequence[Mapping[str, Any]], run: Mapping[str, Any],
                 plots: bool = True, notes: str = "", checks: Sequence[Mapping[str, Any]] = ()) -> Path:
    """Write the plots, ``report.md`` and ``claims.md`` into ``out``; returns the report's path.

    ``checks`` are the instrument's validity checks (:func:`netuav_paper.validity.validity_checks`, as dicts).
    """
    out = Path(out)
    images: list[str] = []
    config = run.get("config", {})
    if plots:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        for plot in (plot_fig1, plot_fig2, plot_fig3, plot_fig4):
            name = plot(out, results, plt)
            if name:
                images.append(name)
        if (out / "fig2_bars.png").exists() and "fig2_compensation.png" in images:
            images.insert(images.index("fig2_compensation.png") + 1, "fig2_bars.png")
        for summary_plot in (plot_map, plot_ns3):
            name = summary_plot(out, summary, config, plt)
            if name:
                images.append(name)
    means = config.get("fig4_means_s", [1.5, 2.5])
    md: list[str] = [
        "# netuav: reproduction of the paper's Figs. 1-4, and when learning helps", "",
        f"Run: **{run.get('mode')}**, seeds {run.get('seeds')}, {run.get('jobs')} worker processes on "
        f"{run.get('cpu_count')} cores, wall time {run.get('wall_time_s', 0):.0f} s, sources "
        f"`{run.get('source_digest', 'n/a')}`. Numbers are mean +- sample std (ddof 1) over the seeds; "
        "where an interval is given it is the 95 % Student-t interval of the mean over seeds, of a quantity "
        "formed per seed on the same test episode (common random numbers). The **planner state** is what the "
        "ground station feeds back (`planner_state`): each UAV's trajectory reference x*, the state its model "
        "x(k+1) = x(k) + v u(k) describes, unless a row says `position`. **Tracking error** is the paper's "
        "(mean distance to the reference over ticks and UAVs) of the UAVs' positions, what a user sees; the "
        "**planner-state tracking error** is the same of x*, what compensation acts on. **Gap closed** = "
        "(e_linear - e_mode) / (e_linear - e_oracle) of the planner-state error: 0 is linear compensation "
        "(eq. 4), 1 the oracle, which is handed each UAV's true current planner state and so bounds what any "
        "compensation can win; it is given with its denominator, and n/a where the denominator's interval "
        "reaches 0. `n` is the number of seeds (`n_undefined` counts seeds whose linear-to-oracle gap was "
        "under 1 mm, where the ratio is undefined). Every mode starts from the UAVs' known start state, so none "
        "waits for the first delayed packet. Machine-readable: `summary.json` (flat dotted keys), `validity.json`, "
        "per-task series in `results.json`, configuration in `run.json`. The instrument is described in "
        "docs/instrument.md.", "",
        "## Validity of the instrument", "",
        *validity_section(checks), "",
        "## The paper's claims", "",
        *comparison(summary, config), "",
        "## What bounds the gain", "",
        *analysis(summary, config), "",
    ]
    if notes:
        md += [notes, ""]
    board = leaderboard_table(summary)
    if board:
        md += ["## Leaderboard: every installed method on the same harness", "",
               "Every compensation method installed (the paper's modes, the learner with other features, the "
               "shipped baselines `model_predictor` and `gp_residual`, and any plugin of the `netuav.estimators` "
               "entry point group) through Fig. 2's protocol (training, then the common test episode), Fig. 3's "
               "(a method that does not learn is only tested) and every cell of the learning map, with the same "
               "seeds, delays, vehicles and oracle. Errors and gap closed are mean [95 % CI] over seeds; 'between "
               "none and oracle' says whether the method's planner-state error lies between no compensation's and "
               "the oracle's (no paired 95 % interval beyond either), and flags it where not; "
               "'cells helped' counts the map cells whose gap-closed interval lies above 0, of the cells where the "
               "oracle beats linear; cost per step is the median wall time of the method's estimates and learning "
               "per control step over every Fig. 2 tick (both UAVs, this machine); samples kept is the total over "
               "UAVs after training; fallbacks counts steps where the method failed and linear compensation "
               "stood in.", "", *board, ""]
    tracking = config.get("tracking", "smoothed")
    md += ["## The vehicles", "",
           "Each profile alone in pybullet: a 1 m position-setpoint step from hover, and the steady lag behind a "
           "setpoint moving at 0.5 m/s, with and without velocity feed-forward. Then the whole vehicle (input "
           "buffer, trajectory reference, controller) handed a planned input step (u_x = 1, 0.5 m/s, for 6 s) and "
           "a planned ramp (u_x from 0 to 1 over 3 s, held to 6 s), then u = 0: how far its reference x* departs "
           "from the planning model s(k) = s(0) + v sum u (what the planner does not know), how far its position "
           "departs from x*, and where it comes to rest. Default tracking (`smoothed`): the profile's jerk-limited "
           "smoother (agile: PX4's manual-mode limits MPC_ACC_HOR_MAX 5 m/s^2, MPC_JERK_MAX 8 m/s^3; sluggish: "
           "its auto-mode limits MPC_ACC_HOR 3 m/s^2, MPC_JERK_AUTO 4 m/s^3), tracked with position, velocity and "
           "acceleration feed-forward; `mismatched`: the model's setpoint as a fixed position.", ""]
    keys = [(f"profiles.{p}.{k}", f"{p}: {label}") for p in PROFILES for k, label in
            (("rise_time_s", "rise time 10-90 % (s)"), ("settling_time_s", "settling time 5 % (s)"),
             ("overshoot_m", "overshoot (m)"), ("ramp_lag_m", "ramp lag (m)"),
             ("ramp_lag_ff_m", "ramp lag with feed-forward (m)"))]
    keys += [(f"profiles.{p}.planned_{kind}.{t}.{k}", f"{p}, planned {kind}, {t}: {label}") for p in PROFILES
             for kind in ("step", "ramp") for t in (tracking, MISMATCHED) for k, label in
             (("reference_lag_m", "largest |x* - s| (m)"), ("position_error_m", "largest |p - x*| (m)"),
              ("final_offset_m", "|p - s| at rest (m)"))]
    md += quantity_table(summary, keys) + [""]
    delays = [str(float(x)) for x in config.get("fig1_delays", [])]
    md += ["## Fig. 1: uplink delay compensation", "",
           "Step (0,0) -> (2,-2), no downlink delay, compensation `none`, uplink N(mean, "
           f"{config.get('delay_variance')}) (variance), mean 0 = constant zero delay, "
           f"{config.get('fig1_duration_s')} s "
           "episode. Settling: first time after which the fleet-mean distance stays within 5 % of the initial "
           "2.828 m; an episode that never settles is censored at its length (`fig1.unsettled.*` = fraction). "
           "Overshoot: max over time and UAVs of the projection past the target along the step.", ""]
    keys = []
    for prefix, label in (("fig1", ""), ("fig1_mismatched", ", mismatched vehicles")):
        for d in delays:
            keys += [(f"{prefix}.settling_time_s.{d}", f"settling time (s), mean {d} s{label}"),
                     (f"{prefix}.overshoot_m.{d}", f"overshoot (m), mean {d} s{label}"),
                     (f"{prefix}.unsettled.{d}", f"unsettled fraction, mean {d} s{label}")]
    md += quantity_table(summary, keys) + [""]
    md += ["## Fig. 2: compensation modes on the waypoint task", "",
           f"Waypoints (2,-2), (4,0), (2,2), (0,0) at t = 0, 15, 30, 45 s; downlink N({config.get('downlink_mean_s')}, "
           f"{config.get('delay_variance')}), uplink N({config.get('uplink_mean_s')}, {config.get('delay_variance')}). "
           f"Learning modes train for {config.get('fig2_train_episodes')} iterations of "
           f"{config.get('fig2_duration_s')} s "
           f"(online: every pair as it arrives); every mode is then measured on the same test episode, without "
           "learning during it. The `online_*` rows go beyond the paper: standardised features, and the observed "
           f"velocity and applied input added to {{y, gamma}}. `{NO_DELAY}`: the same test episode with zero delay "
           "both ways.", ""]
    keys = []
    for m in (*FIG2_MODES, *FIG2_FEATURE_VARIANTS, NO_DELAY):
        keys += [(f"fig2.planner_tracking_error_m.{m}", f"planner-state tracking error (m), {m}"),
                 (f"fig2.tracking_error_m.{m}", f"tracking error (m), {m}"),
                 (f"fig2.input_chattering.{m}", f"input chattering, {m}")]
        keys.append((f"fig2.estimation_error_m.{m}", f"estimation error |x_hat - x*| (m), {m}"))
        if m not in ("none", "oracle", NO_DELAY):
            keys.append((f"fig2.gap_closed.{m}", f"gap closed, {m}"))
    keys += [(f"fig2.{k}", label) for k, label in (("none_minus_linear_m", "none - linear (m)"),
                                                    ("linear_minus_oracle_m", "linear - oracle (m)"),
                                                    ("oracle_minus_nodelay_m", "oracle - no delay (m)"))]
    keys += [(f"fig2.{q}.{m}", f"{label}, {m} - linear") for m in ("batch", "online") for q, label in
             (("planner_paired_minus_linear_m", "planner-state tracking error difference (m)"),
              ("tracking_paired_minus_linear_m", "tracking error difference (m)"),
              ("chattering_paired_minus_linear", "chattering difference"))]
    md += quantity_table(summary, keys) + [""]
    md += ["## Fig. 3: batch vs online LS-SVR", "",
           f"Step reference, {config.get('fig3_iterations')} iterations of {config.get('fig3_duration_s')} s, one "
           f"learner per UAV, online budget {config.get('budget')} per UAV (incremental add and decremental prune "
           "of the smallest |alpha|, eqs. 9-10, at every pair), batch refitted on every pair after each iteration; "
           "linear and oracle fly the same iterations for reference. Samples are per UAV (the larger learner).", ""]
    keys = [(f"fig3.test_tracking_error_m.{m}", f"test tracking error (m), {m}") for m in FIG3_MODES]
    keys += [(f"fig3.test_planner_tracking_error_m.{m}", f"test planner-state tracking error (m), {m}")
             for m in FIG3_MODES]
    keys += [("fig3.linear_minus_oracle_m", "linear - oracle, planner state (m)")]
    keys += [(f"fig3.gap_closed.{m}", f"gap closed, {m}") for m in ("online", "batch")]
    keys += [("fig3.test_paired_online_minus_batch_m", "online - batch (m)")]
    keys += [(f"fig3.{k}.online", label) for k, label in (("fill_iteration", "iteration the budget filled"),
                                                          ("iterations_at_budget", "iterations at the budget"),
                                                          ("pruned_fraction", "pruned fraction of pairs seen"))]
    keys += [(f"fig3.final_train_samples.{m}", f"final samples per UAV, {m}") for m in ("online", "batch")]
    md += quantity_table(summary, keys) + [""]
    md += iteration_table(summary, "fig3.train_error_m.", [
        (f"fig3.train_error_m.{m}", f"train error {m} (m)") for m in FIG3_MODES] + [
        (f"fig3.train_samples.{m}", f"samples {m}") for m in ("batch", "online")])
    md += ["## Fig. 4: adaptation to a downlink switch", "",
           f"Online learner, step reference, {config.get('fig4_iterations_before')} iterations with downlink "
           f"N({means[0]}, 0.2), then {config.get('fig4_iterations_after')} with N({means[1]}, 0.2), "
           f"{config.get('fig4_duration_s')} s each. The linear compensation flies the same episodes (paired "
           f"difference per iteration). The reference learner, trained only at {means[1]} s for as many iterations, "
           "is Fig. 3's online run (the same episodes). Then a test episode at each delay.", ""]
    keys = [("fig4.back_under_0p4_m.iteration", "first post-switch iteration staying under 0.4 m"),
            ("fig4.back_under_0p4_m.fraction", "fraction of seeds that got there"),
            ("fig4.recovery_iterations", "iterations to the pre-switch level"),
            ("fig4.pre_switch_level_m", "pre-switch level (m)")]
    for v in ("online", "linear", FIG4_REFERENCE):
        keys += [(f"fig4.test_tracking_error_m.{v}.delay_{m:g}", f"test error (m), {v}, delay {m:g} s") for m in means]
    md += quantity_table(summary, keys) + [""]
    md += iteration_table(summary, "fig4.train_error_m.online.", [
        ("fig4.train_error_m.online", "train error online (m)"), ("fig4.train_error_m.linear", "linear (m)"),
        ("fig4.paired_online_minus_linear_m", "online - linear (m), 95 % CI"),
        (f"fig4.train_error_m.{FIG4_REFERENCE}", f"learner trained at {means[1]} s only (m)")])
    md += ["## When learning helps: a map", "",
           f"Gap closed (mean [95 % CI] over seeds {sorted({r['seed'] for r in results if r['experiment'] == 'map'})})"
           " on the waypoint task for each planner "
           "state and vehicles: both UAVs of one profile with the default tracking, or `mismatched` (the two "
           "profiles with the mismatched tracking); downlink means "
           f"{list(config.get('map_delays', []))} s (variance 0.2), uplink N(0.7, 0.2), "
           f"{config.get('map_train_episodes')} training iterations of {config.get('map_duration_s')} s, then one test "
           "episode for every mode (no compensation included) and one without delay. The linear - oracle rows are "
           "the denominators in metres (a gap closed is n/a where that interval reaches 0), oracle - no delay "
           "what the uplink delay costs with the true state.", ""]
    md += map_table(summary, config) + [""]
    ns3 = ns3_table(summary, config)
    if ns3:
        n_seeds = int(config.get("ns3_seeds", 0))
        md += ["## The map under an ns-3 802.11 channel", "",
               f"The map's protocol ({config.get('map_train_episodes')} training iterations of "
               f"{config.get('map_duration_s')} s, then one test episode for every mode; {n_seeds} seeds, mean "
               "[95 % CI] of per-seed quantities on the same test episode) on Fig. 2's waypoints with the two "
               "profiles alternating, with both links through one ns-3 802.11g channel (docs/ns3.md: ideal rate "
               "control, log-distance loss exponent 3, Rayleigh fading, 16 dBm, ad hoc) instead of Gaussian delays. "
               "The ground station's antenna is the given distance from the UAVs' start, and the waypoints take "
               "them up to 4 m further. ns-3 decides each packet's delay or loss from the positions and the "
               "contention; there is no uplink delay beyond it either. The first row is the paper's Gaussian "
               "delays with the same protocol. Link figures are the downlink of the linear run's test episode.", ""]
        md += ns3 + [""] + ns3_findings(summary, config) + [""]
    if images:
        md += ["## Plots", ""] + [f"![{name}]({name})" for name in images] + [""]
    md += ["## Configuration", "", "```json"]
    import json

    md += [json.dumps(dict(config), indent=2), "```", ""]
    path = out / "report.md"
    path.write_text("\n".join(md))
    # The claims as a table of their own: README.md quotes it (a test keeps the two equal).
    (out / "claims.md").write_text("\n".join(claims_table(summary, config, checks)) + "\n")
    return path
