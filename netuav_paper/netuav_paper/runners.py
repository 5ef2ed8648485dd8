"""One function per experiment, of (seed, variant, config), and the tasks that run them.

Each returns a JSON-able dict of metrics and (small) time series;
:func:`run_task` runs one :class:`~netuav_paper.config.Task` and
:func:`make_tasks` lists every task of a configuration.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from netuav_netem.relay_config import relay_config_from_parameters
from netuav_sim.simulator import Simulator
from netuav_vehicle.profiles import get_profile
from netuav_vehicle.step_response import PLANNED_INPUTS, planned_input_response, ramp_lag, step_response

from .config import (
    EXPERIMENTS,
    FIG2_FEATURE_VARIANTS,
    FIG2_MODES,
    FIG3_MODES,
    LEARNING_MODES,
    LINK_ORDERS,
    MAP_MODES,
    MISMATCHED,
    NO_DELAY,
    PROFILES,
    REFERENCE_MODES,
    STEP_START,
    STEP_TARGET,
    ExperimentConfig,
    Task,
    extra_methods,
    fig4_reference_is_fig3,
    map_cells,
)
from .metrics import back_under_level, overshoot, recovery_iterations, settling_time
from .protocol import delays_seen, episode_metrics, episode_series, learned_then_tested, run_test_episode, train
from .scenarios import base_scenario, ns3_scenario
from .statistics import gap_closed

__all__ = ["run_fig1", "run_fig2", "run_fig3", "run_fig4", "run_map_cell", "run_ns3_cell", "run_profile", "run_ages",
           "make_tasks", "run_task"]


def run_fig1(seed: int, variant: str, config: ExperimentConfig) -> dict[str, Any]:
    """Fig. 1: step with uplink N(mean, variance), no downlink delay, no downlink compensation.

    ``variant`` is the delay mean, prefixed ``mismatched`` for the mismatched vehicles.
    """
    tracking = MISMATCHED if variant.startswith(MISMATCHED) else config.tracking
    cfg = replace(config, uplink_mean_s=float(variant.removeprefix(MISMATCHED)), downlink_mean_s=0.0,
                  tracking=tracking)
    sim = Simulator(base_scenario(seed, "step", "none", cfg))
    result = run_test_episode(sim, cfg.fig1_duration_s, cfg)
    distance = result.tracking_error_per_step()
    initial = float(np.linalg.norm(np.subtract(STEP_TARGET, STEP_START)))
    settle = settling_time(result.times, distance, 0.05 * initial)
    settled = math.isfinite(settle)
    return {"settling_time_s": settle if settled else float(result.duration_s), "settled": settled,
            "overshoot_m": overshoot(result.positions[:, :, :2], STEP_START, STEP_TARGET),
            "tracking_error_m": result.tracking_error(), "planner_tracking_error_m": result.planner_tracking_error(),
            "series": episode_series(result, 2)}


def run_fig2(seed: int, variant: str, config: ExperimentConfig,
             estimator_params: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Fig. 2: waypoints, downlink N(2.5, .2), uplink N(0.7, .2); train (methods that learn) then test.

    ``estimator_params`` are the method's own parameters (``estimator.<key>``
    without the prefix; default: the method's defaults).
    """
    features, standardize = FIG2_FEATURE_VARIANTS.get(variant, ("paper", False))
    mode = "online" if variant in FIG2_FEATURE_VARIANTS else "linear" if variant == NO_DELAY else variant
    if variant == NO_DELAY:
        config = replace(config, uplink_mean_s=0.0, downlink_mean_s=0.0)
    scenario = base_scenario(seed, "waypoints", mode, config, features=features, standardize=standardize)
    if estimator_params:
        scenario = scenario.with_overrides(ground={f"estimator.{k}": v for k, v in estimator_params.items()})
    result, training = learned_then_tested(scenario, config.fig2_train_episodes, config.fig2_duration_s, config)
    return {**episode_metrics(result), **training, "series": episode_series(result, 2)}


def run_fig3(seed: int, mode: str, config: ExperimentConfig) -> dict[str, Any]:
    """Fig. 3: step, ``fig3_iterations`` training iterations, then a test.

    Linear and oracle fly the iterations too, for reference; another method
    that does not learn is only tested (iterations would change nothing).
    """
    sim = Simulator(base_scenario(seed, "step", mode, config))
    iterations = config.fig3_iterations if mode in FIG3_MODES or sim.ground.estimators[0].uses_learner else 0
    t0 = time.perf_counter()
    training = train(sim, iterations, config.fig3_duration_s)
    train_wall = time.perf_counter() - t0
    result = run_test_episode(sim, config.fig3_duration_s, config)
    samples = training["train_samples"]
    out = {"test_tracking_error_m": result.tracking_error(),
           "test_planner_tracking_error_m": result.planner_tracking_error(), **training, **delays_seen(result),
           "final_train_samples": max(samples[-1]) if samples else 0, "train_wall_s": train_wall,
           "series": episode_series(result, 2)}
    if mode == "online" and fig4_reference_is_fig3(config):
        # Fig. 4's reference learner is tested at both of Fig. 4's delays.
        before = config.fig4_means_s[0]
        sim.relay_config = relay_config_from_parameters(
            base_scenario(seed, "step", mode, replace(config, downlink_mean_s=before)).node_parameters("relay"))
        out[f"test_tracking_error_m.delay_{before:g}"] = run_test_episode(
            sim, config.fig3_duration_s, config).tracking_error()
        out[f"test_tracking_error_m.delay_{config.downlink_mean_s:g}"] = out["test_tracking_error_m"]
    if mode == "online":
        at_budget = [min(s) >= config.budget for s in samples]
        fill = at_budget.index(True) + 1 if any(at_budget) else len(samples)  # 1-based iteration it filled
        seen, held = sum(training["pairs_seen"][-1]), sum(samples[-1])
        out.update(fill_iteration=fill, iterations_at_budget=int(sum(at_budget)),
                   pruned_fraction=(seen - held) / seen if seen else 0.0)
    return out


def run_fig4(seed: int, mode: str, config: ExperimentConfig) -> dict[str, Any]:
    """Fig. 4: downlink N(1.5, .2), then N(2.5, .2) after the switch; tests at both.

    ``mode`` is ``online`` (the paper's learner) or ``linear`` (the paired
    reference on the same episodes). The learner trained only at the
    post-switch delay, for as many iterations, is Fig. 3's online run.
    """
    before, after = config.fig4_means_s
    compensation = "linear" if mode == "linear" else "online"
    scen = {m: base_scenario(seed, "step", compensation, replace(config, downlink_mean_s=m)) for m in (before, after)}
    relays = {m: relay_config_from_parameters(s.node_parameters("relay"), s.base_dir) for m, s in scen.items()}
    switch = config.fig4_iterations_before
    sim = Simulator(scen[before])

    def set_delay(s: Simulator, i: int) -> None:
        # The ground station (and its learner) persists; only the links change.
        s.relay_config = relays[before if i < switch else after]

    training = train(sim, config.fig4_iterations_before + config.fig4_iterations_after, config.fig4_duration_s,
                      set_delay)
    errors = training["train_error_m"]
    out: dict[str, Any] = {**training, "switch_index": config.fig4_iterations_before}
    if mode == "online":
        count, recovered, level = recovery_iterations(errors, config.fig4_iterations_before, config.recovery_window)
        back, got_back = back_under_level(errors, config.fig4_iterations_before)
        out.update(recovery_iterations=count, recovered=recovered, pre_switch_level_m=level,
                   back_under_0p4_m_iteration=back, back_under_0p4_m=got_back)
    for m in (before, after):
        sim.relay_config = relays[m]
        test = run_test_episode(sim, config.fig4_duration_s, config)
        out[f"test_tracking_error_m.delay_{m:g}"] = test.tracking_error()
        out[f"series.delay_{m:g}"] = episode_series(test, 2)
    return out


def run_map_cell(seed: int, cell: str, config: ExperimentConfig) -> dict[str, Any]:
    """One cell of the learning map: ``<planner state>/<vehicles>/<downlink mean>``, every MAP_MODES mode.

    ``vehicles`` is a profile both UAVs fly with the default tracking, or
    ``mismatched``: the two profiles with the mismatched tracking. Linear,
    oracle, no compensation and the run without delay are tested once, the
    learning modes after ``map_train_episodes``.
    """
    planner_state, vehicles, delay = cell.split("/")
    mismatched = vehicles == MISMATCHED
    cfg = replace(config, planner_state=planner_state, downlink_mean_s=float(delay),
                  tracking=MISMATCHED if mismatched else config.tracking)
    profiles = PROFILES if mismatched else (vehicles, vehicles)
    errors, planner, lead, lead_stopping = {}, {}, {}, {}
    for mode in (*MAP_MODES, *extra_methods(), "none", NO_DELAY):
        run_cfg = replace(cfg, uplink_mean_s=0.0, downlink_mean_s=0.0) if mode == NO_DELAY else cfg
        scenario = base_scenario(seed, "waypoints", "linear" if mode == NO_DELAY else mode, run_cfg,
                                 profiles=profiles)
        result, _ = learned_then_tested(scenario, cfg.map_train_episodes, cfg.map_duration_s, cfg)
        errors[mode], planner[mode] = result.tracking_error(), result.planner_tracking_error()
        lead[mode], lead_stopping[mode] = result.estimate_lead(), result.estimate_lead(phase="decelerating")
    return {"tracking_error_m": errors, "planner_tracking_error_m": planner, "estimate_lead_m": lead,
            "estimate_lead_decelerating_m": lead_stopping,
            "planner_state": planner_state,
            "vehicles": vehicles, "delay_s": float(delay),
            "gap_closed": {m: gap_closed(planner["linear"], e, planner["oracle"]) for m, e in planner.items()
                           if m not in (*REFERENCE_MODES, "none", NO_DELAY)}}


def run_ns3_cell(seed: int, cell: str, config: ExperimentConfig) -> dict[str, Any]:
    """One cell of the map under the ns-3 channel: every MAP_MODES mode, as :func:`run_map_cell`.

    Also the links as the linear run's test episode saw them: the downlink's
    mean and 99th-percentile delay, its delivered fraction, and the
    observation age at use.
    """
    errors, planner, links = {}, {}, {}
    for mode in MAP_MODES:
        scenario = ns3_scenario(seed, mode, cell, config)
        result, _ = learned_then_tested(scenario, config.map_train_episodes, config.map_duration_s, config)
        errors[mode], planner[mode] = result.tracking_error(), result.planner_tracking_error()
        if mode == "linear":
            delays = np.concatenate([np.asarray(d, dtype=float) for d in result.downlink_delays])
            links = {"downlink_delay_p99_s": float(np.percentile(delays, 99)) if delays.size else math.nan,
                     "downlink_delivered": delays.size / (len(result.times) * result.positions.shape[1]),
                     **(delays_seen(result) if delays.size else {})}
    return {"tracking_error_m": errors, "planner_tracking_error_m": planner, **links,
            "gap_closed": {m: gap_closed(planner["linear"], planner[m], planner["oracle"]) for m in LEARNING_MODES}}


def run_profile(seed: int, profile: str, config: ExperimentConfig) -> dict[str, Any]:
    """The vehicle profile alone (no seed: no noise): a 1 m position step, the lag behind a 0.5 m/s ramp,
    and the whole vehicle's response to a planned input step and ramp, per tracking."""
    params = get_profile(profile)
    planned = {f"planned_{kind}.{tracking}.{key}": value for kind in PLANNED_INPUTS
               for tracking in (config.tracking, MISMATCHED)
               for key, value in planned_input_response(params, kind, tracking).items()}
    return {**step_response(params), "ramp_lag_m": ramp_lag(params, 0.5, False),
            "ramp_lag_ff_m": ramp_lag(params, 0.5, True), **planned}


def run_ages(seed: int, order: str, config: ExperimentConfig) -> dict[str, Any]:
    """Fig. 2's test episode under linear compensation on an independent or a FIFO link: delay as seen."""
    cfg = replace(config, link_order=order)
    result = run_test_episode(Simulator(base_scenario(seed, "waypoints", "linear", cfg)), cfg.fig2_duration_s, cfg)
    return episode_metrics(result)


def make_tasks(config: ExperimentConfig, experiments: Sequence[str] = EXPERIMENTS) -> list[Task]:
    """Every (experiment, seed, variant) of ``config``, longest first."""
    variants: dict[str, list[str]] = {
        "profiles": list(PROFILES),
        "fig1": [f"{v}{d:g}" for v in ("", MISMATCHED) for d in config.fig1_delays],
        "fig2": [*FIG2_MODES, *FIG2_FEATURE_VARIANTS, *extra_methods(), NO_DELAY],
        "fig3": [*FIG3_MODES, *extra_methods()],
        "fig4": ["online", "linear"],
        "map": map_cells(config),
        "ages": list(LINK_ORDERS),
        "ns3": list(config.ns3_cells),
    }
    seeds = {e: config.seeds for e in EXPERIMENTS}
    seeds["profiles"] = config.seeds[:1]  # deterministic
    seeds["ns3"] = tuple(s for s in config.seeds if s <= config.ns3_seeds)
    seeds["map"] = tuple(s for s in config.seeds if s <= config.map_seeds)
    tasks = [Task(e, seed, v, config) for e in EXPERIMENTS if e in experiments for seed in seeds[e]
             for v in variants[e]]
    return sorted(tasks, key=lambda t: -t.cost())


_RUNNERS: dict[str, Callable[[int, str, ExperimentConfig], dict[str, Any]]] = {
    "fig1": run_fig1,
    "profiles": run_profile, "fig2": run_fig2, "fig3": run_fig3, "fig4": run_fig4, "map": run_map_cell,
    "ages": run_ages, "ns3": run_ns3_cell}


def run_task(task: Task) -> dict[str, Any]:
    """Run one task; returns its metrics with ``experiment``, ``seed``, ``variant`` and ``wall_s``."""
    if task.experiment not in _RUNNERS:
        raise ValueError(f"unknown experiment {task.experiment!r}")
    t0 = time.perf_counter()
    out = _RUNNERS[task.experiment](task.seed, task.variant, task.config)
    out.update(experiment=task.experiment, seed=task.seed, variant=task.variant, wall_s=time.perf_counter() - t0)
    return out
