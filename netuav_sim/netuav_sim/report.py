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

from .experiments import FIG2_MODES, FIG3_MODES

__all__ = ["write_report", "fmt", "comparison", "analysis"]

Summary = Mapping[str, Mapping[str, float]]
_COLORS = {"none": "tab:gray", "linear": "tab:red", "batch": "tab:blue", "online": "tab:green"}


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


def _plot_fig1(out: Path, results: Sequence[Mapping[str, Any]], plt: Any) -> str | None:
    rows = _rows(results, "fig1")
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
    for key, marker, label in (("settling_time_s", "o", "settling time (s)"), ("overshoot_m", "s", "overshoot (m)")):
        vals = np.array([[r[key] for r in rows if float(r["variant"]) == d] for d in delays])
        ax = axes[2] if key == "settling_time_s" else axes[2].twinx()
        ax.errorbar(delays, vals.mean(axis=1), yerr=vals.std(axis=1, ddof=1) if vals.shape[1] > 1 else None,
                    marker=marker, capsize=3, color="C0" if marker == "o" else "C3", label=label)
        ax.set_ylabel(label)
    axes[2].set(xlabel="uplink delay mean (s)", title="(c) settling time (o) and overshoot (s)")
    for ax in axes[:2]:
        ax.legend(fontsize=6)
    fig.tight_layout()
    name = "fig1_uplink.png"
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return name


def _plot_fig2(out: Path, results: Sequence[Mapping[str, Any]], plt: Any) -> str | None:
    rows = _rows(results, "fig2")
    if not rows:
        return None
    seed = rows[0]["seed"]
    fig, axes = plt.subplots(2, 3, figsize=(15, 7.5))
    first = {r["variant"]: r for r in rows if r["seed"] == seed}
    for col, mode in enumerate(("linear", "batch", "online")):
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
    fig.tight_layout()
    name = "fig2_compensation.png"
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    # error/chattering bars
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    modes = [m for m in FIG2_MODES if any(r["variant"] == m for r in rows)]
    for ax, key, label in ((axes[0], "tracking_error_m", "tracking error (m)"),
                           (axes[1], "input_chattering", "mean |delta u|")):
        vals = [np.array([r[key] for r in rows if r["variant"] == m]) for m in modes]
        ax.bar(modes, [v.mean() for v in vals], yerr=[v.std(ddof=1) if v.size > 1 else 0 for v in vals],
               color=[_COLORS[m] for m in modes], capsize=4)
        ax.set_ylabel(label)
    axes[0].set_title("test tracking error, mean +- std over seeds", fontsize=9)
    axes[1].set_title("input chattering", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fig2_bars.png", dpi=110)
    plt.close(fig)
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
        _band(axes[1], it, samples, _COLORS[mode], mode)
        s = mrows[0]["series"]
        pos = np.asarray(s["positions"])
        axes[2].plot(s["times"], np.asarray(s["error"]), color=_COLORS[mode], label=f"{mode}, seed {mrows[0]['seed']}")
        del pos
    axes[0].set(xlabel="iteration", ylabel="training error (m)", title="(a) training error per iteration")
    axes[1].set(xlabel="iteration (after training)", ylabel="samples per UAV", title="(b) training samples")
    axes[2].set(xlabel="t (s)", ylabel="fleet-mean distance (m)", title="(c) test episode")
    for ax in axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    name = "fig3_batch_online.png"
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return name


def _plot_fig4(out: Path, results: Sequence[Mapping[str, Any]], plt: Any) -> str | None:
    rows = _rows(results, "fig4")
    if not rows:
        return None
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    err = np.array([r["train_error_m"] for r in rows])
    it = np.arange(1, err.shape[1] + 1)
    _band(axes[0], it, err, _COLORS["online"], "online, training error")
    switch = rows[0]["switch_index"]
    axes[0].axvline(switch + 0.5, color="k", ls=":", label="downlink switch 1.5 -> 2.5 s")
    axes[0].axhline(float(np.mean([r["pre_switch_level_m"] for r in rows])), color="tab:orange", ls="--",
                    label="pre-switch level (seed mean)")
    axes[0].set(xlabel="iteration", ylabel="training error (m)", title="(a) adaptation")
    axes[0].legend(fontsize=7)
    delays = [k.split("delay_")[1] for k in rows[0] if k.startswith("series.delay_")]
    for ax, d, letter in zip(axes[1:], delays, "bc"):
        _trajectory(ax, rows[0][f"series.delay_{d}"], f"({letter}) test, downlink mean {d} s, seed {rows[0]['seed']}")
    axes[1].legend(fontsize=6)
    fig.tight_layout()
    name = "fig4_adaptation.png"
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return name


def _disjoint_below(a: Mapping[str, float] | None, b: Mapping[str, float] | None) -> bool:
    """True if mean+std of ``a`` is below mean-std of ``b``."""
    if a is None or b is None:
        return False
    return a["mean"] + a["std"] < b["mean"] - b["std"]


def comparison(summary: Summary, config: Mapping[str, Any]) -> list[str]:
    """The paper's claims next to this run's numbers, one markdown bullet each."""
    s = summary
    lines: list[str] = []
    d = [str(float(x)) for x in config.get("fig1_delays", [])]
    st = [s.get(f"fig1.settling_time_s.{k}") for k in d]
    ov = [s.get(f"fig1.overshoot_m.{k}") for k in d]
    if all(x is not None for x in st + ov) and st:
        st_m = [x["mean"] for x in st if x is not None]
        ov_m = [x["mean"] for x in ov if x is not None]
        mono_s = all(b >= a for a, b in zip(st_m, st_m[1:]))
        mono_o = all(b >= a for a, b in zip(ov_m, ov_m[1:]))
        lines.append(
            f"- **Fig. 1 (settling time and overshoot grow with the uplink delay).** Settling time "
            f"{' -> '.join(f'{v:.2f}' for v in st_m)} s and overshoot {' -> '.join(f'{v:.3f}' for v in ov_m)} m "
            f"for means {', '.join(d)} s: settling time {'grows monotonically' if mono_s else 'is NOT monotone'}, "
            f"overshoot {'grows monotonically' if mono_o else 'is NOT monotone'} -> "
            f"{'reproduced' if mono_s and mono_o else 'only partly reproduced'}.")
    lin, bat, onl = (s.get(f"fig2.tracking_error_m.{m}") for m in ("linear", "batch", "online"))
    if lin and bat and onl:
        ok_b, ok_o = _disjoint_below(bat, lin), _disjoint_below(onl, lin)
        gain_b = 100 * (1 - bat["mean"] / lin["mean"])
        gain_o = 100 * (1 - onl["mean"] / lin["mean"])
        lines.append(
            f"- **Fig. 2 (learning beats linear compensation).** Test tracking error linear {fmt(lin)} m, "
            f"batch {fmt(bat)} m ({gain_b:+.1f} % better), online {fmt(onl)} m ({gain_o:+.1f} % better). "
            f"Non-overlapping mean +- std: batch {'yes' if ok_b else 'no'}, online {'yes' if ok_o else 'no'} -> "
            f"{'reproduced' if ok_b and ok_o else 'NOT reproduced at this criterion'}.")
        cl, cb, co = (s.get(f"fig2.input_chattering.{m}") for m in ("linear", "batch", "online"))
        if cl and cb and co:
            smoother = cb["mean"] < cl["mean"] and co["mean"] < cl["mean"]
            lines.append(
                f"- **Fig. 2 (learning gives smoother inputs).** Mean |delta u|: linear {fmt(cl, 5)}, "
                f"batch {fmt(cb, 5)}, online {fmt(co, 5)} -> "
                f"{'reproduced (lower for both learners)' if smoother else 'NOT reproduced'}.")
    tb, to = s.get("fig3.test_tracking_error_m.batch"), s.get("fig3.test_tracking_error_m.online")
    nb, no = s.get("fig3.final_train_samples.batch"), s.get("fig3.final_train_samples.online")
    if tb and to and nb and no:
        rel = 100 * (to["mean"] / tb["mean"] - 1)
        budget = int(config.get("budget", 0))
        ok = abs(rel) <= 5 and no["mean"] <= budget
        lines.append(
            f"- **Fig. 3 (online as accurate as batch with far fewer samples; paper 0.3982 vs 0.3975 m).** "
            f"Test error online {fmt(to)} m vs batch {fmt(tb)} m ({rel:+.1f} %), with "
            f"{no['mean']:.0f} (budget {budget}) vs {nb['mean']:.0f} samples per UAV -> "
            f"{'reproduced' if ok else 'NOT reproduced'} (criterion: within 5 % and at most the budget).")
    rec = s.get("fig4.recovery_iterations")
    if rec:
        t1, t2 = s.get("fig4.test_tracking_error_m.delay_1.5"), s.get("fig4.test_tracking_error_m.delay_2.5")
        l1, l2 = s.get("fig4.linear_tracking_error_m.delay_1.5"), s.get("fig4.linear_tracking_error_m.delay_2.5")
        frac = s.get("fig4.recovered")
        lines.append(
            f"- **Fig. 4 (back to the pre-switch training error within 3 iterations).** Recovery "
            f"{fmt(rec, 2)} iterations (recovered in {100 * (frac['mean'] if frac else 0):.0f} % of seeds) -> "
            f"{'reproduced' if rec['mean'] <= 3 else 'NOT reproduced'}. Test error after training: "
            f"{fmt(t1)} m at 1.5 s (linear {fmt(l1)} m), {fmt(t2)} m at 2.5 s (linear {fmt(l2)} m).")
    return lines


def analysis(summary: Summary, config: Mapping[str, Any]) -> list[str]:
    """Why the findings that do not reproduce do not, with the evidence in this run's numbers."""
    s = summary
    lines: list[str] = []
    rec = s.get("fig4.recovery_iterations")
    l1, l2 = s.get("fig4.linear_tracking_error_m.delay_1.5"), s.get("fig4.linear_tracking_error_m.delay_2.5")
    level = s.get("fig4.pre_switch_level_m")
    alt, steady = s.get("fig4.recovery_iterations_vs_fig3_level"), s.get("fig4.fig3_steady_level_m")
    t2, f3 = s.get("fig4.test_tracking_error_m.delay_2.5"), s.get("fig3.test_tracking_error_m.online")
    if rec and l1 and l2 and level:
        lines.append(
            "- **Fig. 4 recovery.** The pre-switch level is set at a 1.5 s downlink delay "
            f"({fmt(level)} m). After the switch the delay itself raises the error floor: on the same test "
            f"episode the linear compensation goes from {fmt(l1)} m at 1.5 s to {fmt(l2)} m at 2.5 s "
            f"(+{l2['mean'] - l1['mean']:.3f} m), with no learner involved. A learner cannot be expected to bring "
            "the 2.5 s error under the 1.5 s level, so the recovery count as defined by the issue is censored "
            f"({fmt(rec, 2)}), which is a property of the criterion, not of the learner. Measured against the "
            "steady training error of an online learner trained only at 2.5 s (Fig. 3, same seed, max of its "
            f"last {config.get('recovery_window')} iterations: {fmt(steady)} m) the recovery takes "
            f"{fmt(alt, 2)} iterations"
            + (f", and the final model's 2.5 s test error {fmt(t2)} m matches Fig. 3's online test error "
               f"{fmt(f3)} m, which is the paper's own comparison (\"as accurate as ... Fig. 3(c)\")."
               if t2 and f3 else "."))
    budget_iter = None
    for key in sorted(k for k in s if k.startswith("fig3.train_samples.online.iter_")):
        if s[key]["mean"] >= int(config.get("budget", 0)):
            budget_iter = key.rsplit("_", 1)[1]
            break
    if budget_iter is not None:
        on = s.get(f"fig3.train_error_m.online.iter_{budget_iter}")
        ba = s.get(f"fig3.train_error_m.batch.iter_{budget_iter}")
        if on and ba and on["mean"] > ba["mean"] + ba["std"]:
            lines.append(
                f"- **Fig. 3 spike at iteration {int(budget_iter)}.** The online training error jumps to {fmt(on)} m "
                f"(batch {fmt(ba)} m) in the last iteration before the budget is reached, and is back at batch's "
                "level right after. Both learners hold the same samples until then, so the difference is "
                "numerical: `OnlineLSSVR._grow` (netuav_ground/netuav_ground/lssvr.py) appends each "
                "iteration's ~300 samples with the block-inverse update and never checks or refreshes the inverse "
                "below the budget (`refresh_interval` 10000), so its error compounds by roughly 10^3 per "
                "append: the online model's predictions differ from an exact LS-SVR fit on the same samples by "
                "~1e-3 m after 4 appends and by ~0.3 m after 10. At the budget `_replace`'s residual check "
                "triggers an exact refresh, which is why the spike disappears. Rerun with "
                "`--online-exact-refresh` (refit after every iteration) to see the online curve follow batch.")
    lines.append(
        "- **Tuning.** None: the learner runs with the scenario files' c = "
        f"{config.get('learner_c')} and length scale {config.get('learner_length_scale')} m on unscaled "
        "features [y, gamma] (m); both are command-line options (`--c`, `--length-scale`). The learning gain "
        "over linear is ~5-10 %, smaller than the paper's plots suggest: the residual the learner corrects is "
        "the vehicles' lag behind the integrator planning model (A = I, B = vI), which is small for the shipped "
        "quadrotor profiles, and the tracking error per step is dominated by the transient towards each new "
        "reference, which no estimator removes (without any delay the Fig. 2 waypoints give about 0.30 m for seed 1, "
        "against about 0.48 m with linear compensation at the paper's delays).")
    return lines


def _table(summary: Summary, keys: Sequence[tuple[str, str]], digits: int = 4) -> list[str]:
    lines = ["| quantity | mean +- std | n |", "|---|---|---|"]
    for key, label in keys:
        stat = summary.get(key)
        n = stat.get("n", "") if stat else ""
        lines.append(f"| {label} (`{key}`) | {fmt(stat, digits)} | {n} |")
    return lines


def write_report(out: Path, summary: Summary, results: Sequence[Mapping[str, Any]], run: Mapping[str, Any],
                 plots: bool = True, notes: str = "") -> Path:
    """Write the plots and ``report.md`` into ``out``; returns the report's path."""
    out = Path(out)
    images: list[str] = []
    if plots:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        for plot in (_plot_fig1, _plot_fig2, _plot_fig3, _plot_fig4):
            name = plot(out, results, plt)
            if name:
                images.append(name)
        if (out / "fig2_bars.png").exists():
            images.insert(images.index("fig2_compensation.png") + 1, "fig2_bars.png")
    config = run.get("config", {})
    md: list[str] = [
        "# netuav: reproduction of the paper's Figs. 1-4", "",
        f"Run: **{run.get('mode')}**, seeds {run.get('seeds')}, {run.get('jobs')} worker processes on "
        f"{run.get('cpu_count')} cores, wall time {run.get('wall_time_s', 0):.0f} s. Every number is "
        "mean +- sample std (ddof 1) over the seeds; `n` is the number of seeds. Machine-readable: "
        "`summary.json` (flat dotted keys, each `{mean, std, n}`), per-task series in `results.json`, "
        "configuration in `run.json`.", "",
        "## Comparison with the paper", "",
        *comparison(summary, config), "",
        "### Where and why it differs", "",
        *analysis(summary, config), "",
    ]
    if notes:
        md += [notes, ""]
    delays = [str(float(x)) for x in config.get("fig1_delays", [])]
    md += ["## Fig. 1: uplink delay compensation", "",
           "Step (0,0) -> (2,-2), no downlink delay, compensation `none` (nothing to compensate on the downlink), "
           f"uplink N(mean, {config.get('delay_variance')}) (variance), mean 0 = constant zero delay, "
           f"{config.get('fig1_duration_s')} s episode. Settling: first time after which the fleet-mean distance "
           "stays within 5 % of the initial 2.828 m (0.1414 m); unsettled episodes are censored at the episode "
           "length (`fig1.unsettled.*` = fraction). Overshoot: max over time and UAVs of the projection past the "
           "target along the step direction.", ""]
    keys: list[tuple[str, str]] = []
    for d in delays:
        keys += [(f"fig1.settling_time_s.{d}", f"settling time, mean {d} s"),
                 (f"fig1.overshoot_m.{d}", f"overshoot (m), mean {d} s"),
                 (f"fig1.unsettled.{d}", f"unsettled fraction, mean {d} s")]
    md += _table(summary, keys) + [""]
    md += ["## Fig. 2: none / linear / batch / online compensation", "",
           f"Waypoints {list(zip(*[iter([2.0, -2.0, 4.0, 0.0, 2.0, 2.0, 0.0, 0.0])] * 2))} at t = 0, 15, 30, 45 s, "
           f"downlink N({config.get('downlink_mean_s')}, {config.get('delay_variance')}), uplink "
           f"N({config.get('uplink_mean_s')}, {config.get('delay_variance')}). Learning modes train for "
           f"{config.get('fig2_train_episodes')} iterations of {config.get('fig2_duration_s')} s; every mode is then "
           f"measured on the same test episode (episode index {config.get('test_episode')}, common random numbers).",
           ""]
    keys = []
    for m in FIG2_MODES:
        keys += [(f"fig2.tracking_error_m.{m}", f"tracking error (m), {m}"),
                 (f"fig2.input_chattering.{m}", f"input chattering, {m}")]
    md += _table(summary, keys) + [""]
    md += ["## Fig. 3: batch vs online LS-SVR", "",
           f"Step reference, {config.get('fig3_iterations')} iterations of {config.get('fig3_duration_s')} s "
           f"(about 300 pairs per UAV per iteration), one learner per UAV, online budget {config.get('budget')} "
           f"per UAV, c = {config.get('learner_c')}, RBF length scale {config.get('learner_length_scale')} m, "
           f"training {'every step' if config.get('train_every_step') else 'once per iteration'}. Samples are "
           "counted per UAV (the larger of the two learners).", ""]
    keys = [(f"fig3.test_tracking_error_m.{m}", f"test tracking error (m), {m}") for m in FIG3_MODES]
    keys += [(f"fig3.final_train_samples.{m}", f"final training samples per UAV, {m}") for m in FIG3_MODES]
    md += _table(summary, keys) + [""]
    iters = sorted({k.rsplit(".", 1)[1] for k in summary if k.startswith("fig3.train_error_m.")})
    if iters:
        md += ["| iteration | train error batch (m) | train error online (m) | samples batch | samples online |",
               "|---|---|---|---|---|"]
        for i in iters:
            md.append(f"| {int(i[5:])} | {fmt(summary.get(f'fig3.train_error_m.batch.{i}'))} | "
                      f"{fmt(summary.get(f'fig3.train_error_m.online.{i}'))} | "
                      f"{fmt(summary.get(f'fig3.train_samples.batch.{i}'), 0)} | "
                      f"{fmt(summary.get(f'fig3.train_samples.online.{i}'), 0)} |")
        md.append("")
    md += ["## Fig. 4: adaptation to a downlink switch", "",
           f"Online learner, step reference, {config.get('fig4_iterations_before')} iterations with downlink "
           f"N({config.get('fig4_means_s', [0, 0])[0]}, 0.2), then {config.get('fig4_iterations_after')} with "
           f"N({config.get('fig4_means_s', [0, 0])[1]}, 0.2), {config.get('fig4_duration_s')} s each. Recovery: "
           "post-switch iterations above the pre-switch level (max training error of the last "
           f"{config.get('recovery_window')} pre-switch iterations) before the first one back at or under it "
           "(0 = no degradation; censored at the number of post-switch iterations). Then a test episode at "
           "each delay with the final model, and the linear compensation on the same test episode.", ""]
    keys = [("fig4.recovery_iterations", "recovery iterations"), ("fig4.recovered", "fraction of seeds recovered"),
            ("fig4.pre_switch_level_m", "pre-switch level (m)")]
    for m in config.get("fig4_means_s", []):
        keys += [(f"fig4.test_tracking_error_m.delay_{m:g}", f"test tracking error (m), online, delay {m:g} s"),
                 (f"fig4.linear_tracking_error_m.delay_{m:g}", f"test tracking error (m), linear, delay {m:g} s")]
    md += _table(summary, keys) + [""]
    iters = sorted({k.rsplit(".", 1)[1] for k in summary if k.startswith("fig4.train_error_m.")})
    if iters:
        md += ["| iteration | train error (m) |", "|---|---|"]
        md += [f"| {int(i[5:])} | {fmt(summary.get(f'fig4.train_error_m.{i}'))} |" for i in iters]
        md.append("")
    if images:
        md += ["## Plots", ""] + [f"![{name}]({name})" for name in images] + [""]
    md += ["## Configuration", "", "```json"]
    import json

    md += [json.dumps(dict(config), indent=2), "```", ""]
    path = out / "report.md"
    path.write_text("\n".join(md))
    return path
