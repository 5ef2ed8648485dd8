"""The paper's experiments (Sec. VI, Figs. 1-4) and a map of when learning helps, on the in-process simulator.

ROS-free: each experiment is a plain function of (seed, variant, config)
that builds its scenario in code, runs :class:`~netuav_sim.simulator.Simulator`
episodes and returns a JSON-able dict of metrics and (small) time series.
:mod:`netuav_sim.reproduce` runs the tasks on a local Dask cluster
(:mod:`netuav_sim.sweep`, also ``scripts/sweep.sh``'s runner) and
:mod:`netuav_sim.report` turns their results into tables and plots.

Definitions
-----------
Tracking / training error
    The paper's error, per time step: mean over ticks and UAVs of the x-y
    distance of the UAVs' positions to the reference
    (:meth:`EpisodeResult.tracking_error`), m: what a user sees.
Planner-state tracking error
    The same of the planner state (the trajectory reference x* with
    ``planner_state: reference``, :meth:`EpisodeResult.planner_tracking_error`):
    what delay compensation acts on, and what the oracle bounds.
Gap closed
    Per seed, on the same test episode, of the planner-state tracking error:
    ``(e_linear - e_mode) / (e_linear - e_oracle)``, where ``oracle`` is
    handed the true current planner state (the bound of any compensation).
    0 is linear compensation, 1 the bound; summarised as the mean with a
    95 % Student-t interval over seeds (:mod:`netuav_sim.statistics`), its
    denominator beside it.
No delay
    The same test episode with zero delay both ways (linear compensation,
    which then adds nothing): the bound of the oracle, which still has the
    uplink delay.
Settling time (Fig. 1)
    First time after which the fleet-mean distance to the reference stays
    within ``settling_fraction`` (5 %) of its initial value (0.1414 m for
    the step (0, 0) -> (2, -2)). An episode that never settles is censored
    at its duration (and counted as unsettled).
Overshoot (Fig. 1)
    Maximum over ticks and UAVs of the projection of ``position - target``
    on the step direction (0 if no UAV passes the target), m.
Back under 0.4 m (Fig. 4, the paper's criterion)
    First post-switch iteration (0-based) from which the training error
    stays under 0.4 m to the end; censored at the number of post-switch
    iterations if the last one is not under it.
Recovery iterations (Fig. 4, kept for comparison)
    Post-switch iterations above a level before the first one at or under it.
Input chattering (Fig. 2)
    Mean ``|delta u|`` of the applied inputs over ticks, axes and UAVs.
Observation age at use
    ``now - stamp`` of the observation each control step used: with
    independent per-packet delays and keep-newest it is below the per-packet
    delay, since a late packet is overtaken by a younger one.

Seeds: the scenario's ``seed`` is the experiment seed; the simulator draws
each episode's link (and wind) randomness from (seed, episode index). Every
test episode uses episode index ``test_episode`` whatever the mode, so the
modes compared in one seed see the same delay realisations (common random
numbers) in the test.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from netuav_ground.estimators import installed_estimators
from netuav_ground.parameters import GROUND_DEFAULTS
from netuav_netem.relay_config import relay_config_from_parameters
from netuav_vehicle.profiles import get_profile
from netuav_vehicle.step_response import PLANNED_INPUTS, planned_input_response, ramp_lag, step_response

from .scenario import Scenario
from .simulator import EpisodeResult, Simulator
from .statistics import gap_closed, mean_ci, mean_std

__all__ = [
    "ExperimentConfig",
    "Task",
    "EXPERIMENTS",
    "FIG2_MODES",
    "FIG2_FEATURE_VARIANTS",
    "FIG3_MODES",
    "FIG4_REFERENCE",
    "PROFILES",
    "base_scenario",
    "gaussian_delay",
    "settling_time",
    "overshoot",
    "recovery_iterations",
    "back_under_level",
    "mean_std",
    "make_tasks",
    "summarize",
    "run_task",
    "learned_then_tested_metrics",
]

EXPERIMENTS = ("profiles", "fig1", "fig2", "fig3", "fig4", "map", "ages", "ns3")
FIG2_MODES = ("none", "linear", "batch", "online", "oracle")
NO_DELAY = "nodelay"  # the variant with zero delay both ways (linear compensation)
#: Beyond the paper: the online learner with other features (learner.features, learner.standardize).
FIG2_FEATURE_VARIANTS = {"online_extended": ("extended", False), "online_extended_standardized": ("extended", True)}
FIG3_MODES = ("batch", "online", "linear", "oracle")
MAP_MODES = ("linear", "oracle", "batch", "online")
#: The map's vehicles: each shipped profile flown by both UAVs with the default (smoothed) tracking, and
#: the two profiles with the mismatched tracking (a fixed position setpoint from the planning model).
MISMATCHED = "mismatched"
MAP_VEHICLES = ("crazyflie_agile", "crazyflie_sluggish", MISMATCHED)
PLANNER_STATES = ("reference", "position")
FIG4_REFERENCE = "online_2.5"  # Fig. 4's learner trained at the post-switch delay only: Fig. 3's online run
LEARNING_MODES = ("batch", "online")
REFERENCE_MODES = ("linear", "oracle")  # gap closed is measured between them
PROFILES = ("crazyflie_agile", "crazyflie_sluggish")
LINK_ORDERS = ("independent", "fifo")
STEP_START = (0.0, 0.0)
STEP_TARGET = (2.0, -2.0)
WAYPOINT_TIMES = (0.0, 15.0, 30.0, 45.0)
WAYPOINT_POINTS = (2.0, -2.0, 4.0, 0.0, 2.0, 2.0, 0.0, 0.0)
PAPER_LEVEL_M = 0.4  # Fig. 4: "kept stable under 0.4 m training error"


@dataclass(frozen=True)
class ExperimentConfig:
    """Everything that sets the experiments' size (and so their run time).

    Parameters
    ----------
    seeds : tuple of int
        Experiment seeds; each (experiment, seed, variant) is one task.
    fig1_delays : tuple of float
        Uplink delay means of Fig. 1, s (variance ``delay_variance``; mean 0
        is a constant zero delay, see :func:`gaussian_delay`).
    fig1_duration_s : float
        Episode length of Fig. 1, s.
    fig2_duration_s, fig2_train_episodes : float, int
        Waypoint episode length and training iterations of the learning
        modes of Fig. 2.
    fig3_duration_s, fig3_iterations : float, int
        Step episode length and training iterations of Fig. 3 (35 s at
        10 Hz gives about 300 training pairs per UAV and iteration, so a
        budget of 3000 fills in about 10 iterations, as in the paper, and 18
        keep it at the budget for 8). With as many iterations as Fig. 4 and
        the same episode length, Fig. 3's online run is also Fig. 4's
        reference learner, trained at the post-switch delay only (the same
        episodes: see :func:`fig4_reference_is_fig3`).
    fig4_duration_s, fig4_iterations_before, fig4_iterations_after : float, int, int
        Fig. 4: iterations with downlink N(1.5, 0.2), then with N(2.5, 0.2).
    map_delays : tuple of float
        Downlink means of the learning map, s.
    ns3_cells : tuple of str
        Cells of the map under the ns-3 802.11 channel, ``<distance m>/<UAVs>``
        (the ground station that far from the fleet's start), or
        ``gaussian/<UAVs>`` for the paper's delays with the same protocol.
    ns3_seeds : int
        Seeds of the ns-3 cells (1..ns3_seeds; each cell costs about twice a
        Gaussian one, and ns-3 is imported once per worker process).
    map_duration_s, map_train_episodes : float, int
        Waypoint episode length and training iterations of each map cell.
    map_seeds : int
        Seeds of the map cells (1..map_seeds).
    budget : int
        Online LS-SVR budget, per UAV (one learner per UAV).
    learner_c, learner_length_scale : float
        LS-SVR regularisation and RBF length scale.
    train_every_step : bool
        Online learner updated at every pair (the paper) instead of once per iteration.
    tracking : str
        How the vehicles turn planned inputs into the reference they track
        (``smoothed``: the default vehicles; ``mismatched``).
    planner_state : str
        What the ground station feeds back (``reference`` or ``position``).
    wind_mean_xy, wind_gust_std : tuple of float, float
        Seeded wind (m/s): constant part and gust standard deviation.
    delay_variance : float
        Variance of every Gaussian delay, s^2 (paper: 0.2).
    uplink_mean_s : float
        Uplink delay mean of Figs. 2-4, s (paper: 0.7).
    downlink_mean_s : float
        Downlink delay mean of Figs. 2-3, s (paper: 2.5).
    link_order : str
        ``independent`` (packets may overtake; the paper's figures) or ``fifo``.
    fig4_means_s : tuple of float
        Fig. 4's downlink means before and after the switch, s.
    test_episode : int
        Episode index of every test episode (common random numbers).
    recovery_window : int
        Pre-switch iterations that set Fig. 4's pre-switch level.
    """

    seeds: tuple[int, ...] = (1, 2, 3, 4, 5)
    fig1_delays: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5)
    fig1_duration_s: float = 30.0
    fig2_duration_s: float = 60.0
    fig2_train_episodes: int = 6
    fig3_duration_s: float = 35.0
    fig3_iterations: int = 18
    fig4_duration_s: float = 35.0
    fig4_iterations_before: int = 10
    fig4_iterations_after: int = 8
    map_delays: tuple[float, ...] = (0.5, 1.5, 3.0)
    map_duration_s: float = 60.0
    map_train_episodes: int = 3
    ns3_cells: tuple[str, ...] = ("gaussian/2", "10/2", "55/2", "10/4")
    ns3_seeds: int = 3
    map_seeds: int = 3
    budget: int = GROUND_DEFAULTS["learner.budget"]
    learner_c: float = GROUND_DEFAULTS["learner.c"]
    learner_length_scale: float = GROUND_DEFAULTS["learner.length_scale"]
    train_every_step: bool = GROUND_DEFAULTS["learner.train_every_step"]
    tracking: str = "smoothed"
    planner_state: str = "reference"
    wind_mean_xy: tuple[float, float] = (0.0, 0.0)
    wind_gust_std: float = 0.0
    delay_variance: float = 0.2
    uplink_mean_s: float = 0.7
    downlink_mean_s: float = 2.5
    link_order: str = "independent"
    fig4_means_s: tuple[float, float] = (1.5, 2.5)
    test_episode: int = 1000
    recovery_window: int = 3

    @classmethod
    def full(cls, seeds: int = 5) -> ExperimentConfig:
        """The default run: ``seeds`` seeds (1..seeds), paper-sized experiments."""
        return cls(seeds=tuple(range(1, seeds + 1)))

    @classmethod
    def quick(cls, seeds: int = 2) -> ExperimentConfig:
        """A smoke-test run: short episodes, few iterations, a small budget."""
        return cls(seeds=tuple(range(1, seeds + 1)), fig1_duration_s=15.0, fig1_delays=(0.0, 1.0),
                   fig2_duration_s=20.0, fig2_train_episodes=2, fig3_duration_s=12.0, fig3_iterations=6,
                   fig4_duration_s=12.0, fig4_iterations_before=3, fig4_iterations_after=3, map_delays=(1.0,),
                   map_duration_s=15.0, map_train_episodes=1, map_seeds=2, budget=60, recovery_window=2,
                   ns3_cells=())  # ns-3's import (11-17 s per process) would dominate a quick run

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return asdict(self)


@dataclass(frozen=True)
class Task:
    """One unit of work: experiment, seed, variant (delay mean, mode or map cell)."""

    experiment: str
    seed: int
    variant: str
    config: ExperimentConfig = field(default_factory=ExperimentConfig)

    @property
    def label(self) -> str:
        return f"{self.experiment} {self.variant} seed {self.seed}"

    def cost(self) -> float:
        """Rough relative cost, to start the longest tasks first."""
        c = self.config
        learning = self.variant.startswith(LEARNING_MODES)
        if self.experiment == "fig1":
            return c.fig1_duration_s
        if self.experiment == "fig2":
            return c.fig2_duration_s * (1 + (c.fig2_train_episodes if learning else 0))
        if self.experiment == "fig3":
            return c.fig3_duration_s * (c.fig3_iterations + 2) * (3.0 if self.variant == "batch" else
                                                                  2.0 if learning else 1.0)
        if self.experiment == "map":
            return c.map_duration_s * (2 * c.map_train_episodes + 4) * 1.5
        if self.experiment == "ns3":
            return c.map_duration_s * (2 * c.map_train_episodes + 4) * 2.5 * int(self.variant.split("/")[1]) / 2
        if self.experiment in ("ages", "profiles"):
            return c.fig2_duration_s
        return c.fig4_duration_s * 2 * (c.fig4_iterations_before + c.fig4_iterations_after + 2) * 1.5


def extra_methods() -> tuple[str, ...]:
    """Installed compensation methods beyond the paper's modes: the shipped baselines and any plugin.

    They join the leaderboard: Fig. 2, Fig. 3 and every map cell.
    """
    return tuple(m for m in installed_estimators() if m not in FIG2_MODES)


# -- scenarios ------------------------------------------------------------------
def gaussian_delay(prefix: str, mean: float, variance: float) -> dict[str, Any]:
    """Flat relay keys of a N(mean, variance) delay; mean 0 is a constant zero.

    A zero-mean Gaussian delay would be truncated at 0 and so have a
    positive mean (0.36 s for variance 0.2), which is not "no delay".
    """
    if mean == 0.0:
        return {f"{prefix}.delay.type": "constant", f"{prefix}.delay.value": 0.0}
    return {f"{prefix}.delay.type": "gaussian", f"{prefix}.delay.mean": float(mean),
            f"{prefix}.delay.variance": float(variance)}


def base_scenario(seed: int, reference: str = "step", compensation: str = "linear",
                  config: ExperimentConfig | None = None, profiles: Sequence[str] = PROFILES,
                  features: str = "paper", standardize: bool = False) -> Scenario:
    """The paper's setup (Sec. VI) as a scenario, like ``config/step.yaml``.

    Parameters
    ----------
    seed : int
        The scenario seed (link and wind randomness).
    reference : {"step", "waypoints"}
    compensation : str
        Ground station compensation mode.
    config : ExperimentConfig, optional
        Learner settings, vehicles, wind and delays.
    profiles : sequence of str
        Vehicle profile of each UAV (default: the two shipped profiles).
    features, standardize : str, bool
        The learner's feature set and standardisation.
    """
    cfg = config or ExperimentConfig()
    ground: dict[str, Any] = {
        "compensation": compensation, "mpc.horizon": 20, "mpc.control_horizon": 20, "mpc.q_weight": 2.0,
        "mpc.r_weight": 10.0, "mpc.state_bound": 10.0, "mpc.input_bound": 1.0,
        "learner.c": cfg.learner_c, "learner.length_scale": cfg.learner_length_scale,
        "learner.budget": cfg.budget, "learner.train_every_step": cfg.train_every_step,
        "learner.features": features, "learner.standardize": standardize, "planner_state": cfg.planner_state}
    if reference == "step":
        ground.update({"reference.type": "step", "reference.target": list(STEP_TARGET)})
    elif reference == "waypoints":
        ground.update({"reference.type": "waypoints", "reference.times": list(WAYPOINT_TIMES),
                       "reference.points": list(WAYPOINT_POINTS)})
    else:
        raise ValueError(f"reference must be step or waypoints, got {reference!r}")
    relay = {**gaussian_delay("uplink", cfg.uplink_mean_s, cfg.delay_variance),
             **gaussian_delay("downlink", cfg.downlink_mean_s, cfg.delay_variance),
             "uplink.order": cfg.link_order, "downlink.order": cfg.link_order}
    return Scenario(
        shared={"n_uav": 2, "control_period": 0.1, "planning_gain": 0.05, "seed": int(seed),
                "initial_positions": [STEP_START[0], STEP_START[1], STEP_START[0], STEP_START[1]]},
        ground=ground,
        vehicle={"profiles": list(profiles), "altitude": 1.0, "tracking": cfg.tracking,
                 "wind.mean": list(cfg.wind_mean_xy), "wind.gust_std": cfg.wind_gust_std},
        relay=relay, simulation={"duration": 60.0, "episodes": 1})


# -- metrics --------------------------------------------------------------------
def settling_time(times: np.ndarray, distance: np.ndarray, tolerance: float) -> float:
    """First time after which ``distance`` stays within ``tolerance``.

    Parameters
    ----------
    times : np.ndarray, shape (K,)
    distance : np.ndarray, shape (K,)
    tolerance : float

    Returns
    -------
    float
        ``times[0]`` if always within, NaN if the last sample is outside
        (it never settles within the series).
    """
    t = np.asarray(times, dtype=float)
    d = np.asarray(distance, dtype=float)
    if t.shape != d.shape or t.ndim != 1 or t.size == 0:
        raise ValueError(f"times and distance must be 1-D of one length, got {t.shape} and {d.shape}")
    outside = np.flatnonzero(~(d <= tolerance))
    if outside.size == 0:
        return float(t[0])
    last = int(outside[-1])
    return math.nan if last == t.size - 1 else float(t[last + 1])


def overshoot(xy: np.ndarray, start: Sequence[float], target: Sequence[float]) -> float:
    """Largest projection past ``target`` along the step direction, over ticks and UAVs.

    Parameters
    ----------
    xy : np.ndarray, shape (K, N, 2) or (K, 2)
    start, target : sequence of 2 floats

    Returns
    -------
    float
        >= 0, m.
    """
    s, g = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
    direction = g - s
    norm = float(np.linalg.norm(direction))
    if norm == 0.0:
        raise ValueError("start and target coincide: the step direction is undefined")
    proj = (np.asarray(xy, dtype=float) - g) @ (direction / norm)
    return max(0.0, float(np.max(proj)))


def recovery_iterations(errors: Sequence[float], switch_index: int, window: int = 3,
                        level: float | None = None) -> tuple[int, bool, float]:
    """Post-switch iterations above the pre-switch level before the first one back under it.

    Parameters
    ----------
    errors : sequence of float
        Training error per iteration.
    switch_index : int
        Index of the first iteration after the switch.
    window : int
        Pre-switch iterations whose maximum is the level.
    level : float, optional
        Use this level instead (e.g. the steady training error of a learner
        trained only at the new delay).

    Returns
    -------
    (int, bool, float)
        The count, whether it got back (else the count is censored at the
        number of post-switch iterations), and the level.
    """
    e = np.asarray(errors, dtype=float)
    if not 1 <= window <= switch_index < e.size:
        raise ValueError(f"need 1 <= window <= switch_index < len(errors), got {window}, {switch_index}, {e.size}")
    if level is None:
        level = float(np.max(e[switch_index - window: switch_index]))
    for j, value in enumerate(e[switch_index:]):
        if value <= level:
            return j, True, level
    return int(e.size - switch_index), False, level


def back_under_level(errors: Sequence[float], switch_index: int, level: float = PAPER_LEVEL_M) -> tuple[int, bool]:
    """First post-switch iteration (0-based) from which every training error stays under ``level``.

    Returns
    -------
    (int, bool)
        The iteration and whether it got there; censored at the number of
        post-switch iterations (and False) if the last iteration is not under.
    """
    post = np.asarray(errors, dtype=float)[switch_index:]
    if post.size == 0:
        raise ValueError("no post-switch iterations")
    above = np.flatnonzero(~(post < level))
    if above.size == 0:
        return 0, True
    last = int(above[-1])
    return (int(post.size), False) if last == post.size - 1 else (last + 1, True)


# -- experiments ------------------------------------------------------------------
def _series(result: EpisodeResult, stride: int = 1) -> dict[str, Any]:
    """Plot series of one episode (x-y positions, reference, inputs), decimated."""
    sl = slice(None, None, stride)
    return {"times": result.times[sl].round(3).tolist(),
            "reference": result.reference[sl].round(4).tolist(),
            "positions": result.positions[sl, :, :2].round(4).tolist(),
            "inputs": result.applied_inputs[sl].round(4).tolist(),
            "error": result.tracking_error_per_step()[sl].round(4).tolist()}


def _delays_seen(result: EpisodeResult) -> dict[str, float]:
    """Per-packet downlink delays against the observation ages the estimator used."""
    delays = np.concatenate([np.asarray(d, dtype=float) for d in result.downlink_delays])
    ages = result.observation_ages()
    return {"downlink_delay_mean_s": float(delays.mean()), "downlink_delay_std_s": float(delays.std()),
            "observation_age_mean_s": float(ages.mean()), "observation_age_std_s": float(ages.std())}


def _test_metrics(result: EpisodeResult) -> dict[str, Any]:
    return {"tracking_error_m": result.tracking_error(), "planner_tracking_error_m": result.planner_tracking_error(),
            "input_chattering": result.input_chattering(),
            "estimation_error_m": result.estimation_error(), **_delays_seen(result)}


def _train(sim: Simulator, iterations: int, duration_s: float,
           on_iteration: Callable[[Simulator, int], None] | None = None,
           step_times: list[np.ndarray] | None = None) -> dict[str, list[Any]]:
    """``iterations`` training episodes; per iteration the error, per-UAV samples and pairs seen.

    ``step_times``, if given, collects each episode's compensation time per tick (s).
    """
    out: dict[str, list[Any]] = {"train_error_m": [], "train_samples": [], "pairs_seen": [], "learner_update_s": []}
    for i in range(iterations):
        if on_iteration is not None:
            on_iteration(sim, i)
        episode = sim.run_episode(duration_s)
        if step_times is not None:
            step_times.append(episode.estimator_time_s)
        out["train_error_m"].append(episode.tracking_error())
        t0 = time.perf_counter()
        sim.end_episode()
        out["learner_update_s"].append(time.perf_counter() - t0)
        out["train_samples"].append([int(e.sample_count) for e in sim.ground.estimators])
        out["pairs_seen"].append([int(e.pairs_seen) for e in sim.ground.estimators])
    return out


def _test(sim: Simulator, duration_s: float, config: ExperimentConfig) -> EpisodeResult:
    """One test episode at the common episode index; the learners do not learn from it."""
    sim.episode = config.test_episode
    sim.ground.learning = False
    try:
        return sim.run_episode(duration_s)
    finally:
        sim.ground.learning = True


def _method_costs(sim: Simulator, step_times: Sequence[np.ndarray], training: dict[str, Any]) -> dict[str, Any]:
    """What the method cost and kept: median time per control step over every tick, samples, fallbacks."""
    ticks = np.concatenate([np.asarray(t, dtype=float) for t in step_times]) if step_times else np.zeros(0)
    ticks = ticks[np.isfinite(ticks)]
    updates = training.get("learner_update_s", [])
    return {"step_ms": float(np.median(ticks) * 1e3) if ticks.size else math.nan,
            "episode_update_s": float(np.mean(updates)) if updates else 0.0,
            "samples_kept": int(sim.ground.learner_samples), "fallbacks": int(sim.ground.estimator_fallbacks)}


def _learned_then_tested(scenario: Scenario, episodes: int, duration_s: float,
                         config: ExperimentConfig) -> tuple[EpisodeResult, dict[str, Any]]:
    """Train a method that learns for ``episodes`` iterations (the others not at all), then test.

    The training record carries the method's costs (:func:`_method_costs`).
    """
    sim = Simulator(scenario)
    step_times: list[np.ndarray] = []
    learns = sim.ground.estimators[0].uses_learner
    training: dict[str, Any] = _train(sim, episodes, duration_s, step_times=step_times) if learns else {}
    test = _test(sim, duration_s, config)
    return test, {**training, **_method_costs(sim, [*step_times, test.estimator_time_s], training)}


def learned_then_tested_metrics(scenario: Scenario, episodes: int, duration_s: float,
                                config: ExperimentConfig) -> dict[str, Any]:
    """The train-then-test protocol of Fig. 2 and the map on any scenario: test metrics, training record, costs."""
    result, training = _learned_then_tested(scenario, episodes, duration_s, config)
    return {**_test_metrics(result), **training}


def run_fig1(seed: int, variant: str, config: ExperimentConfig) -> dict[str, Any]:
    """Fig. 1: step with uplink N(mean, variance), no downlink delay, no downlink compensation.

    ``variant`` is the delay mean, prefixed ``mismatched`` for the mismatched vehicles.
    """
    tracking = MISMATCHED if variant.startswith(MISMATCHED) else config.tracking
    cfg = replace(config, uplink_mean_s=float(variant.removeprefix(MISMATCHED)), downlink_mean_s=0.0,
                  tracking=tracking)
    sim = Simulator(base_scenario(seed, "step", "none", cfg))
    result = _test(sim, cfg.fig1_duration_s, cfg)
    distance = result.tracking_error_per_step()
    initial = float(np.linalg.norm(np.subtract(STEP_TARGET, STEP_START)))
    settle = settling_time(result.times, distance, 0.05 * initial)
    settled = math.isfinite(settle)
    return {"settling_time_s": settle if settled else float(result.duration_s), "settled": settled,
            "overshoot_m": overshoot(result.positions[:, :, :2], STEP_START, STEP_TARGET),
            "tracking_error_m": result.tracking_error(), "planner_tracking_error_m": result.planner_tracking_error(),
            "series": _series(result, 2)}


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
    result, training = _learned_then_tested(scenario, config.fig2_train_episodes, config.fig2_duration_s, config)
    return {**_test_metrics(result), **training, "series": _series(result, 2)}


def run_fig3(seed: int, mode: str, config: ExperimentConfig) -> dict[str, Any]:
    """Fig. 3: step, ``fig3_iterations`` training iterations, then a test.

    Linear and oracle fly the iterations too, for reference; another method
    that does not learn is only tested (iterations would change nothing).
    """
    sim = Simulator(base_scenario(seed, "step", mode, config))
    iterations = config.fig3_iterations if mode in FIG3_MODES or sim.ground.estimators[0].uses_learner else 0
    t0 = time.perf_counter()
    training = _train(sim, iterations, config.fig3_duration_s)
    train_wall = time.perf_counter() - t0
    result = _test(sim, config.fig3_duration_s, config)
    samples = training["train_samples"]
    out = {"test_tracking_error_m": result.tracking_error(),
           "test_planner_tracking_error_m": result.planner_tracking_error(), **training, **_delays_seen(result),
           "final_train_samples": max(samples[-1]) if samples else 0, "train_wall_s": train_wall,
           "series": _series(result, 2)}
    if mode == "online" and fig4_reference_is_fig3(config):
        # Fig. 4's reference learner is tested at both of Fig. 4's delays.
        before = config.fig4_means_s[0]
        sim.relay_config = relay_config_from_parameters(
            base_scenario(seed, "step", mode, replace(config, downlink_mean_s=before)).node_parameters("relay"))
        out[f"test_tracking_error_m.delay_{before:g}"] = _test(sim, config.fig3_duration_s, config).tracking_error()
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

    training = _train(sim, config.fig4_iterations_before + config.fig4_iterations_after, config.fig4_duration_s,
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
        test = _test(sim, config.fig4_duration_s, config)
        out[f"test_tracking_error_m.delay_{m:g}"] = test.tracking_error()
        out[f"series.delay_{m:g}"] = _series(test, 2)
    return out


def fig4_reference_is_fig3(config: ExperimentConfig) -> bool:
    """Fig. 3's online run flies exactly Fig. 4's episodes at the post-switch delay.

    Same step scenario and seed, same episode length, as many iterations
    and the post-switch delay as Fig. 3's: so the learner "trained only at
    the post-switch delay" needs no run of its own.
    """
    return (config.fig3_iterations == config.fig4_iterations_before + config.fig4_iterations_after
            and config.fig3_duration_s == config.fig4_duration_s
            and config.downlink_mean_s == config.fig4_means_s[1])


def run_map_cell(seed: int, cell: str, config: ExperimentConfig) -> dict[str, Any]:
    """One cell of the learning map: ``<planner state>/<vehicles>/<downlink mean>``, every MAP_MODES mode.

    ``vehicles`` is a profile both UAVs fly with the default tracking, or
    ``mismatched``: the two profiles with the mismatched tracking. Linear,
    oracle and the run without delay are tested once, the learning modes
    after ``map_train_episodes``.
    """
    planner_state, vehicles, delay = cell.split("/")
    mismatched = vehicles == MISMATCHED
    cfg = replace(config, planner_state=planner_state, downlink_mean_s=float(delay),
                  tracking=MISMATCHED if mismatched else config.tracking)
    profiles = PROFILES if mismatched else (vehicles, vehicles)
    errors, planner = {}, {}
    for mode in (*MAP_MODES, *extra_methods(), NO_DELAY):
        run_cfg = replace(cfg, uplink_mean_s=0.0, downlink_mean_s=0.0) if mode == NO_DELAY else cfg
        scenario = base_scenario(seed, "waypoints", "linear" if mode == NO_DELAY else mode, run_cfg,
                                 profiles=profiles)
        result, _ = _learned_then_tested(scenario, cfg.map_train_episodes, cfg.map_duration_s, cfg)
        errors[mode], planner[mode] = result.tracking_error(), result.planner_tracking_error()
    return {"tracking_error_m": errors, "planner_tracking_error_m": planner, "planner_state": planner_state,
            "vehicles": vehicles, "delay_s": float(delay),
            "gap_closed": {m: gap_closed(planner["linear"], e, planner["oracle"]) for m, e in planner.items()
                           if m not in (*REFERENCE_MODES, NO_DELAY)}}


def ns3_scenario(seed: int, mode: str, cell: str, config: ExperimentConfig) -> Scenario:
    """The map's waypoint scenario for an ns-3 cell ``<distance m>/<UAVs>`` (or ``gaussian/<UAVs>``).

    The vehicles alternate the two profiles, as in Fig. 2; the UAVs start on
    a 0.5 m grid at the origin and the ground station's antenna is at
    (-distance, 0, 1.5), so the waypoints take them up to 4 m further away.
    """
    where, fleet = cell.split("/")
    n = int(fleet)
    positions = [float(v) for i in range(n) for v in (i % 5 * 0.5, i // 5 * 0.5)]
    scenario = base_scenario(seed, "waypoints", mode, config).with_overrides(
        shared={"n_uav": n, "initial_positions": positions})
    if where != "gaussian":  # ns-3 decides delays, losses and order: the link takes no other keys
        scenario.relay.clear()
        scenario.relay.update({"uplink.delay.type": "ns3", "downlink.delay.type": "ns3",
                               "ns3.ground_position": [-float(where), 0.0, 1.5]})
    return scenario


def run_ns3_cell(seed: int, cell: str, config: ExperimentConfig) -> dict[str, Any]:
    """One cell of the map under the ns-3 channel: every MAP_MODES mode, as :func:`run_map_cell`.

    Also the links as the linear run's test episode saw them: the downlink's
    mean and 99th-percentile delay, its delivered fraction, and the
    observation age at use.
    """
    errors, planner, links = {}, {}, {}
    for mode in MAP_MODES:
        scenario = ns3_scenario(seed, mode, cell, config)
        result, _ = _learned_then_tested(scenario, config.map_train_episodes, config.map_duration_s, config)
        errors[mode], planner[mode] = result.tracking_error(), result.planner_tracking_error()
        if mode == "linear":
            delays = np.concatenate([np.asarray(d, dtype=float) for d in result.downlink_delays])
            links = {"downlink_delay_p99_s": float(np.percentile(delays, 99)) if delays.size else math.nan,
                     "downlink_delivered": delays.size / (len(result.times) * result.positions.shape[1]),
                     **(_delays_seen(result) if delays.size else {})}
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
    result = _test(Simulator(base_scenario(seed, "waypoints", "linear", cfg)), cfg.fig2_duration_s, cfg)
    return _test_metrics(result)


def map_cells(config: ExperimentConfig) -> list[str]:
    """Every map cell name, ``<planner state>/<vehicles>/<downlink mean>``."""
    return [f"{ps}/{v}/{d:g}" for ps in PLANNER_STATES for v in MAP_VEHICLES for d in config.map_delays]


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


# -- summary ------------------------------------------------------------------------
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


def _summarize_fig2(results: Sequence[dict[str, Any]], out: dict[str, Any]) -> None:
    linear, oracle = _by(results, "fig2", "linear"), _by(results, "fig2", "oracle")
    for mode in _variants(results, "fig2"):
        rows = _by(results, "fig2", mode)
        out[f"fig2.tracking_error_m.{mode}"] = mean_ci([r["tracking_error_m"] for r in rows])
        out[f"fig2.planner_tracking_error_m.{mode}"] = mean_ci([r["planner_tracking_error_m"] for r in rows])
        out[f"fig2.input_chattering.{mode}"] = mean_std([r["input_chattering"] for r in rows])
        out[f"fig2.estimation_error_m.{mode}"] = mean_std([r["estimation_error_m"] for r in rows])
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
            gap: dict[str, Any] = mean_ci([r["gap_closed"][mode] for r in rows])
            out[f"map.gap_closed.{mode}.{key}"] = gap
            if math.isfinite(gap["mean"]):
                helped.setdefault(mode, []).append(1.0 if gap["ci95"][0] > 0 else 0.0)
        for mode in rows[0]["tracking_error_m"]:
            out[f"map.tracking_error_m.{mode}.{key}"] = mean_std([r["tracking_error_m"][mode] for r in rows])
            out[f"map.planner_tracking_error_m.{mode}.{key}"] = mean_std(
                [r["planner_tracking_error_m"][mode] for r in rows])
        per_mode = {m: [{"seed": r["seed"], "e": r["planner_tracking_error_m"][m]} for r in rows]
                    for m in rows[0]["planner_tracking_error_m"]}
        _headroom(f"map.{key}", per_mode, "e", out)
    # The leaderboard's map column: in how many cells (of those with a gap) the interval is above 0.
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
            out[f"ns3.paired_minus_linear_m.{mode}.{key}"] = mean_ci(
                [r["planner_tracking_error_m"][mode] - r["planner_tracking_error_m"]["linear"] for r in rows])
        for name in ("downlink_delay_mean_s", "downlink_delay_p99_s", "downlink_delivered", "observation_age_mean_s"):
            out[f"ns3.{name}.{key}"] = mean_std([r.get(name, math.nan) for r in rows])


def summarize(results: Sequence[dict[str, Any]], config: ExperimentConfig) -> dict[str, Any]:
    """Flat dotted keys -> ``{"mean", "std", "n"}`` over seeds (plus ``ci95`` where an interval is given).

    Main keys: ``fig1.{settling_time_s,overshoot_m,unsettled,tracking_error_m}.<mean>``;
    ``fig2.{tracking_error_m,input_chattering}.<mode>``, ``fig2.gap_closed.<mode>``,
    ``fig2.chattering_paired_minus_linear.<mode>``, ``fig2.linear_minus_oracle_m``;
    ``fig3.test_tracking_error_m.<mode>``, ``fig3.gap_closed.<mode>``,
    ``fig3.{pruned_fraction,iterations_at_budget,fill_iteration}.online``,
    ``fig3.train_error_m.<mode>.iter_NN``; ``fig4.back_under_0p4_m.iteration``,
    ``fig4.paired_online_minus_linear_m.iter_NN``, ``fig4.train_error_m.<variant>.iter_NN``;
    ``map.gap_closed.<mode>.<profile>.<delay>`` (``map_ff`` with velocity
    feed-forward); ``observation_age_s.downlink.mean`` (Fig. 2 linear test),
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
