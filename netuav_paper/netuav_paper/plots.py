"""The report's plots: seed-mean curves with a +- std band, and single-episode trajectories of the first seed.

Each ``plot_*`` writes one PNG into the output directory and returns its
name (None when the results hold nothing to plot); ``plt`` is
``matplotlib.pyplot``, imported by the caller.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .config import FIG2_MODES, FIG3_MODES, FIG4_REFERENCE, MAP_VEHICLES, MISMATCHED, PLANNER_STATES
from .formatting import Summary, ns3_label

__all__ = ["plot_fig1", "plot_fig2", "plot_fig3", "plot_fig4", "plot_ns3", "plot_map"]


_COLORS = {"none": "tab:gray", "linear": "tab:red", "batch": "tab:blue", "online": "tab:green", "oracle": "k",
           "online_2.5": "tab:purple"}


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


def plot_fig1(out: Path, results: Sequence[Mapping[str, Any]], plt: Any) -> str | None:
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


def plot_fig2(out: Path, results: Sequence[Mapping[str, Any]], plt: Any) -> str | None:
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


def plot_fig3(out: Path, results: Sequence[Mapping[str, Any]], plt: Any) -> str | None:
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


def plot_fig4(out: Path, results: Sequence[Mapping[str, Any]], plt: Any) -> str | None:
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


def plot_ns3(out: Path, summary: Summary, config: Mapping[str, Any], plt: Any) -> str | None:
    """Per ns-3 cell: online - linear and batch - linear (mean, 95 % CI) beside linear - oracle, mm."""
    cells = [c for c in config.get("ns3_cells", []) if f"ns3.{ns3_label(c)[0]}.linear_minus_oracle_m" in summary]
    if not cells:
        return None
    fig, ax = plt.subplots(figsize=(9, 4))
    x = np.arange(len(cells))
    for offset, (name, key, color) in zip((-0.25, 0.0, 0.25), (
            ("linear - oracle", "ns3.{}.linear_minus_oracle_m", "k"),
            ("online - linear", "ns3.paired_minus_linear_m.online.{}", _COLORS["online"]),
            ("batch - linear", "ns3.paired_minus_linear_m.batch.{}", _COLORS["batch"]))):
        stats = [summary[key.format(ns3_label(c)[0])] for c in cells]
        mean = np.array([1e3 * st["mean"] for st in stats])
        err = np.array([[1e3 * (st["mean"] - st["ci95"][0]), 1e3 * (st["ci95"][1] - st["mean"])] for st in stats]).T
        ax.bar(x + offset, mean, 0.25, yerr=err, color=color, alpha=0.7, capsize=3, label=name)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xticks(x, [ns3_label(c)[1].replace(", ground station", "\n").replace(" away", "") for c in cells],
                  fontsize=7)
    ax.set(ylabel="planner-state tracking error difference (mm), 95 % CI",
           title="learning under the ns-3 channel (negative: better than linear)")
    ax.legend(fontsize=7)
    return _save(fig, out, "ns3_cells.png", plt)


def plot_map(out: Path, summary: Summary, config: Mapping[str, Any], plt: Any) -> str | None:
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
