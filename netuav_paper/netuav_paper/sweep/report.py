"""A study's plots and markdown report, from its results table.

Grid studies: per metric, one figure with a panel per swept parameter (the
metric's mean over seeds and the other parameters against the parameter, one
line per mode, 95 % Student-t intervals over those tasks), and a table per
metric (point x mode, mean and interval over seeds); with ``linear`` and
``oracle`` among the modes also the gap closed of the others per point
(per seed first, :func:`netuav_paper.statistics.gap_closed`). Studies of
netuav_paper tasks: ``summary.json`` as ``scripts/reproduce.sh`` writes it
(:func:`netuav_paper.summary.summarize` over the tasks' results) and its
table, plus a figure per experiment of its metrics against the variant.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..statistics import gap_closed, mean_ci
from ..summary import summarize
from .study import Study
from .table import ResultsTable, finite_json

__all__ = ["write_study_report", "numeric"]

#: Columns that time the run rather than measure the system (left out of the plots).
TIMING_COLUMNS = ("wall_s", "train_wall_s", "step_ms", "episode_update_s")


def numeric(text: str) -> float | None:
    """A table cell as a number (None for text, empty or booleans)."""
    if text in ("", "True", "False"):
        return None
    try:
        return float(text)
    except ValueError:
        return None


def _interval(values: Sequence[float]) -> str:
    stat: dict[str, Any] = mean_ci(values)
    mean, n = float(stat["mean"]), int(stat["n"])
    lo, hi = (float(x) for x in stat["ci95"])
    if not math.isfinite(mean):
        return "-"
    return f"{mean:.4g} [{lo:.4g}, {hi:.4g}]" if n > 1 else f"{mean:.4g}"


def _ok_rows(table: ResultsTable) -> list[dict[str, str]]:
    return [r for r in table.rows.values() if not r.get("error")]


def _label(text: str) -> str:
    """A parameter value for a tick: a list of profiles as its distinct short names."""
    try:
        value = json.loads(text)
    except ValueError:
        return text.replace("crazyflie_", "")
    if isinstance(value, list):
        return ",".join(str(v).replace("crazyflie_", "") for v in dict.fromkeys(value))
    return text


def _axis(values: Sequence[str]) -> tuple[list[float], list[str] | None]:
    """x positions of parameter values: the numbers themselves, else 0, 1, ... with the values as labels."""
    order = list(dict.fromkeys(values))
    nums = [numeric(v) for v in order]
    if all(n is not None for n in nums):
        return [float(n) for n in nums if n is not None], None
    return [float(i) for i in range(len(order))], order


def _grid_figure(path: Path, metric: str, study: Study, rows: Sequence[dict[str, str]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    params = study.parameters or ("seed",)
    fig, axes = plt.subplots(1, len(params), figsize=(4.2 * len(params), 3.4), squeeze=False)
    for ax, param in zip(axes[0], params):
        order = list(dict.fromkeys(r[param] for r in rows))
        xs, labels = _axis(order)
        for mode in study.modes:
            means, lows, highs = [], [], []
            for value in order:
                vals = [numeric(r[metric]) for r in rows if r["mode"] == mode and r[param] == value]
                stat = mean_ci([v for v in vals if v is not None])
                means.append(float(stat["mean"]))  # type: ignore[arg-type]
                lows.append(float(stat["ci95"][0]))  # type: ignore[index]
                highs.append(float(stat["ci95"][1]))  # type: ignore[index]
            ax.plot(xs, means, marker="o", label=mode)
            ax.fill_between(xs, lows, highs, alpha=0.2)
        ax.set_xlabel(param)
        ax.set_ylabel(metric)
        if labels is not None:
            ax.set_xticks(xs, [_label(label) for label in labels], fontsize=7)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"{study.name}: {metric} (mean, 95 % interval over seeds and the other parameters)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _points(study: Study, rows: Sequence[dict[str, str]]) -> list[tuple[str, ...]]:
    return list(dict.fromkeys(tuple(r[p] for p in study.parameters) for r in rows))


def _grid_sections(study: Study, rows: Sequence[dict[str, str]]) -> list[str]:
    lines: list[str] = []
    points = _points(study, rows)
    header = [*study.parameters, *study.modes] if study.parameters else ["(base)", *study.modes]
    for metric in study.metrics:
        lines += [f"### {metric}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for point in points:
            cells = list(point) or ["base"]
            for mode in study.modes:
                vals = [numeric(r[metric]) for r in rows
                        if r["mode"] == mode and tuple(r[p] for p in study.parameters) == point]
                cells.append(_interval([v for v in vals if v is not None]))
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    others = [m for m in study.modes if m not in ("linear", "oracle")]
    if {"linear", "oracle"} <= set(study.modes) and others and "tracking_error_m" in study.metrics:
        lines += ["### gap closed (tracking error; 0 is linear, 1 the oracle bound)", "",
                  "| " + " | ".join([*(study.parameters or ("(base)",)), *others]) + " |",
                  "|" + "---|" * (len(study.parameters or ("",)) + len(others))]
        for point in points:
            by: dict[tuple[str, str], float] = {}
            for r in rows:
                if tuple(r[p] for p in study.parameters) == point:
                    value = numeric(r["tracking_error_m"])
                    if value is not None:
                        by[(r["mode"], r["seed"])] = value
            seeds = sorted({s for _, s in by}, key=lambda s: numeric(s) or 0.0)
            cells = list(point) or ["base"]
            for mode in others:
                gaps = [gap_closed(by[("linear", s)], by[(mode, s)], by[("oracle", s)]) for s in seeds
                        if ("linear", s) in by and (mode, s) in by and ("oracle", s) in by]
                cells.append(_interval(gaps))
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def _experiment_figure(path: Path, experiment: str, rows: Sequence[dict[str, str]], columns: Sequence[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(columns)
    cols = min(3, n)
    fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(4.2 * cols, 3.0 * ((n + cols - 1) // cols)),
                             squeeze=False)
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    for ax, column in zip(axes.flat, columns):
        means, lows, highs = [], [], []
        for v in variants:
            vals = [numeric(r.get(column, "")) for r in rows if r["variant"] == v]
            stat = mean_ci([x for x in vals if x is not None])
            means.append(float(stat["mean"]))  # type: ignore[arg-type]
            lows.append(float(stat["ci95"][0]))  # type: ignore[index]
            highs.append(float(stat["ci95"][1]))  # type: ignore[index]
        xs = list(range(len(variants)))
        ax.errorbar(xs, means, yerr=[[m - lo for m, lo in zip(means, lows)], [hi - m for m, hi in zip(means, highs)]],
                    fmt="o", capsize=3)
        ax.set_xticks(xs, [v.replace("crazyflie_", "") for v in variants], rotation=45, ha="right", fontsize=6)
        ax.set_title(column, fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle(f"{experiment}: mean and 95 % interval over seeds, per variant", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _experiment_columns(rows: Sequence[dict[str, str]], skip: set[str]) -> list[str]:
    """Numeric metric columns every row of ``rows`` has (at most 12)."""
    names = [c for c in rows[0] if c not in skip and c not in TIMING_COLUMNS]
    keep = [c for c in names if all(numeric(r.get(c, "")) is not None for r in rows)]
    return keep[:12]


def _fmt_stat(stat: Mapping[str, Any]) -> str:
    mean = stat.get("mean")
    if mean is None or (isinstance(mean, float) and not math.isfinite(mean)):
        return "-"
    ci = stat.get("ci95")
    extra = f" [{ci[0]:.4g}, {ci[1]:.4g}]" if ci and ci[0] is not None else f" +- {stat.get('std', 0):.3g}"
    return f"{mean:.4g}{extra} (n {stat.get('n')})"


def write_study_report(out: Path, study: Study, table: ResultsTable, plots: bool = True) -> None:
    """``report.md`` and the plots (and ``summary.json`` for experiments) in ``out``."""
    rows = _ok_rows(table)
    failed = [r for r in table.rows.values() if r.get("error")]
    lines = [f"# Study {study.name}", "", study.description.strip(), "",
             f"{len(table.rows)} of {len(study.tasks)} tasks in `results.csv`: {len(rows)} succeeded, "
             f"{len(failed)} failed. Per-task results: `tasks/<task_key>.json`.", ""]
    if failed:
        lines += ["## Failed tasks", "", "| task | error |", "|---|---|"]
        lines += [f"| {r['label']} | {r['error'].replace('|', '/')} |" for r in failed] + [""]
    figures: list[str] = []
    if study.kind == "grid":
        if plots and rows:
            for metric in study.metrics:
                name = f"{metric}.png"
                _grid_figure(out / name, metric, study, rows)
                figures.append(name)
        lines += ["## Results (mean [95 % interval] over seeds)", "", *_grid_sections(study, rows)]
    else:
        assert study.config is not None
        results = [res for r in rows if (res := table.result(r["task_key"])) is not None]
        summary = summarize(results, study.config) if results else {}
        (out / "summary.json").write_text(json.dumps(finite_json(summary), indent=2, sort_keys=True) + "\n")
        skip = {"task_key", "label", "error", "experiment", "variant", "seed"}
        for experiment in dict.fromkeys(r["experiment"] for r in rows):
            erows = [r for r in rows if r["experiment"] == experiment]
            columns = _experiment_columns(erows, skip)
            if plots and columns:
                name = f"{experiment}.png"
                _experiment_figure(out / name, experiment, erows, columns)
                figures.append(name)
        lines += ["## Summary (`summary.json`, as scripts/reproduce.sh writes it)", "", "| key | value |", "|---|---|"]
        lines += [f"| {k} | {_fmt_stat(v)} |" for k, v in sorted(summary.items()) if isinstance(v, Mapping)] + [""]
    if figures:
        lines += ["## Plots", ""] + [f"![{f}]({f})" for f in figures] + [""]
    by_mode: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        wall = numeric(r.get("wall_s", ""))
        if wall is not None:
            by_mode[r.get("mode") or r.get("experiment", "")].append(wall)
    lines += ["## Task time (s, per task)", "", "| group | tasks | mean | total |", "|---|---|---|---|"]
    lines += [f"| {k} | {len(v)} | {sum(v) / len(v):.2f} | {sum(v):.1f} |" for k, v in by_mode.items()] + [""]
    (out / "report.md").write_text("\n".join(lines))
