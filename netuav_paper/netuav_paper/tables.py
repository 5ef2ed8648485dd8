"""The report's markdown tables: quantities, iterations, the learning map, the ns-3 cells and the leaderboard."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from .config import FIG2_FEATURE_VARIANTS, FIG2_MODES, MAP_VEHICLES, NO_DELAY, PLANNER_STATES
from .formatting import Summary, below_zero, fmt, fmt_ci, ns3_label, summary_mean

__all__ = ["quantity_table", "iteration_table", "map_table", "ns3_table", "leaderboard_table"]


def quantity_table(summary: Summary, keys: Sequence[tuple[str, str]], digits: int = 4) -> list[str]:
    lines = ["| quantity | mean +- std | 95 % CI | n |", "|---|---|---|---|"]
    for key, label in keys:
        stat = summary.get(key)
        n = stat.get("n", "") if stat else ""
        ci = fmt_ci(stat, digits) if stat and "ci95" in stat else ""
        lines.append(f"| {label} (`{key}`) | {fmt(stat, digits)} | {ci} | {n} |")
    return lines


def iteration_table(summary: Summary, prefix: str, columns: Sequence[tuple[str, str]]) -> list[str]:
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


def map_table(summary: Summary, config: Mapping[str, Any]) -> list[str]:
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


def ns3_table(summary: Summary, config: Mapping[str, Any]) -> list[str]:
    cells = list(config.get("ns3_cells", []))
    if not any(f"ns3.gap_closed.online.{ns3_label(c)[0]}" in summary for c in cells):
        return []
    lines = ["| link | downlink delay mean / p99 (ms) | delivered | age at use (s) | linear (m) | linear - oracle (m) "
             "| online - linear (m) | gap closed, online | batch - linear (m) | gap closed, batch |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for cell in cells:
        key, label = ns3_label(cell)
        got = {name: summary_mean(summary, f"ns3.{name}.{key}") for name in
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


def _bounded(summary: Summary, method: str) -> str:
    """Whether ``method`` lies between no compensation and the oracle on Fig. 2 (95 % intervals), and if not, how."""
    if method in ("none", "oracle", NO_DELAY):
        return "-"
    to_oracle = summary.get(f"fig2.mode_minus_oracle_m.{method}")
    to_none = summary.get(f"fig2.none_minus_mode_m.{method}")
    if not to_oracle or not to_none or min(int(to_oracle.get("n", 0)), int(to_none.get("n", 0))) < 2:
        return "n/a"  # no paired interval on both sides: nothing to judge
    below, worse = below_zero(to_oracle), below_zero(to_none)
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
