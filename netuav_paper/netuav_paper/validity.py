"""Validity checks of the instrument: properties the test bed must have before it can rank methods.

They are not results. Each is computed from a reproduction's per-task
results and summary (:mod:`netuav_paper.summary`), printed in the report
and checked by the suite on the quick protocol:

(a) **The loop without delay is sound**: with zero delays the Fig. 1 step
    settles within 5 % in at most :data:`MAX_SETTLING_S` and overshoots at
    most :data:`MAX_OVERSHOOT_FRACTION` of the step, on every seed.
(b) **The oracle bounds**: in Fig. 2, Fig. 3, every map cell and every ns-3
    cell, no method's planner-state tracking error lies below the oracle's
    beyond noise: the 95 % interval of the paired ``e_mode - e_oracle`` is
    not entirely below 0. With one seed there is no interval: not judged.
    The map's cells with ``planner_state: position`` and the mismatched
    vehicles are reported but not judged: their planner state is not the
    state the model describes, so the oracle is no bound there by
    construction. A failure gives the estimate's lead along the motion
    (:meth:`~netuav_sim.simulator.EpisodeResult.estimate_lead`), overall and
    while the UAVs decelerate, the cause this run measures (:func:`_cause`).
(c) **The ordering without learning holds on every seed**: no compensation
    tracks worse than linear compensation (``e_none > e_linear``), and the
    oracle tracks no better than the run without any delay
    (``e_oracle >= e_nodelay``), in Fig. 2 and every map cell.
(d) **Headroom** (a figure, never failed): ``linear - oracle`` (what any
    compensation can win) and ``oracle - no delay`` (what the uplink delay
    costs even with the true state), in m and as a fraction of linear's error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .config import NO_DELAY, STEP_START, STEP_TARGET, ExperimentConfig, map_cells

__all__ = ["Check", "validity_checks", "MAX_SETTLING_S", "MAX_OVERSHOOT_FRACTION"]

MAX_SETTLING_S = 10.0
# Map cells whose planner state is not the state the planning model describes: the mismatched vehicles'
# positions lag their reference, so handing the planner their true position bounds nothing. The map keeps
# them to show that (docs/instrument.md); (b) reports their numbers without judging them.
_NO_BOUND_CELLS = ("map.position.mismatched.",)
_NOT_THE_MODEL_STATE = ("the planner feeds back the position of vehicles that lag their reference, not the state its "
                        "model describes, so the oracle is no bound here by construction;")
MAX_OVERSHOOT_FRACTION = 0.05
# Numerical equality of two runs of the same plans: below this a difference is not "worse".
_EQUAL_M = 1e-9


@dataclass(frozen=True)
class Check:
    """One check: its letter, where it looked, whether it held (None: not judged) and why."""

    check: str
    where: str
    passed: bool | None
    detail: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _by(results: Sequence[Mapping[str, Any]], experiment: str, variant: str) -> dict[int, Mapping[str, Any]]:
    return {int(r["seed"]): r for r in results if r["experiment"] == experiment and r["variant"] == variant}


def _fig1(results: Sequence[Mapping[str, Any]]) -> list[Check]:
    rows = _by(results, "fig1", "0")
    if not rows:
        return []
    step = float(np.linalg.norm(np.subtract(STEP_TARGET, STEP_START)))
    settle = max(float(r["settling_time_s"]) for r in rows.values())
    over = max(float(r["overshoot_m"]) for r in rows.values())
    settled = all(r["settled"] for r in rows.values())
    ok = settled and settle <= MAX_SETTLING_S and over <= MAX_OVERSHOOT_FRACTION * step
    return [Check("a", "fig1 zero delay", ok,
                  f"slowest settling {settle:.2f} s (max {MAX_SETTLING_S:g} s), largest overshoot {over:.3f} m "
                  f"(max {MAX_OVERSHOOT_FRACTION * step:.3f} m = {MAX_OVERSHOOT_FRACTION:.0%} of the step)"
                  f"{'' if settled else '; a seed never settled'}")]


def _bounds(summary: Mapping[str, Any], prefixes: Sequence[str]) -> list[Check]:
    checks = []
    for prefix in prefixes:
        marker = f"{prefix}.mode_minus_oracle_m."
        for key in sorted(k for k in summary if k.startswith(marker)):
            mode, stat = key[len(marker):], summary[key]
            n, ci = int(stat.get("n", 0)), stat.get("ci95", [math.nan, math.nan])
            if n < 2 or not all(math.isfinite(v) for v in ci):
                checks.append(Check("b", f"{prefix} {mode}", None, f"{n} seed(s): no interval"))
                continue
            if prefix.startswith(_NO_BOUND_CELLS):
                checks.append(Check("b", f"{prefix} {mode}", None,
                                    f"not judged: {_NOT_THE_MODEL_STATE} e_{mode} - e_oracle = {stat['mean']:+.4f} m, "
                                    f"95 % CI [{ci[0]:+.4f}, {ci[1]:+.4f}]"))
                continue
            below = ci[1] < 0.0
            checks.append(Check("b", f"{prefix} {mode}", not below,
                                f"e_{mode} - e_oracle = {stat['mean']:+.4f} m, 95 % CI [{ci[0]:+.4f}, {ci[1]:+.4f}]"
                                + (f" entirely below 0: the oracle is beaten. {_cause(summary, prefix, mode)}"
                                   if below else "")))
    return checks


def _lead_key(prefix: str, mode: str, lead: str = "estimate_lead_m") -> str:
    """The summary key of ``mode``'s estimate lead at ``prefix`` (``fig2`` or ``map.<cell>``)."""
    if prefix.startswith("map."):
        return f"map.{lead}.{mode}.{prefix.removeprefix('map.')}"
    return f"{prefix}.{lead}.{mode}"


def _mean_of(summary: Mapping[str, Any], key: str) -> float:
    stat = summary.get(key)
    return float(stat.get("mean", math.nan)) if isinstance(stat, Mapping) else math.nan


def _cause(summary: Mapping[str, Any], prefix: str, mode: str) -> str:
    """Why a method beat the oracle, from what the run measured (or that it is not known).

    The measured cause so far: an estimate ahead of the state while the UAVs
    decelerate towards a waypoint makes the MPC brake early, which counters
    part of the uplink delay and of the vehicles' smoothing; the true present
    state cannot (docs/instrument.md, "What the oracle bounds").
    """
    overall = _mean_of(summary, _lead_key(prefix, mode))
    stopping = _mean_of(summary, _lead_key(prefix, mode, "estimate_lead_decelerating_m"))
    if not math.isfinite(overall):
        return "Cause: not identified by this run's figures."
    along = f"{'leads' if overall > 0 else 'trails'} the true planner state along the motion by {abs(overall):.4f} m"
    if math.isfinite(stopping) and stopping > 0.0:
        return (f"Its estimate {along} on average and leads it by {stopping:.4f} m while the UAVs decelerate: "
                "ahead of the state as the UAVs stop, the MPC brakes early, countering part of the uplink delay "
                "and of the vehicles' smoothing, which the true present state cannot. The oracle bounds the "
                "estimate, not the closed loop of an MPC whose model has neither.")
    if overall > 0.0:
        return (f"Its estimate {along} on average: an estimate ahead of the state can counter part of the uplink "
                "delay, which the true present state cannot (a likely cause, not a proof).")
    return f"Its estimate {along} on average; why that tracks better than the true state is not identified."


def _paired_rows(results: Sequence[Mapping[str, Any]]) -> list[tuple[str, dict[int, dict[str, float]]]]:
    """Per place (fig2, each map cell): seed -> planner-state error of every mode it ran."""
    places: list[tuple[str, dict[int, dict[str, float]]]] = []
    fig2: dict[int, dict[str, float]] = {}
    for r in results:
        if r["experiment"] == "fig2":
            fig2.setdefault(int(r["seed"]), {})[r["variant"]] = float(r["planner_tracking_error_m"])
    if fig2:
        places.append(("fig2", fig2))
    cells: dict[str, dict[int, dict[str, float]]] = {}
    for r in results:
        if r["experiment"] == "map":
            cells.setdefault(f"map {r['variant']}", {})[int(r["seed"])] = dict(r["planner_tracking_error_m"])
    places.extend(sorted(cells.items()))
    return places


def _ordering(results: Sequence[Mapping[str, Any]]) -> list[Check]:
    checks = []
    for where, seeds in _paired_rows(results):
        for worse, better, what in (("none", "linear", "none worse than linear"),
                                    ("oracle", NO_DELAY, "oracle no better than no delay")):
            pairs = {s: (e[worse], e[better]) for s, e in seeds.items() if worse in e and better in e}
            if not pairs:
                continue
            failing = [s for s, (a, b) in pairs.items() if not a >= b - _EQUAL_M]
            detail = ", ".join(f"seed {s}: {a:.4f} vs {b:.4f} m" for s, (a, b) in sorted(pairs.items()))
            checks.append(Check("c", f"{where}: {what}", not failing,
                                detail + (f"; fails on seed(s) {failing}" if failing else "")))
    return checks


def _headroom(summary: Mapping[str, Any], prefixes: Sequence[tuple[str, str]]) -> list[Check]:
    checks = []
    for prefix, linear_key in prefixes:
        gap, cost = summary.get(f"{prefix}.linear_minus_oracle_m"), summary.get(f"{prefix}.oracle_minus_nodelay_m")
        linear = summary.get(linear_key)
        if not gap or not linear:
            continue
        lin = float(linear["mean"])
        parts = [f"linear - oracle {gap['mean']:.4f} m ({gap['mean'] / lin:.1%} of linear's {lin:.4f} m)"]
        if cost:
            parts.append(f"oracle - no delay {cost['mean']:.4f} m ({cost['mean'] / lin:.1%})")
        checks.append(Check("d", prefix, None, "; ".join(parts)))
    return checks


def validity_checks(results: Sequence[Mapping[str, Any]], summary: Mapping[str, Any],
                    config: ExperimentConfig) -> list[Check]:
    """Every check of (a)-(d) the results allow, in that order."""
    cells = [f"map.{c.replace('/', '.')}" for c in map_cells(config)]
    ns3 = [f"ns3.{c.replace('/', '.n')}" for c in config.ns3_cells]
    # Each place's headroom against its own linear error.
    headroom = [("fig2", "fig2.planner_tracking_error_m.linear")]
    headroom += [(cell, f"map.planner_tracking_error_m.linear.{cell.split('.', 1)[1]}") for cell in cells]
    return [*_fig1(results), *_bounds(summary, ["fig2", "fig3", *cells, *ns3]), *_ordering(results),
            *_headroom(summary, headroom)]
