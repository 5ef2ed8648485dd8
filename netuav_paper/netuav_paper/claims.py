"""The report's prose: the paper's claims against this run's numbers, what bounds the gain, validity, ns-3."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .config import FIG2_FEATURE_VARIANTS, FIG2_MODES, MAP_VEHICLES, NO_DELAY, PLANNER_STATES, PROFILES
from .formatting import Summary, below_zero, fmt, fmt_ci, ns3_label, summary_mean

__all__ = ["Claim", "claims", "claims_table", "comparison", "analysis", "validity_section", "ns3_findings"]


def _verdict(ok: bool) -> str:
    return "**reproduced**" if ok else "**not reproduced**"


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


@dataclass(frozen=True)
class Claim:
    """One of the paper's findings judged on this run: what, by which criterion, the numbers, the verdict."""

    finding: str
    criterion: str
    here: str
    reproduced: bool
    detail: str = ""  # further numbers for the report only


def claims(summary: Summary, config: Mapping[str, Any]) -> list[Claim]:
    """The paper's findings that this run's summary can judge, in the paper's order."""
    s = summary
    out: list[Claim] = []
    delays = [str(float(x)) for x in config.get("fig1_delays", [])]
    for prefix, vehicles in (("fig1", "default vehicles"), ("fig1_mismatched", "mismatched vehicles")):
        st = [summary_mean(s, f"{prefix}.settling_time_s.{d}") for d in delays]
        ov = [summary_mean(s, f"{prefix}.overshoot_m.{d}") for d in delays]
        un = [summary_mean(s, f"{prefix}.unsettled.{d}") for d in delays]
        if not st or None in st + ov + un:
            continue
        mono_s = all(b >= a for a, b in zip(st, st[1:]))  # type: ignore[operator]
        mono_o = all(b >= a for a, b in zip(ov, ov[1:]))  # type: ignore[operator]
        censored = any(u and u > 0 for u in un)
        means = " / ".join(delays)
        out.append(Claim(f"Fig. 1, {vehicles}: overshoot grows with the uplink delay", "the seed means grow",
                         f"{' / '.join(f'{v:.3f}' for v in ov)} m at {means} s", mono_o))
        out.append(Claim(f"Fig. 1, {vehicles}: settling time grows with it",
                         "the seed means grow, and every episode settles (within 5 %)",
                         f"{' / '.join(f'{v:.2f}' for v in st)} s (unsettled fraction "
                         f"{' / '.join(f'{v:.1f}' for v in un)})", mono_s and not censored))
    lin, lin_pos = s.get("fig2.planner_tracking_error_m.linear"), s.get("fig2.tracking_error_m.linear")
    for mode in ("batch", "online"):
        paired = s.get(f"fig2.planner_paired_minus_linear_m.{mode}")
        position = s.get(f"fig2.tracking_paired_minus_linear_m.{mode}")
        if lin and paired:
            out.append(Claim(
                f"Fig. 2: {mode} learning beats linear compensation (waypoints, downlink N(2.5, 0.2))",
                f"95 % interval of {mode} - linear (planner-state error, same test episode) below 0",
                f"{fmt_ci(paired, 4)} m (linear {fmt(lin, 3)} m)", below_zero(paired),
                f"Of the positions {fmt_ci(position, 4)} m (linear {fmt(lin_pos, 3)} m); gap closed "
                f"{_gap_text(s, f'fig2.gap_closed.{mode}', 'fig2.linear_minus_oracle_m')}."))
    for mode in ("batch", "online"):
        ch = s.get(f"fig2.chattering_paired_minus_linear.{mode}")
        if ch:
            out.append(Claim(f"Fig. 2: {mode} learning gives smoother inputs than linear",
                             "95 % interval of the difference in mean |delta u| below 0",
                             f"{fmt_ci(ch, 5)} (linear {fmt(s.get('fig2.input_chattering.linear'), 5)})",
                             below_zero(ch)))
    pair, ton, tba = (s.get("fig3.test_paired_online_minus_batch_m"), s.get("fig3.test_tracking_error_m.online"),
                      s.get("fig3.test_tracking_error_m.batch"))
    if pair and ton and tba:
        tol = 0.05 * float(tba["mean"])
        low, high = pair["ci95"]
        out.append(Claim(
            "Fig. 3: online as accurate as batch with far fewer samples (paper 0.3982 vs 0.3975 m)",
            f"95 % interval of online - batch (position tracking error) within +-5 % of batch's (+-{tol:.4f} m)",
            f"{fmt_ci(pair, 4)} m (online {fmt(ton, 3)} m with {fmt(s.get('fig3.final_train_samples.online'), 0)} "
            f"samples per UAV, batch {fmt(tba, 3)} m with {fmt(s.get('fig3.final_train_samples.batch'), 0)})",
            -tol <= low and high <= tol,
            f"The online learner pruned {fmt(s.get('fig3.pruned_fraction.online'), 3)} of the pairs it saw and was "
            f"at its budget for {fmt(s.get('fig3.iterations_at_budget.online'), 1)} iterations after filling it in "
            f"{fmt(s.get('fig3.fill_iteration.online'), 1)}. Gap closed (planner state): online "
            f"{_gap_text(s, 'fig3.gap_closed.online', 'fig3.linear_minus_oracle_m')}, batch "
            f"{fmt_ci(s.get('fig3.gap_closed.batch'), 2)}."))
    back, frac = s.get("fig4.back_under_0p4_m.iteration"), s.get("fig4.back_under_0p4_m.fraction")
    paired_keys = sorted(k for k in s if k.startswith("fig4.paired_online_minus_linear_m.iter_"))
    last_paired = paired_keys[-1] if paired_keys else None
    if back and frac:
        after = int(config.get("fig4_iterations_after", 0))
        out.append(Claim(
            "Fig. 4: back under 0.4 m within 3 iterations of the switch to N(2.5, 0.2), and staying there",
            "the paper's own, on every seed",
            f"first iteration staying under: {fmt(back, 2)} (censored at {after}), reached in "
            f"{100 * frac['mean']:.0f} % of seeds", frac["mean"] == 1.0 and back["mean"] <= 3,
            f"For scale: the pre-switch level (max of the last {config.get('recovery_window')} iterations at 1.5 s) "
            f"is {fmt(s.get('fig4.pre_switch_level_m'), 3)} m, and on the last iteration the paired difference "
            f"online - linear on the same episodes is {fmt_ci(s.get(last_paired), 4) if last_paired else 'n/a'} m."))
    return out


def comparison(summary: Summary, config: Mapping[str, Any]) -> list[str]:
    """The paper's claims next to this run's numbers, as the report's list."""
    return [f"- **{c.finding}.** Criterion: {c.criterion}. Here: {c.here} -> {_verdict(c.reproduced)}."
            + (f" {c.detail}" if c.detail else "") for c in claims(summary, config)]


def claims_table(summary: Summary, config: Mapping[str, Any], checks: Sequence[Mapping[str, Any]] = ()) -> list[str]:
    """The same claims as a table, then the validity checks' tally and Fig. 2's headroom (``claims.md``,
    which README.md quotes)."""
    rows = ["| paper's finding | criterion | here | verdict |", "|---|---|---|---|"]
    def cell(text: str) -> str:
        return text.replace("|", "\\|")  # a |delta u| must not end the cell

    rows += [f"| {cell(c.finding)} | {cell(c.criterion)} | {cell(c.here)} | "
             f"{'reproduced' if c.reproduced else 'not reproduced'} |" for c in claims(summary, config)]
    if checks:
        failed = [f"({c['check']}) {c['where']}" for c in checks if c["passed"] is False]
        rows += ["", f"Validity of the instrument: {len(checks)} checks, {sum(c['passed'] is True for c in checks)} "
                 f"hold, {len(failed)} fail{': ' + ', '.join(failed) if failed else ''}, "
                 f"{sum(c['passed'] is None for c in checks)} not judged (figures, or one seed)."]
        rows += [f"Headroom, {c['where']}: {c['detail']}." for c in checks
                 if c["check"] == "d" and c["where"] == "fig2"]
    return rows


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
    parts, favours = [], []
    for vehicles in MAP_VEHICLES:
        found = {ps: [summary_mean(summary, f"map.tracking_error_m.linear.{ps}.{vehicles}.{d}") for d in delays]
                 for ps in PLANNER_STATES}
        if any(v is None for values in found.values() for v in values):
            return []
        errors = {ps: [float(v) for v in values if v is not None] for ps, values in found.items()}
        parts.append(f"{vehicles}: " + ", ".join(
            f"{ps} {' / '.join(f'{v:.3f}' for v in errors[ps])} m" for ps in PLANNER_STATES))
        favours.append(all(r <= p for r, p in zip(errors["reference"], errors["position"], strict=True)))
    if all(favours):
        verdict = ("Fed back the reference, every cell tracks at least as well: `reference` is the default for that "
                   "reason.")
    else:
        worse = [v for v, ok in zip(MAP_VEHICLES, favours, strict=True) if not ok]
        verdict = (f"Here the reference does not track better everywhere (not for {', '.join(worse)}); the default "
                   "rests on the model's argument, not on these cells.")
    return [
        "- **Which state the planner feeds back** (`planner_state`). The position tracking error under linear "
        f"compensation on the map's waypoints (seed means), for downlink means {' / '.join(delays)} s, fed back "
        "the reference x* or the measured position: " + "; ".join(parts) + ". The planning model x(k+1) = x(k) + "
        "v u(k) is a model of the vehicles' trajectory reference, not of their positions; where the positions "
        "lag the reference (the mismatched vehicles), feeding them back drives the loop with a state the model "
        f"does not describe. {verdict}"]


def validity_section(checks: Sequence[Mapping[str, Any]]) -> list[str]:
    """The instrument's validity checks (:mod:`netuav_paper.validity`) as a list: held, failed or not judged."""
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


def ns3_findings(summary: Summary, config: Mapping[str, Any]) -> list[str]:
    """Whether learning helps more or less under the ns-3 channel than under the paper's delays."""
    lines = []
    for cell in config.get("ns3_cells", []):
        key, label = ns3_label(cell)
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
        verdict = ("online beats linear" if below_zero(diff) else
                   "online is worse than linear" if diff["ci95"][0] > 0 else "online does not differ from linear")
        line = f"- **{label}:** {room}; online - linear {fmt_ci(diff, 4)} m: {verdict} (95 % interval)."
        linear = summary.get(f"ns3.tracking_error_m.linear.{key}")
        if linear and linear.get("n", 0) > 1 and linear.get("std") == 0.0:
            line += (" Every seed gave the same errors: no packet's delay crossed a control tick, so nothing "
                     "random reached the loop. This is one realisation, and its interval has no width.")
        lines.append(line)
    return lines
