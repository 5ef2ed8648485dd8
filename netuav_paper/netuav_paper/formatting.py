"""How the report writes a summary entry, and the names of an ns-3 cell: shared by its prose, tables and plots."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["Summary", "fmt", "fmt_ci", "below_zero", "summary_mean", "ns3_label"]


Summary = Mapping[str, Any]  # key -> {mean, std, n[, ci95]}, and source_digest


def fmt(stat: Mapping[str, float] | None, digits: int = 4) -> str:
    """``mean +- std`` of a summary entry (``n/a`` if missing)."""
    if stat is None or stat.get("mean") is None:
        return "n/a"
    return f"{stat['mean']:.{digits}f} +- {stat['std']:.{digits}f}"


def fmt_ci(stat: Mapping[str, Any] | None, digits: int = 3) -> str:
    """``mean [low, high]`` of an entry with a 95 % interval (``n/a`` if missing or undefined)."""
    if stat is None or stat.get("mean") is None or not np.isfinite(stat["mean"]):
        return "n/a"
    if stat.get("unresolved"):  # a gap closed whose linear-to-oracle gap is not resolved from 0
        return "n/a (no resolved gap)"
    low, high = stat.get("ci95", [stat["mean"], stat["mean"]])
    undefined = f" ({stat['n_undefined']} seeds undefined)" if stat.get("n_undefined") else ""
    return f"{stat['mean']:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]{undefined}"


def below_zero(stat: Mapping[str, Any] | None) -> bool:
    """The 95 % interval lies entirely below zero."""
    return bool(stat and stat.get("ci95") and stat["ci95"][1] is not None and stat["ci95"][1] < 0)


def summary_mean(summary: Summary, key: str) -> float | None:
    """The mean of the entry ``key`` (None if missing)."""
    stat = summary.get(key)
    return None if stat is None or stat.get("mean") is None else float(stat["mean"])


def ns3_label(cell: str) -> tuple[str, str]:
    """(key part, reader's label) of an ns-3 cell ``<distance>/<UAVs>``."""
    where, fleet = cell.split("/")
    link = "Gaussian (the paper's)" if where == "gaussian" else f"ns-3 802.11, ground station {where} m away"
    return cell.replace("/", ".n"), f"{link}, {fleet} UAVs"
