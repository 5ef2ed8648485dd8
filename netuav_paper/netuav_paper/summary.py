"""The summary of a reproduction: flat dotted keys, each a mean over seeds (with a 95 % interval where paired)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from .config import (
    FIG4_REFERENCE,
    LEARNING_MODES,
    LINK_ORDERS,
    MAP_MODES,
    MISMATCHED,
    NO_DELAY,
    PROFILES,
    REFERENCE_MODES,
    ExperimentConfig,
    fig4_reference_is_fig3,
    map_cells,
)
from .statistics import gap_closed, mean_ci, mean_std

__all__ = ["summarize"]


def _by(results: Sequence[dict[str, Any]], experiment: str, variant: str | None = None) -> list[dict[str, Any]]:
    rows = [r for r in results if r["experiment"] == experiment and (variant is None or r["variant"] == variant)]
    return sorted(rows, key=lambda r: r["seed"])


def _variants(results: Sequence[dict[str, Any]], experiment: str) -> list[str]:
    """The variants of ``experiment`` in ``results``, in the order first seen."""
    return list(dict.fromkeys(r["variant"] for r in results if r["experiment"] == experiment))


def _paired(a: Sequence[dict[str, Any]], b: Sequence[dict[str, Any]], key: str) -> list[float]:
    """Per-seed ``a[key] - b[key]`` over the seeds both have."""
    other = {r["seed"]: r[key] for r in b}
    return [r[key] - other[r["seed"]] for r in a if r["seed"] in other]


def _gaps(rows: Sequence[dict[str, Any]], linear: Sequence[dict[str, Any]], oracle: Sequence[dict[str, Any]],
          key: str) -> list[float]:
    lin = {r["seed"]: r[key] for r in linear}
    orc = {r["seed"]: r[key] for r in oracle}
    return [gap_closed(lin[r["seed"]], r[key], orc[r["seed"]]) for r in rows if r["seed"] in lin and r["seed"] in orc]


def _headroom(prefix: str, rows: Mapping[str, Sequence[dict[str, Any]]], key: str, out: dict[str, Any]) -> None:
    """Paired differences on the planner-state error ``key`` that say what the instrument can resolve.

    ``<prefix>.mode_minus_oracle_m.<mode>`` (below 0 beyond noise: the oracle
    is no bound), ``<prefix>.none_minus_mode_m.<mode>`` (below 0: worse than
    no compensation), ``<prefix>.none_minus_linear_m``, ``<prefix>.linear_minus_oracle_m``
    (the headroom of compensation) and ``<prefix>.oracle_minus_nodelay_m``
    (what the uplink delay costs even with the true state).
    """
    oracle, none = rows.get("oracle", []), rows.get("none", [])
    for mode, mode_rows in rows.items():
        if mode != "oracle" and oracle and mode != NO_DELAY:
            out[f"{prefix}.mode_minus_oracle_m.{mode}"] = mean_ci(_paired(mode_rows, oracle, key))
        if mode not in ("none", NO_DELAY) and none:
            out[f"{prefix}.none_minus_mode_m.{mode}"] = mean_ci(_paired(none, mode_rows, key))
    pairs = (("none", "linear", "none_minus_linear_m"), ("linear", "oracle", "linear_minus_oracle_m"),
             ("oracle", NO_DELAY, "oracle_minus_nodelay_m"))
    for a, b, name in pairs:
        if rows.get(a) and rows.get(b):
            out[f"{prefix}.{name}"] = mean_ci(_paired(rows[a], rows[b], key))


def _gate_gaps(out: dict[str, Any], gap_prefix: str, denominator_key: str) -> None:
    """Mark every ``<gap_prefix><mode>`` gap closed unresolved where its denominator's interval reaches 0.

    A ratio over a gap that is not resolved from zero says nothing; the
    report prints such an entry as n/a (``formatting.fmt_ci``).
    """
    denominator = out.get(denominator_key)
    low = denominator.get("ci95", [math.nan])[0] if denominator else math.nan
    if low > 0:
        return
    for key in [k for k in out if k.startswith(gap_prefix)]:
        out[key] = {**out[key], "unresolved": True}


def _summarize_fig2(results: Sequence[dict[str, Any]], out: dict[str, Any]) -> None:
    linear, oracle = _by(results, "fig2", "linear"), _by(results, "fig2", "oracle")
    for mode in _variants(results, "fig2"):
        rows = _by(results, "fig2", mode)
        out[f"fig2.tracking_error_m.{mode}"] = mean_ci([r["tracking_error_m"] for r in rows])
        out[f"fig2.planner_tracking_error_m.{mode}"] = mean_ci([r["planner_tracking_error_m"] for r in rows])
        out[f"fig2.input_chattering.{mode}"] = mean_std([r["input_chattering"] for r in rows])
        out[f"fig2.estimation_error_m.{mode}"] = mean_std([r["estimation_error_m"] for r in rows])
        for lead in ("estimate_lead_m", "estimate_lead_decelerating_m"):
            out[f"fig2.{lead}.{mode}"] = mean_std([r.get(lead, math.nan) for r in rows])
        for key in ("step_ms", "samples_kept", "fallbacks"):
            out[f"fig2.{key}.{mode}"] = mean_std([r.get(key, math.nan) for r in rows])
        if mode not in ("none", "oracle", NO_DELAY) and linear and oracle:
            out[f"fig2.gap_closed.{mode}"] = mean_ci(_gaps(rows, linear, oracle, "planner_tracking_error_m"))
        if mode in ("batch", "online") and linear:
            out[f"fig2.chattering_paired_minus_linear.{mode}"] = mean_ci(_paired(rows, linear, "input_chattering"))
            out[f"fig2.tracking_paired_minus_linear_m.{mode}"] = mean_ci(_paired(rows, linear, "tracking_error_m"))
            out[f"fig2.planner_paired_minus_linear_m.{mode}"] = mean_ci(
                _paired(rows, linear, "planner_tracking_error_m"))
    _headroom("fig2", {m: _by(results, "fig2", m) for m in _variants(results, "fig2")}, "planner_tracking_error_m",
              out)
    _gate_gaps(out, "fig2.gap_closed.", "fig2.linear_minus_oracle_m")
    if linear and oracle:
        out["observation_age_s.downlink.mean"] = mean_std([r["observation_age_mean_s"] for r in linear])
        out["observation_age_s.downlink.std"] = mean_std([r["observation_age_std_s"] for r in linear])
        out["downlink_delay_s.mean"] = mean_std([r["downlink_delay_mean_s"] for r in linear])
        out["downlink_delay_s.std"] = mean_std([r["downlink_delay_std_s"] for r in linear])


def _summarize_fig3(results: Sequence[dict[str, Any]], out: dict[str, Any]) -> None:
    linear, oracle = _by(results, "fig3", "linear"), _by(results, "fig3", "oracle")
    for mode in _variants(results, "fig3"):
        rows = _by(results, "fig3", mode)
        out[f"fig3.test_tracking_error_m.{mode}"] = mean_std([r["test_tracking_error_m"] for r in rows])
        out[f"fig3.test_planner_tracking_error_m.{mode}"] = mean_ci([r["test_planner_tracking_error_m"] for r in rows])
        out[f"fig3.final_train_samples.{mode}"] = mean_std([r["final_train_samples"] for r in rows])
        if mode not in REFERENCE_MODES and linear and oracle:
            out[f"fig3.gap_closed.{mode}"] = mean_ci(_gaps(rows, linear, oracle, "test_planner_tracking_error_m"))
        for i in range(len(rows[0]["train_error_m"])):
            out[f"fig3.train_error_m.{mode}.iter_{i + 1:02d}"] = mean_std([r["train_error_m"][i] for r in rows])
            out[f"fig3.train_samples.{mode}.iter_{i + 1:02d}"] = mean_std([max(r["train_samples"][i]) for r in rows])
        if mode == "online":
            for key in ("pruned_fraction", "iterations_at_budget", "fill_iteration"):
                out[f"fig3.{key}.online"] = mean_std([r[key] for r in rows])
    _headroom("fig3", {m: _by(results, "fig3", m) for m in _variants(results, "fig3")},
              "test_planner_tracking_error_m", out)
    _gate_gaps(out, "fig3.gap_closed.", "fig3.linear_minus_oracle_m")
    online, batch = _by(results, "fig3", "online"), _by(results, "fig3", "batch")
    if online and batch:
        out["fig3.test_paired_online_minus_batch_m"] = mean_ci(_paired(online, batch, "test_tracking_error_m"))


def _summarize_fig4(results: Sequence[dict[str, Any]], config: ExperimentConfig, out: dict[str, Any]) -> None:
    rows = _by(results, "fig4", "online")
    if not rows:
        return
    out["fig4.back_under_0p4_m.iteration"] = mean_std([r["back_under_0p4_m_iteration"] for r in rows])
    out["fig4.back_under_0p4_m.fraction"] = mean_std([1.0 if r["back_under_0p4_m"] else 0.0 for r in rows])
    out["fig4.recovery_iterations"] = mean_std([r["recovery_iterations"] for r in rows])
    out["fig4.recovered"] = mean_std([1.0 if r["recovered"] else 0.0 for r in rows])
    out["fig4.pre_switch_level_m"] = mean_std([r["pre_switch_level_m"] for r in rows])
    reference = _by(results, "fig3", "online") if fig4_reference_is_fig3(config) else []
    for variant, vrows in (("online", rows), ("linear", _by(results, "fig4", "linear")), (FIG4_REFERENCE, reference)):
        for m in config.fig4_means_s:
            if vrows:
                out[f"fig4.test_tracking_error_m.{variant}.delay_{m:g}"] = mean_std(
                    [r[f"test_tracking_error_m.delay_{m:g}"] for r in vrows])
        for i in range(len(vrows[0]["train_error_m"]) if vrows else 0):
            out[f"fig4.train_error_m.{variant}.iter_{i + 1:02d}"] = mean_std([r["train_error_m"][i] for r in vrows])
    linear = _by(results, "fig4", "linear")
    by_seed = {r["seed"]: r["train_error_m"] for r in linear}
    ref_seed = {r["seed"]: r["train_error_m"] for r in reference}
    for i in range(len(rows[0]["train_error_m"])):
        if by_seed:
            out[f"fig4.paired_online_minus_linear_m.iter_{i + 1:02d}"] = mean_ci(
                [r["train_error_m"][i] - by_seed[r["seed"]][i] for r in rows if r["seed"] in by_seed])
        if ref_seed and i >= config.fig4_iterations_before:
            out[f"fig4.paired_online_minus_reference_m.iter_{i + 1:02d}"] = mean_ci(
                [r["train_error_m"][i] - ref_seed[r["seed"]][i] for r in rows if r["seed"] in ref_seed])


def _summarize_map(results: Sequence[dict[str, Any]], config: ExperimentConfig, out: dict[str, Any]) -> None:
    helped: dict[str, list[float]] = {}
    for cell in map_cells(config):
        rows = _by(results, "map", cell)
        if not rows:
            continue
        key = cell.replace("/", ".")  # <planner state>.<vehicles>.<delay>
        for mode in rows[0]["gap_closed"]:
            out[f"map.gap_closed.{mode}.{key}"] = mean_ci([r["gap_closed"][mode] for r in rows])
        for mode in rows[0]["tracking_error_m"]:
            out[f"map.tracking_error_m.{mode}.{key}"] = mean_std([r["tracking_error_m"][mode] for r in rows])
            out[f"map.planner_tracking_error_m.{mode}.{key}"] = mean_std(
                [r["planner_tracking_error_m"][mode] for r in rows])
            for lead in ("estimate_lead_m", "estimate_lead_decelerating_m"):
                out[f"map.{lead}.{mode}.{key}"] = mean_std([r.get(lead, {}).get(mode, math.nan) for r in rows])
        per_mode = {m: [{"seed": r["seed"], "e": r["planner_tracking_error_m"][m]} for r in rows]
                    for m in rows[0]["planner_tracking_error_m"]}
        _headroom(f"map.{key}", per_mode, "e", out)
        for mode in rows[0]["gap_closed"]:
            _gate_gaps(out, f"map.gap_closed.{mode}.{key}", f"map.{key}.linear_minus_oracle_m")
            gap = out[f"map.gap_closed.{mode}.{key}"]
            if math.isfinite(gap["mean"]) and not gap.get("unresolved"):
                helped.setdefault(mode, []).append(1.0 if gap["ci95"][0] > 0 else 0.0)
    # The leaderboard's map column: in how many cells (of those with a resolved gap) the interval is above 0.
    for mode, cells in helped.items():
        out[f"map.cells_helped.{mode}"] = {"mean": float(sum(cells)), "std": 0.0, "n": len(cells)}


def _summarize_ns3(results: Sequence[dict[str, Any]], config: ExperimentConfig, out: dict[str, Any]) -> None:
    for cell in config.ns3_cells:
        rows = _by(results, "ns3", cell)
        if not rows:
            continue
        key = cell.replace("/", ".n")  # "10/2" -> "10.n2", "gaussian/2" -> "gaussian.n2"
        for mode in LEARNING_MODES:
            out[f"ns3.gap_closed.{mode}.{key}"] = mean_ci([r["gap_closed"][mode] for r in rows])
        for mode in MAP_MODES:
            out[f"ns3.tracking_error_m.{mode}.{key}"] = mean_std([r["tracking_error_m"][mode] for r in rows])
            out[f"ns3.planner_tracking_error_m.{mode}.{key}"] = mean_std(
                [r["planner_tracking_error_m"][mode] for r in rows])
        per_mode = {m: [{"seed": r["seed"], "e": r["planner_tracking_error_m"][m]} for r in rows] for m in MAP_MODES}
        _headroom(f"ns3.{key}", per_mode, "e", out)
        for mode in LEARNING_MODES:
            _gate_gaps(out, f"ns3.gap_closed.{mode}.{key}", f"ns3.{key}.linear_minus_oracle_m")
        for mode in LEARNING_MODES:
            out[f"ns3.paired_minus_linear_m.{mode}.{key}"] = mean_ci(
                [r["planner_tracking_error_m"][mode] - r["planner_tracking_error_m"]["linear"] for r in rows])
        for name in ("downlink_delay_mean_s", "downlink_delay_p99_s", "downlink_delivered", "observation_age_mean_s"):
            out[f"ns3.{name}.{key}"] = mean_std([r.get(name, math.nan) for r in rows])


def summarize(results: Sequence[dict[str, Any]], config: ExperimentConfig) -> dict[str, Any]:
    """Flat dotted keys -> ``{"mean", "std", "n"}`` over seeds (plus ``ci95`` where an interval is given).

    Main keys: ``fig1.{settling_time_s,overshoot_m,unsettled,tracking_error_m}.<mean>`` (``fig1_mismatched``
    for the mismatched vehicles); ``fig2.{tracking_error_m,planner_tracking_error_m,input_chattering}.<mode>``,
    ``fig2.gap_closed.<mode>`` (on the planner-state error; ``unresolved`` where its denominator's interval
    reaches 0), ``fig2.chattering_paired_minus_linear.<mode>``; ``fig3.test_tracking_error_m.<mode>``,
    ``fig3.test_planner_tracking_error_m.<mode>``, ``fig3.gap_closed.<mode>``,
    ``fig3.{pruned_fraction,iterations_at_budget,fill_iteration}.online``,
    ``fig3.train_error_m.<mode>.iter_NN``; ``fig4.back_under_0p4_m.iteration``,
    ``fig4.paired_online_minus_linear_m.iter_NN``, ``fig4.train_error_m.<variant>.iter_NN``;
    ``map.gap_closed.<mode>.<planner state>.<vehicles>.<delay>``; per place (``fig2``, ``fig3``,
    ``map.<cell>``, ``ns3.<cell>``) the paired headroom ``<place>.{linear_minus_oracle_m,
    oracle_minus_nodelay_m,none_minus_linear_m}``, ``<place>.mode_minus_oracle_m.<mode>`` and
    ``<place>.none_minus_mode_m.<mode>``; ``observation_age_s.downlink.mean`` (Fig. 2 linear test),
    ``ages.<order>.{observation_age_mean_s,downlink_delay_mean_s,tracking_error_m}``;
    ``ns3.gap_closed.<mode>.<distance>.n<UAVs>`` and ``ns3.<link figure>.<distance>.n<UAVs>``.
    Iterations are numbered from 1. Experiments without results are left out.
    """
    out: dict[str, Any] = {}
    for profile in PROFILES:
        for r in _by(results, "profiles", profile):
            for key in (k for k in r if k.startswith(("rise_time_s", "overshoot_m", "settling_time_s", "ramp_lag",
                                                          "planned_"))):
                out[f"profiles.{profile}.{key}"] = mean_std([r[key]])
    for vehicles, prefix in (("", "fig1"), (MISMATCHED, "fig1_mismatched")):
        for d in config.fig1_delays:
            rows = _by(results, "fig1", f"{vehicles}{d:g}")
            if rows:
                key = str(float(d))  # "0.0", "0.5", "1.0", "1.5"
                out[f"{prefix}.settling_time_s.{key}"] = mean_std([r["settling_time_s"] for r in rows])
                out[f"{prefix}.overshoot_m.{key}"] = mean_std([r["overshoot_m"] for r in rows])
                out[f"{prefix}.unsettled.{key}"] = mean_std([0.0 if r["settled"] else 1.0 for r in rows])
                out[f"{prefix}.tracking_error_m.{key}"] = mean_std([r["tracking_error_m"] for r in rows])
    _summarize_fig2(results, out)
    _summarize_fig3(results, out)
    _summarize_fig4(results, config, out)
    _summarize_map(results, config, out)
    _summarize_ns3(results, config, out)
    for order in LINK_ORDERS:
        rows = _by(results, "ages", order)
        for key in ("observation_age_mean_s", "observation_age_std_s", "downlink_delay_mean_s", "tracking_error_m"):
            if rows:
                out[f"ages.{order}.{key}"] = mean_std([r[key] for r in rows])
    return out
