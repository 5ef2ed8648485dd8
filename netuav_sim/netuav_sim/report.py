"""Plots and the markdown report of a reproduce run (:mod:`netuav_sim.reproduce`).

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

import numpy as np

from .experiments import (
    FIG2_FEATURE_VARIANTS,
    FIG2_MODES,
    FIG3_MODES,
    FIG4_REFERENCE,
    MAP_VEHICLES,
    MISMATCHED,
    NO_DELAY,
    PLANNER_STATES,
    PROFILES,
)

__all__ = ["write_report", "fmt", "fmt_ci", "comparison", "analysis"]

Summary = Mapping[str, Any]  # key -> {mean, std, n[, ci95]}, and source_digest
_COLORS = {"none": "tab:gray", "linear": "tab:red", "batch": "tab:blue", "online": "tab:green", "oracle": "k",
           "online_2.5": "tab:purple"}


def fmt(stat: Mapping[str, float] | None, digits: int = 4) -> str:
    """``mean +- std`` of a summary entry (``n/a`` if missing)."""
    if stat is None or stat.get("mean") is None:
        return "n/a"
    return f"{stat['mean']:.{digits}f} +- {stat['std']:.{digits}f}"


def _rows(results: Sequence[Mapping[str, Any]], experiment: str, variant: str | None = None) -> list[Any]:
    return sorted((r for r in results if r["experiment"] == experiment
                   and (variant is None or r["variant"] == variant)), key=lambda r: r["seed"])


def _band(ax: Any, x: np.ndarray, rows: np.ndarray, color: str, label: str) -> None:
    mean = rows.mean(axis=0)
    std = rows.std(axis=0, ddof=1) if rows.shape[0] > 1 else np.zeros_like(mean)
    ax.plot(x, mean, color=color, label=label, marker="o", ms=3)
    ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.2)


def _trajectory(ax: Any, series: Mapping[str, Any], title: str) -> None:
    t = np.asarray(series["times"])
    ref = np.asarray(series["reference"])
    pos = np.asarray(series["positions"])
    for axis, name, style in ((0, "x", "-"), (1, "y", "--")):
        ax.plot(t, ref[:, axis], "k" + style, lw=1, label=f"r_{name}")
        for q in range(pos.shape[1]):
            ax.plot(t, pos[:, q, axis], style, color=f"C{q}", lw=1.2, label=f"UAV{q + 1} {name}")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("position (m)")


def _save(fig: Any, out: Path, name: str, plt: Any) -> str:
    """Lay out, write ``out/name`` and close ``fig``; returns ``name``."""
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return name


def _plot_fig1(out: Path, results: Sequence[Mapping[str, Any]], plt: Any) -> str | None:
    every = _rows(results, "fig1")
    rows = [r for r in every if not r["variant"].startswith(MISMATCHED)]  # the default vehicles
    if not rows:
        return None
    seed = rows[0]["seed"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for r in (r for r in rows if r["seed"] == seed):
        s = r["series"]
        pos = np.asarray(s["positions"])
        axes[0].plot(s["times"], s["error"], label=f"tau_u mean {r['variant']} s")
        axes[1].plot(pos[:, 0, 0], pos[:, 0, 1], label=f"UAV1, {r['variant']} s")
        axes[1].plot(pos[:, 1, 0], pos[:, 1, 1], "--", label=f"UAV2, {r['variant']} s")
    axes[0].axhline(0.05 * np.hypot(2, 2), color="k", lw=0.8, ls=":", label="5 % band")
    axes[0].set(xlabel="t (s)", ylabel="fleet-mean distance (m)", title=f"(a) distance to (2,-2), seed {seed}")
    axes[1].plot([2], [-2], "k*", ms=12)
    axes[1].set(xlabel="x (m)", ylabel="y (m)", title="(b) x-y paths")
    delays = sorted({float(r["variant"]) for r in rows})
    overshoot_axis = axes[2].twinx()
    for vehicles, style in (("", "-"), (MISMATCHED, "--")):
        for key, marker, label in (("settling_time_s", "o", "settling time (s)"),
                                   ("overshoot_m", "s", "overshoot (m)")):
            vals = np.array([[r[key] for r in every if r["variant"] == f"{vehicles}{d:g}"] for d in delays])
            if vals.size == 0:
                continue
            ax = axes[2] if key == "settling_time_s" else overshoot_axis
            ax.errorbar(delays, vals.mean(axis=1), yerr=vals.std(axis=1, ddof=1) if vals.shape[1] > 1 else None,
                        marker=marker, ls=style, capsize=3, color="C0" if marker == "o" else "C3",
                        label=f"{label}{', mismatched' if vehicles else ''}")
            ax.set_ylabel(label)
    overshoot_axis.legend(fontsize=6)
    axes[2].set(xlabel="uplink delay mean (s)", title="(c) settling (o), overshoot (s); dashed: mismatched vehicles")
    for ax in axes[:2]:
        ax.legend(fontsize=6)
    return _save(fig, out, "fig1_uplink.png", plt)


def _plot_fig2(out: Path, results: Sequence[Mapping[str, Any]], plt: Any) -> str | None:
    rows = _rows(results, "fig2")
    if not rows:
        return None
    seed = rows[0]["seed"]
    fig, axes = plt.subplots(2, 3, figsize=(15, 7.5))
    first = {r["variant"]: r for r in rows if r["seed"] == seed}
    for col, mode in enumerate(("linear", "online", "oracle")):
        if mode not in first:
            continue
        s = first[mode]["series"]
        _trajectory(axes[0, col], s, f"({'abc'[col]}) {mode} compensation, test episode, seed {seed}")
        u = np.asarray(s["inputs"])
        for q in range(u.shape[1]):
            axes[1, col].plot(s["times"], u[:, q, 0], color=f"C{q}", lw=1, label=f"UAV{q + 1} u_x")
            axes[1, col].plot(s["times"], u[:, q, 1], "--", color=f"C{q}", lw=1, label=f"UAV{q + 1} u_y")
        axes[1, col].set(xlabel="t (s)", ylabel="applied input", title=f"({'def'[col]}) {mode}: inputs")
    axes[0, 0].legend(fontsize=6)
    axes[1, 0].legend(fontsize=6)
    name = _save(fig, out, "fig2_compensation.png", plt)
    # error/chattering bars
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    modes = [m for m in FIG2_MODES if any(r["variant"] == m for r in rows)]
    for ax, key, label in ((axes[0], "planner_tracking_error_m", "planner-state tracking error (m)"),
                           (axes[1], "input_chattering", "mean |delta u|")):
        vals = [np.array([r[key] for r in rows if r["variant"] == m]) for m in modes]
        ax.bar(modes, [v.mean() for v in vals], yerr=[v.std(ddof=1) if v.size > 1 else 0 for v in vals],
               color=[_COLORS[m] for m in modes], capsize=4)
        ax.set_ylabel(label)
    axes[0].set_title("test error of the planner state, mean +- std over seeds", fontsize=9)
    axes[1].set_title("input chattering", fontsize=9)
    _save(fig, out, "fig2_bars.png", plt)
    return name


def _plot_fig3(out: Path, results: Sequence[Mapping[str, Any]], plt: Any) -> str | None:
    rows = _rows(results, "fig3")
    if not rows:
        return None
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for mode in FIG3_MODES:
        mrows = [r for r in rows if r["variant"] == mode]
        if not mrows:
            continue
        err = np.array([r["train_error_m"] for r in mrows])
        samples = np.array([[max(s) for s in r["train_samples"]] for r in mrows], dtype=float)
        it = np.arange(1, err.shape[1] + 1)
        _band(axes[0], it, err, _COLORS[mode], mode)
        if mode in ("batch", "online"):
            _band(axes[1], it, samples, _COLORS[mode], mode)
        s = mrows[0]["series"]
        axes[2].plot(s["times"], np.asarray(s["error"]), color=_COLORS[mode], label=f"{mode}, seed {mrows[0]['seed']}")
    axes[0].set(xlabel="iteration", ylabel="training error (m)", title="(a) training error per iteration")
    axes[1].set(xlabel="iteration (after training)", ylabel="samples per UAV", title="(b) training samples")
    axes[2].set(xlabel="t (s)", ylabel="fleet-mean distance (m)", title="(c) test episode")
    for ax in axes:
        ax.legend(fontsize=7)
    return _save(fig, out, "fig3_batch_online.png", plt)


def _plot_fig4(out: Path, results: Sequence[Mapping[str, Any]], plt: Any) -> str | None:
    rows = _rows(results, "fig4", "online")
    if not rows:
        return None
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    n_iter = len(rows[0]["train_error_m"])
    for variant, label, vrows in (("online", "online (switch)", rows),
                                  ("linear", "linear, same episodes", _rows(results, "fig4", "linear")),
                                  (FIG4_REFERENCE, "online, trained at 2.5 s only (Fig. 3)",
                                   _rows(results, "fig3", "online"))):
        if vrows and len(vrows[0]["train_error_m"]) == n_iter:
            err = np.array([r["train_error_m"] for r in vrows])
            _band(axes[0], np.arange(1, n_iter + 1), err, _COLORS[variant], label)
    switch = rows[0]["switch_index"]
    axes[0].axvline(switch + 0.5, color="k", ls=":", label="downlink switch 1.5 -> 2.5 s")
    axes[0].axhline(0.4, color="tab:orange", ls="--", label="paper's 0.4 m")
    axes[0].set(xlabel="iteration", ylabel="training error (m)", title="(a) adaptation, mean +- std over seeds")
    axes[0].legend(fontsize=7)
    delays = [k.split("delay_")[1] for k in rows[0] if k.startswith("series.delay_")]
    for ax, d, letter in zip(axes[1:], delays, "bc"):
        _trajectory(ax, rows[0][f"series.delay_{d}"], f"({letter}) test, downlink mean {d} s, seed {rows[0]['seed']}")
    axes[1].legend(fontsize=6)
    return _save(fig, out, "fig4_adaptation.png", plt)


def fmt_ci(stat: Mapping[str, Any] | None, digits: int = 3) -> str:
    """``mean [low, high]`` of an entry with a 95 % interval (``n/a`` if missing or undefined)."""
    if stat is None or stat.get("mean") is None or not np.isfinite(stat["mean"]):
        return "n/a"
    low, high = stat.get("ci95", [stat["mean"], stat["mean"]])
    undefined = f" ({stat['n_undefined']} seeds undefined)" if stat.get("n_undefined") else ""
    return f"{stat['mean']:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]{undefined}"


def _below_zero(stat: Mapping[str, Any] | None) -> bool:
    """The 95 % interval lies entirely below zero."""
    return bool(stat and stat.get("ci95") and stat["ci95"][1] is not None and stat["ci95"][1] < 0)


def _verdict(ok: bool) -> str:
    return "**reproduced**" if ok else "**not reproduced**"


def _mean(summary: Summary, key: str) -> float | None:
    stat = summary.get(key)
    return None if stat is None or stat.get("mean") is None else float(stat["mean"])


def _gap_text(summary: Summary, gap_key: str, denominator_key: str) -> str:
    """Gap closed with its denominator; n/a where the denominator's interval reaches 0 (no resolved gap)."""
    denominator = summary.get(denominator_key)
    if not denominator:
        return "n/a"
    low = denominator.get("ci95", [denominator["mean"]])[0]
    where = f"of a linear-to-oracle gap of {fmt_ci(denominator, 4)} m"
    if not low > 0:
        return f"n/a ({where}: not resolved from 0)"
    return f"{fmt_ci(summary.get(gap_key), 2)} {where}"


def comparison(summary: Summary, config: Mapping[str, Any]) -> list[str]:
    """The paper's claims next to this run's numbers: criterion, numbers, interval, verdict."""
    s = summary
    lines: list[str] = []
    delays = [str(float(x)) for x in config.get("fig1_delays", [])]
    for prefix, vehicles in (("fig1", "the default vehicles (a jerk-limited reference, tracked with feed-forward)"),
                             ("fig1_mismatched", "the mismatched vehicles (the planning model's setpoint as a fixed "
                                                 "position)")):
        st = [_mean(s, f"{prefix}.settling_time_s.{d}") for d in delays]
        ov = [_mean(s, f"{prefix}.overshoot_m.{d}") for d in delays]
        un = [_mean(s, f"{prefix}.unsettled.{d}") for d in delays]
        if not st or None in st + ov + un:
            continue
        mono_s = all(b >= a for a, b in zip(st, st[1:]))  # type: ignore[operator]
        mono_o = all(b >= a for a, b in zip(ov, ov[1:]))  # type: ignore[operator]
        censored = any(u and u > 0 for u in un)
        settle = ("censored at the episode length in some seeds (never within 5 %)" if censored
                  else "grows" if mono_s else "does not grow monotonically")
        lines.append(
            f"- **Fig. 1: settling time and overshoot grow with the uplink delay**, {vehicles}. Criterion: the "
            f"seed means grow with the delay mean, and every episode settles. Settling "
            f"{' / '.join(f'{v:.2f}' for v in st)} s (unsettled fraction {' / '.join(f'{v:.1f}' for v in un)}), "
            f"overshoot {' / '.join(f'{v:.3f}' for v in ov)} m for uplink means {' / '.join(delays)} s. Overshoot "
            f"{'grows' if mono_o else 'does not grow monotonically'} -> {_verdict(mono_o)}; settling time {settle} "
            f"-> {_verdict(mono_s and not censored)}.")
    lin, lin_pos = s.get("fig2.planner_tracking_error_m.linear"), s.get("fig2.tracking_error_m.linear")
    for mode in ("batch", "online"):
        paired, position = s.get(f"fig2.planner_paired_minus_linear_m.{mode}"), \
            s.get(f"fig2.tracking_paired_minus_linear_m.{mode}")
        if lin and paired:
            lines.append(
                f"- **Fig. 2: {mode} learning beats linear compensation** (waypoints, downlink N(2.5, 0.2)). "
                f"Criterion: the 95 % interval of the per-seed difference {mode} - linear of the planner-state "
                f"tracking error on the same test episode lies below 0. Difference {fmt_ci(paired, 4)} m (linear "
                f"{fmt(lin, 3)} m); of the positions {fmt_ci(position, 4)} m (linear {fmt(lin_pos, 3)} m); gap "
                f"closed {_gap_text(s, f'fig2.gap_closed.{mode}', 'fig2.linear_minus_oracle_m')} -> "
                f"{_verdict(_below_zero(paired))}.")
    for mode in ("batch", "online"):
        ch = s.get(f"fig2.chattering_paired_minus_linear.{mode}")
        if ch:
            lines.append(
                f"- **Fig. 2: {mode} learning gives smoother inputs than linear.** Criterion: the 95 % interval of "
                f"the per-seed difference in mean |delta u| lies below 0. Difference {fmt_ci(ch, 5)} (linear "
                f"{fmt(s.get('fig2.input_chattering.linear'), 5)}) -> {_verdict(_below_zero(ch))}.")
    pair, ton, tba = (s.get("fig3.test_paired_online_minus_batch_m"), s.get("fig3.test_tracking_error_m.online"),
                      s.get("fig3.test_tracking_error_m.batch"))
    if pair and ton and tba:
        tol = 0.05 * float(tba["mean"])
        low, high = pair["ci95"]
        ok = -tol <= low and high <= tol
        lines.append(
            f"- **Fig. 3: online as accurate as batch with far fewer samples** (paper 0.3982 vs 0.3975 m, tracking "
            f"error of the positions). Criterion: the 95 % interval of the per-seed difference online - batch of "
            f"the test tracking error lies within +-5 % of batch's error (+-{tol:.4f} m). Online {fmt(ton)} m with "
            f"{fmt(s.get('fig3.final_train_samples.online'), 0)} samples per UAV, batch {fmt(tba)} m with "
            f"{fmt(s.get('fig3.final_train_samples.batch'), 0)}; difference {fmt_ci(pair, 4)} m; the online learner "
            f"pruned {fmt(s.get('fig3.pruned_fraction.online'), 3)} of the pairs it saw and was at its budget for "
            f"{fmt(s.get('fig3.iterations_at_budget.online'), 1)} iterations after filling it in "
            f"{fmt(s.get('fig3.fill_iteration.online'), 1)} -> {_verdict(ok)}. Gap closed (planner state): online "
            f"{_gap_text(s, 'fig3.gap_closed.online', 'fig3.linear_minus_oracle_m')}, batch "
            f"{fmt_ci(s.get('fig3.gap_closed.batch'), 2)}.")
    back, frac = s.get("fig4.back_under_0p4_m.iteration"), s.get("fig4.back_under_0p4_m.fraction")
    paired_keys = sorted(k for k in s if k.startswith("fig4.paired_online_minus_linear_m.iter_"))
    last_paired = paired_keys[-1] if paired_keys else None
    if back and frac:
        after = int(config.get("fig4_iterations_after", 0))
        ok = frac["mean"] == 1.0 and back["mean"] <= 3
        lines.append(
            "- **Fig. 4: after the switch from N(1.5, 0.2) to N(2.5, 0.2), the training error is back under 0.4 m "
            "within 3 iterations and stays there** (the paper's criterion). First post-switch iteration from which "
            f"it stays under 0.4 m: {fmt(back, 2)} (censored at {after} when never), reached in "
            f"{100 * frac['mean']:.0f} % of seeds -> {_verdict(ok)}. For scale: the pre-switch level (max of the "
            f"last {config.get('recovery_window')} iterations at 1.5 s) is "
            f"{fmt(s.get('fig4.pre_switch_level_m'), 3)} m, "
            f"and on the last iteration the paired difference online - linear on the same episodes is "
            f"{fmt_ci(s.get(last_paired), 4) if last_paired else 'n/a'} m.")
    return lines


def analysis(summary: Summary, config: Mapping[str, Any]) -> list[str]:
    """What bounds the learning gain, from this run's numbers."""
    s = summary
    lines: list[str] = []
    lin, orc = s.get("fig2.planner_tracking_error_m.linear"), s.get("fig2.planner_tracking_error_m.oracle")
    gap, cost = s.get("fig2.linear_minus_oracle_m"), s.get("fig2.oracle_minus_nodelay_m")
    nodelay = s.get(f"fig2.planner_tracking_error_m.{NO_DELAY}")
    if lin and orc and gap and cost and nodelay:
        share = 100 * gap["mean"] / lin["mean"] if lin["mean"] else float("nan")
        uplink = 100 * cost["mean"] / lin["mean"] if lin["mean"] else float("nan")
        lines.append(
            f"- **The headroom.** On the Fig. 2 waypoints the planner state tracks with {fmt(lin, 4)} m under linear "
            f"compensation, {fmt(orc, 4)} m with the oracle (the true current planner state) and "
            f"{fmt(nodelay, 4)} m with no delay at all. Everything any downlink compensation can win is linear - "
            f"oracle = {fmt_ci(gap, 4)} m ({share:.1f} % of linear's error); the uplink delay costs "
            f"oracle - no delay = {fmt_ci(cost, 4)} m ({uplink:.1f} %) even with the true state. Linear "
            "compensation (eq. 4) integrates the planner's own model over the observation's age; what it misses "
            "is what the vehicles do differently from the model over that age: their smoothing of the planned "
            "velocities, and the inputs they applied from older plans (the uplink buffer's element "
            "round(f_l tau_u) + 1) instead of the newest.")
    est = [(m, s.get(f"fig2.estimation_error_m.{m}")) for m in FIG2_MODES]
    if all(e for _, e in est):
        lines.append(
            "- **Estimation error.** Mean |x_hat - x*| of the planner state on the Fig. 2 test episode: "
            + ", ".join(f"{m} {fmt(e, 4)} m" for m, e in est) + ".")
    ages, delay = s.get("observation_age_s.downlink.mean"), s.get("downlink_delay_s.mean")
    if ages and delay:
        lines.append(
            f"- **Delay as seen.** Per-packet downlink delay {fmt(delay, 3)} s, but the observation the estimator "
            f"used was {fmt(ages, 3)} s old on average (std {fmt(s.get('observation_age_s.downlink.std'), 3)} s): "
            "with independent per-packet delays a late packet is overtaken by a younger one and keep-newest uses "
            "the younger. On an order-preserving (FIFO) link the age at use is "
            f"{fmt(s.get('ages.fifo.observation_age_mean_s'), 3)} s (per-packet "
            f"{fmt(s.get('ages.fifo.downlink_delay_mean_s'), 3)} s, "
            f"since a packet waits behind a slower one), and the linear compensation's error "
            f"{fmt(s.get('ages.fifo.tracking_error_m'), 3)} m against "
            f"{fmt(s.get('ages.independent.tracking_error_m'), 3)} m. "
            "The paper's figures use independent delays: its buffer compares time stamps to keep the newest "
            "sequence (Sec. II-B), which only matters if packets can overtake each other.")
    tracking = config.get("tracking", "smoothed")
    keys = [f"profiles.{p}.planned_step.{tracking}.{k}" for p in PROFILES
            for k in ("reference_lag_m", "position_error_m")]
    got = [s.get(k) for k in keys]
    if all(got):
        means = [g["mean"] for g in got]  # type: ignore[index]
        lines.append(
            f"- **The vehicles differ, and the planner does not know how.** Handed a planned input step (0.5 m/s), "
            f"the agile vehicle's trajectory reference departs up to {means[0]:.3f} m from the planning model and "
            f"its position up to {means[1]:.3f} m from the reference; the sluggish one's {means[2]:.3f} m and "
            f"{means[3]:.3f} m (`profiles.*.planned_*`). The mismatched vehicles follow the model's setpoint "
            "exactly, but their positions lag it by the ramp lag below: with `planner_state: position` the planner "
            "feeds back a state its model does not describe.")
    lines += _planner_state_choice(s, config)
    feats = [(m, s.get(f"fig2.gap_closed.{m}")) for m in ("online", *FIG2_FEATURE_VARIANTS)]
    if all(g for _, g in feats):
        lines.append(
            "- **Features (beyond the paper).** Gap closed on Fig. 2 by the online learner with the paper's "
            "{y, gamma}, with the observed velocity and applied input added, and with those standardised: "
            + ", ".join(f"{m} {fmt_ci(g, 2)}" for m, g in feats) + ".")
    lines.append(
        f"- **Settings.** The learner was not tuned: c = {config.get('learner_c')}, RBF length scale "
        f"{config.get('learner_length_scale')} (in metres for the paper's features), budget {config.get('budget')}; "
        f"vehicles `tracking: {tracking}`, ground station `planner_state: {config.get('planner_state', 'reference')}`"
        " (the map below has both planner states and the mismatched vehicles).")
    return lines


def _planner_state_choice(summary: Summary, config: Mapping[str, Any]) -> list[str]:
    """Why the default planner state is what it is: linear compensation's position error for each, from the map."""
    delays = [f"{d:g}" for d in config.get("map_delays", [])]
    parts = []
    for vehicles in MAP_VEHICLES:
        errors = {ps: [_mean(summary, f"map.tracking_error_m.linear.{ps}.{vehicles}.{d}") for d in delays]
                  for ps in PLANNER_STATES}
        if any(v is None for values in errors.values() for v in values):
            return []
        parts.append(f"{vehicles}: " + ", ".join(
            f"{ps} {' / '.join(f'{v:.3f}' for v in errors[ps])} m" for ps in PLANNER_STATES))
    return [
        "- **Which state the planner feeds back** (`planner_state`). The position tracking error under linear "
        f"compensation on the map's waypoints, for downlink means {' / '.join(delays)} s, fed back the reference "
        "x* or the measured position: " + "; ".join(parts) + ". The planning model x(k+1) = x(k) + v u(k) is a "
        "model of the vehicles' trajectory reference, not of their positions; where the positions lag the "
        "reference (the mismatched vehicles), feeding them back drives the loop with a state the model does not "
        "describe. `reference` is the default for that reason; where the vehicles track their reference closely "
        "the two differ little."]


def validity_section(checks: Sequence[Mapping[str, Any]]) -> list[str]:
    """The instrument's validity checks (:mod:`netuav_sim.validity`) as a list: held, failed or not judged."""
    if not checks:
        return []
    mark = {True: "holds", False: "**FAILS**", None: "n/a"}
    failed = [c for c in checks if c["passed"] is False]
    lines = [f"{len(checks)} checks, {sum(c['passed'] is True for c in checks)} hold, {len(failed)} fail, "
             f"{sum(c['passed'] is None for c in checks)} not judged (figures, or one seed). (a) the zero-delay "
             "step settles within 5 % in at most 10 s with at most 5 % overshoot; (b) no method's planner-state "
             "error lies below the oracle's beyond noise (95 % interval of the paired difference entirely below "
             "0); (c) on every seed no compensation is no better than linear, and the oracle no better than no "
             "delay; (d) the headroom.", ""]
    lines += [f"- ({c['check']}) {c['where']}: {mark[c['passed']]}. {c['detail']}" for c in checks
              if c["check"] != "b" or c["passed"] is False]
    for state, label in ((True, "holds"), (None, "not judged (one seed: no interval)")):
        places = [c["where"] for c in checks if c["check"] == "b" and c["passed"] is state]
        if places:
            lines.append(f"- (b) {label} for {len(places)} method-places: " + ", ".join(places) + ".")
    return lines


def _map_table(summary: Summary, config: Mapping[str, Any]) -> list[str]:
    delays = [f"{d:g}" for d in config.get("map_delays", [])]
    if not delays:
        return []
    lines = ["| planner state | vehicles | row | " + " | ".join(f"{d} s" for d in delays) + " |",
             "|---|---|---|" + "---|" * len(delays)]
    for planner_state in PLANNER_STATES:
        for vehicles in MAP_VEHICLES:
            cell = f"{planner_state}.{vehicles}"
            for mode in ("online", "batch"):
                cells = [fmt_ci(summary.get(f"map.gap_closed.{mode}.{cell}.{d}"), 2) for d in delays]
                if any(c != "n/a" for c in cells):
                    lines.append(f"| {planner_state} | {vehicles} | gap closed, {mode} | " + " | ".join(cells) + " |")
            for key, label in (("linear_minus_oracle_m", "linear - oracle (m)"),
                               ("oracle_minus_nodelay_m", "oracle - no delay (m)")):
                row = [fmt_ci(summary.get(f"map.{cell}.{d}.{key}"), 4) for d in delays]
                if any(c != "n/a" for c in row):
                    lines.append(f"| {planner_state} | {vehicles} | {label} | " + " | ".join(row) + " |")
            row = [fmt(summary.get(f"map.tracking_error_m.linear.{cell}.{d}"), 3) for d in delays]
            if any(c != "n/a" for c in row):
                lines.append(f"| {planner_state} | {vehicles} | linear, position error (m) | " + " | ".join(row)
                             + " |")
    return lines


def _ns3_label(cell: str) -> tuple[str, str]:
    """(key part, reader's label) of an ns-3 cell ``<distance>/<UAVs>``."""
    where, fleet = cell.split("/")
    link = "Gaussian (the paper's)" if where == "gaussian" else f"ns-3 802.11, ground station {where} m away"
    return cell.replace("/", ".n"), f"{link}, {fleet} UAVs"


def _ns3_table(summary: Summary, config: Mapping[str, Any]) -> list[str]:
    cells = list(config.get("ns3_cells", []))
    if not any(f"ns3.gap_closed.online.{_ns3_label(c)[0]}" in summary for c in cells):
        return []
    lines = ["| link | downlink delay mean / p99 (ms) | delivered | age at use (s) | linear (m) | linear - oracle (m) "
             "| online - linear (m) | gap closed, online | batch - linear (m) | gap closed, batch |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for cell in cells:
        key, label = _ns3_label(cell)
        got = {name: _mean(summary, f"ns3.{name}.{key}") for name in
               ("downlink_delay_mean_s", "downlink_delay_p99_s", "downlink_delivered", "observation_age_mean_s")}
        if None in got.values():
            continue
        ms = {name: 1e3 * float(got[name] or 0.0) for name in ("downlink_delay_mean_s", "downlink_delay_p99_s")}
        lines.append(
            f"| {label} | {ms['downlink_delay_mean_s']:.1f} / {ms['downlink_delay_p99_s']:.1f} | "
            f"{got['downlink_delivered']:.3f} | {got['observation_age_mean_s']:.3f} | "
            f"{fmt(summary.get(f'ns3.tracking_error_m.linear.{key}'), 3)} | "
            f"{fmt_ci(summary.get(f'ns3.{key}.linear_minus_oracle_m'), 4)} | "
            f"{fmt_ci(summary.get(f'ns3.paired_minus_linear_m.online.{key}'), 4)} | "
            f"{fmt_ci(summary.get(f'ns3.gap_closed.online.{key}'), 2)} | "
            f"{fmt_ci(summary.get(f'ns3.paired_minus_linear_m.batch.{key}'), 4)} | "
            f"{fmt_ci(summary.get(f'ns3.gap_closed.batch.{key}'), 2)} |")
    return lines


def ns3_findings(summary: Summary, config: Mapping[str, Any]) -> list[str]:
    """Whether learning helps more or less under the ns-3 channel than under the paper's delays."""
    lines = []
    for cell in config.get("ns3_cells", []):
        key, label = _ns3_label(cell)
        gap = summary.get(f"ns3.{key}.linear_minus_oracle_m")
        diff = summary.get(f"ns3.paired_minus_linear_m.online.{key}")
        if not gap or not diff:
            continue
        if gap["ci95"][0] > 0:
            room = f"the oracle beats linear by {fmt_ci(gap, 4)} m"
        elif gap["ci95"][1] < 0:
            room = f"the oracle tracks *worse* than linear ({fmt_ci(gap, 4)} m), so there is no gap to close"
        else:
            room = f"linear - oracle {fmt_ci(gap, 4)} m is not distinguishable from 0"
        verdict = ("online beats linear" if _below_zero(diff) else
                   "online is worse than linear" if diff["ci95"][0] > 0 else "online does not differ from linear")
        line = f"- **{label}:** {room}; online - linear {fmt_ci(diff, 4)} m: {verdict} (95 % interval)."
        linear = summary.get(f"ns3.tracking_error_m.linear.{key}")
        if linear and linear.get("n", 0) > 1 and linear.get("std") == 0.0:
            line += (" Every seed gave the same errors: no packet's delay crossed a control tick, so nothing "
                     "random reached the loop. This is one realisation, and its interval has no width.")
        lines.append(line)
    return lines


def _bounded(summary: Summary, method: str) -> str:
    """Whether ``method`` lies between no compensation and the oracle on Fig. 2 (95 % intervals), and if not, how."""
    if method in ("none", "oracle", NO_DELAY):
        return "-"
    below = _below_zero(summary.get(f"fig2.mode_minus_oracle_m.{method}"))
    worse = _below_zero(summary.get(f"fig2.none_minus_mode_m.{method}"))
    if below:
        return "**below the oracle**"
    return "**worse than none**" if worse else "yes"


def leaderboard_table(summary: Summary) -> list[str]:
    """Every method of Fig. 2 (the paper's modes, feature variants, baselines, plugins) by the same numbers."""
    found = [k.removeprefix("fig2.tracking_error_m.") for k in summary if k.startswith("fig2.tracking_error_m.")]
    if not found:
        return []
    first = [m for m in (*FIG2_MODES, *FIG2_FEATURE_VARIANTS) if m in found]  # the paper's, then the rest
    methods = first + [m for m in found if m not in first and m != NO_DELAY] + \
        [m for m in found if m == NO_DELAY]
    lines = ["| method | Fig. 2 planner-state error (m) | Fig. 2 tracking error (m) | Fig. 2 gap closed | "
             "between none and oracle | Fig. 3 test error (m) | Fig. 3 gap closed | map: cells helped / with a gap | "
             "cost per step (ms) | samples kept | fallbacks |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for m in methods:
        reference = m in ("linear", "oracle")
        fig2_gap = "0 / 1 by definition" if reference else fmt_ci(summary.get(f"fig2.gap_closed.{m}"), 2)
        fig3_error = summary.get(f"fig3.test_tracking_error_m.{m}")
        fig3_gap = summary.get(f"fig3.gap_closed.{m}")
        cells = summary.get(f"map.cells_helped.{m}")
        map_cells = f"{cells['mean']:.0f} / {cells['n']}" if cells else "-"
        name = f"{m} (zero delay both ways: not a method)" if m == NO_DELAY else m
        lines.append(
            f"| {name} | {fmt_ci(summary.get(f'fig2.planner_tracking_error_m.{m}'), 3)} | "
            f"{fmt_ci(summary.get(f'fig2.tracking_error_m.{m}'), 3)} | {fig2_gap} | {_bounded(summary, m)} | "
            f"{fmt(fig3_error, 3) if fig3_error else '-'} | {fmt_ci(fig3_gap, 2) if fig3_gap else '-'} | {map_cells} | "
            f"{fmt(summary.get(f'fig2.step_ms.{m}'), 3)} | {fmt(summary.get(f'fig2.samples_kept.{m}'), 0)} | "
            f"{fmt(summary.get(f'fig2.fallbacks.{m}'), 0)} |")
    return lines


def _plot_ns3(out: Path, summary: Summary, config: Mapping[str, Any], plt: Any) -> str | None:
    """Per ns-3 cell: online - linear and batch - linear (mean, 95 % CI) beside linear - oracle, mm."""
    cells = [c for c in config.get("ns3_cells", []) if f"ns3.{_ns3_label(c)[0]}.linear_minus_oracle_m" in summary]
    if not cells:
        return None
    fig, ax = plt.subplots(figsize=(9, 4))
    x = np.arange(len(cells))
    for offset, (name, key, color) in zip((-0.25, 0.0, 0.25), (
            ("linear - oracle", "ns3.{}.linear_minus_oracle_m", "k"),
            ("online - linear", "ns3.paired_minus_linear_m.online.{}", _COLORS["online"]),
            ("batch - linear", "ns3.paired_minus_linear_m.batch.{}", _COLORS["batch"]))):
        stats = [summary[key.format(_ns3_label(c)[0])] for c in cells]
        mean = np.array([1e3 * st["mean"] for st in stats])
        err = np.array([[1e3 * (st["mean"] - st["ci95"][0]), 1e3 * (st["ci95"][1] - st["mean"])] for st in stats]).T
        ax.bar(x + offset, mean, 0.25, yerr=err, color=color, alpha=0.7, capsize=3, label=name)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xticks(x, [_ns3_label(c)[1].replace(", ground station", "\n").replace(" away", "") for c in cells],
                  fontsize=7)
    ax.set(ylabel="planner-state tracking error difference (mm), 95 % CI",
           title="learning under the ns-3 channel (negative: better than linear)")
    ax.legend(fontsize=7)
    return _save(fig, out, "ns3_cells.png", plt)


def _plot_map(out: Path, summary: Summary, config: Mapping[str, Any], plt: Any) -> str | None:
    delays = list(config.get("map_delays", []))
    if not delays or not any(k.startswith("map.gap_closed.") for k in summary):
        return None
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
    for ax, planner_state in zip(axes, PLANNER_STATES):
        for vehicles, style in zip(MAP_VEHICLES, ("-", "--", ":")):
            for mode in ("online", "batch"):
                stats = [summary.get(f"map.gap_closed.{mode}.{planner_state}.{vehicles}.{d:g}") for d in delays]
                mean = np.array([st["mean"] if st else np.nan for st in stats], dtype=float)
                low = np.array([st["ci95"][0] if st and st.get("ci95") else np.nan for st in stats], dtype=float)
                high = np.array([st["ci95"][1] if st and st.get("ci95") else np.nan for st in stats], dtype=float)
                ax.plot(delays, mean, style, marker="o", color=_COLORS[mode], label=f"{mode}, {vehicles}")
                ax.fill_between(delays, low, high, color=_COLORS[mode], alpha=0.1)
        ax.axhline(0, color="tab:red", lw=0.8, label="linear (0)")
        ax.axhline(1, color="k", lw=0.8, ls=":", label="oracle (1)")
        ax.set(xlabel="downlink delay mean (s)", title=f"planner state: {planner_state}")
    axes[0].set_ylabel("gap closed (mean, 95 % CI)")
    axes[0].legend(fontsize=6)
    return _save(fig, out, "map_gap_closed.png", plt)


def _table(summary: Summary, keys: Sequence[tuple[str, str]], digits: int = 4) -> list[str]:
    lines = ["| quantity | mean +- std | 95 % CI | n |", "|---|---|---|---|"]
    for key, label in keys:
        stat = summary.get(key)
        n = stat.get("n", "") if stat else ""
        ci = fmt_ci(stat, digits) if stat and "ci95" in stat else ""
        lines.append(f"| {label} (`{key}`) | {fmt(stat, digits)} | {ci} | {n} |")
    return lines


def _iteration_table(summary: Summary, prefix: str, columns: Sequence[tuple[str, str]]) -> list[str]:
    iters = sorted({k.rsplit(".", 1)[1] for k in summary if k.startswith(prefix) and ".iter_" in k})
    if not iters:
        return []
    lines = ["| iteration | " + " | ".join(label for _, label in columns) + " |", "|---|" + "---|" * len(columns)]
    for i in iters:
        cells = []
        for key, _ in columns:
            stat = summary.get(f"{key}.{i}")
            cells.append(fmt_ci(stat, 4) if stat and "ci95" in stat else fmt(stat, 0 if "samples" in key else 4))
        lines.append(f"| {int(i[5:])} | " + " | ".join(cells) + " |")
    return lines + [""]


def write_report(out: Path, summary: Summary, results: Sequence[Mapping[str, Any]], run: Mapping[str, Any],
                 plots: bool = True, notes: str = "", checks: Sequence[Mapping[str, Any]] = ()) -> Path:
    """Write the plots and ``report.md`` into ``out``; returns the report's path.

    ``checks`` are the instrument's validity checks (:func:`netuav_sim.validity.validity_checks`, as dicts).
    """
    out = Path(out)
    images: list[str] = []
    config = run.get("config", {})
    if plots:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        for plot in (_plot_fig1, _plot_fig2, _plot_fig3, _plot_fig4):
            name = plot(out, results, plt)
            if name:
                images.append(name)
        if (out / "fig2_bars.png").exists() and "fig2_compensation.png" in images:
            images.insert(images.index("fig2_compensation.png") + 1, "fig2_bars.png")
        for summary_plot in (_plot_map, _plot_ns3):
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
    md += _table(summary, keys) + [""]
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
    md += _table(summary, keys) + [""]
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
    md += _table(summary, keys) + [""]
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
    md += _table(summary, keys) + [""]
    md += _iteration_table(summary, "fig3.train_error_m.", [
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
    md += _table(summary, keys) + [""]
    md += _iteration_table(summary, "fig4.train_error_m.online.", [
        ("fig4.train_error_m.online", "train error online (m)"), ("fig4.train_error_m.linear", "linear (m)"),
        ("fig4.paired_online_minus_linear_m", "online - linear (m), 95 % CI"),
        (f"fig4.train_error_m.{FIG4_REFERENCE}", f"learner trained at {means[1]} s only (m)")])
    md += ["## When learning helps: a map", "",
           f"Gap closed (mean [95 % CI] over {config.get('map_seeds')} seeds) on the waypoint task for each planner "
           "state and vehicles: both UAVs of one profile with the default tracking, or `mismatched` (the two "
           "profiles with the mismatched tracking); downlink means "
           f"{list(config.get('map_delays', []))} s (variance 0.2), uplink N(0.7, 0.2), "
           f"{config.get('map_train_episodes')} training iterations of {config.get('map_duration_s')} s, then one test "
           "episode for every mode and one without delay. The linear - oracle rows are the denominators in "
           "metres, oracle - no delay what the uplink delay costs with the true state.", ""]
    md += _map_table(summary, config) + [""]
    ns3 = _ns3_table(summary, config)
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
    return path
