"""The paper's four experiments (Sec. VI, Figs. 1-4) on the in-process simulator.

ROS-free: each experiment is a plain function of (seed, variant, config)
that builds its scenario in code, runs :class:`~netuav_sim.simulator.Simulator`
episodes and returns a JSON-able dict of metrics and (small) time series.
:mod:`netuav_sim.reproduce` spreads the tasks over a process pool and
:mod:`netuav_sim.report` turns their results into tables and plots.

Definitions
-----------
Tracking / training error
    The paper's error, per time step: mean over ticks and UAVs of the x-y
    distance to the reference (:meth:`EpisodeResult.tracking_error`), m.
Settling time (Fig. 1)
    First time after which the fleet-mean distance to the reference stays
    within ``settling_fraction`` (5 %) of its initial value (0.1414 m for
    the step (0, 0) -> (2, -2)). An episode that never settles is censored
    at its duration (and counted as unsettled).
Overshoot (Fig. 1)
    Maximum over ticks and UAVs of the projection of ``position - target``
    on the step direction (0 if no UAV passes the target), m.
Recovery iterations (Fig. 4)
    Number of post-switch iterations whose training error is above the
    pre-switch level (the maximum training error of the last
    ``recovery_window`` pre-switch iterations) before the first one at or
    under it; 0 means no degradation. Censored at the number of post-switch
    iterations if it never gets back.
Input chattering (Fig. 2)
    Mean ``|delta u|`` of the applied inputs over ticks, axes and UAVs.

Seeds: the scenario's ``seed`` is the experiment seed; the simulator draws
each episode's link randomness from (seed, episode index). Every test
episode uses episode index ``test_episode`` whatever the mode, so the modes
compared in one seed see the same delay realisations (common random
numbers) in the test.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from netuav_netem.relay_config import relay_config_from_parameters

from .scenario import Scenario
from .simulator import EpisodeResult, Simulator

__all__ = [
    "ExperimentConfig",
    "Task",
    "EXPERIMENTS",
    "FIG2_MODES",
    "FIG3_MODES",
    "base_scenario",
    "gaussian_delay",
    "settling_time",
    "overshoot",
    "recovery_iterations",
    "mean_std",
    "make_tasks",
    "summarize",
    "run_task",
]

EXPERIMENTS = ("fig1", "fig2", "fig3", "fig4")
FIG2_MODES = ("none", "linear", "batch", "online")
FIG3_MODES = ("batch", "online")
STEP_START = (0.0, 0.0)
STEP_TARGET = (2.0, -2.0)
WAYPOINT_TIMES = (0.0, 15.0, 30.0, 45.0)
WAYPOINT_POINTS = (2.0, -2.0, 4.0, 0.0, 2.0, 2.0, 0.0, 0.0)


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
        10 Hz gives about 300 training pairs per UAV and iteration: the
        first ~5 s of an episode produce none, since a pair needs the
        delayed state of its own step).
    fig4_duration_s, fig4_iterations_before, fig4_iterations_after : float, int, int
        Fig. 4: iterations with downlink N(1.5, 0.2), then with N(2.5, 0.2).
    budget : int
        Online LS-SVR budget, per UAV (one learner per UAV).
    learner_c, learner_length_scale : float
        LS-SVR regularisation and RBF length scale (features [y, gamma], m).
    train_every_step : bool
        Online learner updated at every pair instead of once per iteration.
    delay_variance : float
        Variance of every Gaussian delay, s^2 (paper: 0.2).
    uplink_mean_s : float
        Uplink delay mean of Figs. 2-4, s (paper: 0.7).
    downlink_mean_s : float
        Downlink delay mean of Figs. 2-3, s (paper: 2.5).
    fig4_means_s : tuple of float
        Fig. 4's downlink means before and after the switch, s.
    test_episode : int
        Episode index of every test episode (common random numbers).
    recovery_window : int
        Pre-switch iterations that set Fig. 4's pre-switch level.
    online_exact_refresh : bool
        Diagnostic only: refit the online learner exactly
        (``OnlineLSSVR.refresh``) after every iteration, to separate the
        online algorithm from numerical drift of its incremental updates.
    """

    seeds: tuple[int, ...] = (1, 2, 3, 4, 5)
    fig1_delays: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5)
    fig1_duration_s: float = 30.0
    fig2_duration_s: float = 60.0
    fig2_train_episodes: int = 6
    fig3_duration_s: float = 35.0
    fig3_iterations: int = 14
    fig4_duration_s: float = 35.0
    fig4_iterations_before: int = 10
    fig4_iterations_after: int = 5
    budget: int = 3000
    learner_c: float = 10.0
    learner_length_scale: float = 1.0
    train_every_step: bool = False
    delay_variance: float = 0.2
    uplink_mean_s: float = 0.7
    downlink_mean_s: float = 2.5
    fig4_means_s: tuple[float, float] = (1.5, 2.5)
    test_episode: int = 1000
    recovery_window: int = 3
    online_exact_refresh: bool = False

    @classmethod
    def full(cls, seeds: int = 5) -> ExperimentConfig:
        """The default run: ``seeds`` seeds (1..seeds), paper-sized experiments."""
        return cls(seeds=tuple(range(1, seeds + 1)))

    @classmethod
    def quick(cls, seeds: int = 2) -> ExperimentConfig:
        """A smoke-test run: short episodes, few iterations, a small budget."""
        return cls(seeds=tuple(range(1, seeds + 1)), fig1_duration_s=15.0, fig2_duration_s=20.0,
                   fig2_train_episodes=2, fig3_duration_s=12.0, fig3_iterations=4, fig4_duration_s=12.0,
                   fig4_iterations_before=3, fig4_iterations_after=3, budget=120, recovery_window=2)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return asdict(self)


@dataclass(frozen=True)
class Task:
    """One unit of work: experiment, seed, variant (delay mean or mode)."""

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
        if self.experiment == "fig1":
            return c.fig1_duration_s
        if self.experiment == "fig2":
            return c.fig2_duration_s * (1 + (c.fig2_train_episodes if self.variant in ("batch", "online") else 0))
        if self.experiment == "fig3":
            return c.fig3_duration_s * (c.fig3_iterations + 1) * (2.0 if self.variant == "batch" else 1.5)
        return c.fig4_duration_s * (c.fig4_iterations_before + c.fig4_iterations_after + 4) * 1.5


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
                  config: ExperimentConfig | None = None) -> Scenario:
    """The paper's setup (Sec. VI) as a scenario, like ``config/step.yaml``.

    Parameters
    ----------
    seed : int
        The scenario seed (link randomness).
    reference : {"step", "waypoints"}
    compensation : str
        Ground station compensation mode.
    config : ExperimentConfig, optional
        Learner settings and delays.
    """
    cfg = config or ExperimentConfig()
    ground: dict[str, Any] = {
        "compensation": compensation, "mpc.horizon": 20, "mpc.control_horizon": 20, "mpc.q_weight": 2.0,
        "mpc.r_weight": 10.0, "mpc.state_bound": 10.0, "mpc.input_bound": 1.0,
        "learner.c": cfg.learner_c, "learner.length_scale": cfg.learner_length_scale,
        "learner.budget": cfg.budget, "learner.train_every_step": bool(cfg.train_every_step
                                                                     and compensation == "online")}
    if reference == "step":
        ground.update({"reference.type": "step", "reference.target": list(STEP_TARGET)})
    elif reference == "waypoints":
        ground.update({"reference.type": "waypoints", "reference.times": list(WAYPOINT_TIMES),
                       "reference.points": list(WAYPOINT_POINTS)})
    else:
        raise ValueError(f"reference must be step or waypoints, got {reference!r}")
    relay = {**gaussian_delay("uplink", cfg.uplink_mean_s, cfg.delay_variance),
             **gaussian_delay("downlink", cfg.downlink_mean_s, cfg.delay_variance)}
    return Scenario(
        shared={"n_uav": 2, "control_period": 0.1, "planning_gain": 0.05, "seed": int(seed)},
        ground=ground,
        vehicle={"profiles": ["crazyflie_agile", "crazyflie_sluggish"],
                 "initial_positions": [STEP_START[0], STEP_START[1], STEP_START[0], STEP_START[1]],
                 "altitude": 1.0},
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


def mean_std(values: Sequence[float]) -> dict[str, float | int]:
    """``{"mean", "std", "n"}`` over seeds; std is the sample std (ddof=1), 0 for n = 1."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        raise ValueError("mean_std of no values")
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0, "n": int(v.size)}


# -- experiments ------------------------------------------------------------------
def _series(result: EpisodeResult, stride: int = 1) -> dict[str, Any]:
    """Plot series of one episode (x-y positions, reference, inputs), decimated."""
    sl = slice(None, None, stride)
    return {"times": result.times[sl].round(3).tolist(),
            "reference": result.reference[sl].round(4).tolist(),
            "positions": result.positions[sl, :, :2].round(4).tolist(),
            "inputs": result.applied_inputs[sl].round(4).tolist(),
            "error": result.tracking_error_per_step()[sl].round(4).tolist()}


def _per_uav_samples(sim: Simulator) -> list[int]:
    return [int(e.sample_count) for e in sim.ground.estimators]


def _train(sim: Simulator, iterations: int, duration_s: float, config: ExperimentConfig,
           on_iteration: Any = None) -> tuple[list[float], list[list[int]], list[float]]:
    """``iterations`` training episodes; returns errors, per-UAV samples and learner update times."""
    errors: list[float] = []
    samples: list[list[int]] = []
    update_s: list[float] = []
    for i in range(iterations):
        if on_iteration is not None:
            on_iteration(sim, i)
        result = sim.run_episode(duration_s)
        errors.append(result.tracking_error())
        t0 = time.perf_counter()
        sim.end_episode()
        if config.online_exact_refresh and sim.ground.config.compensation == "online":
            for estimator in sim.ground.estimators:
                learner = getattr(estimator, "_learner", None)
                if learner is not None:
                    learner.refresh()
        update_s.append(time.perf_counter() - t0)
        samples.append(_per_uav_samples(sim))
    return errors, samples, update_s


def _test(sim: Simulator, duration_s: float, config: ExperimentConfig) -> EpisodeResult:
    """One test episode at the common episode index; the learners are not trained on it."""
    sim.episode = config.test_episode
    return sim.run_episode(duration_s)


def run_fig1(seed: int, mean_delay: float, config: ExperimentConfig) -> dict[str, Any]:
    """Fig. 1: step with uplink N(mean, variance), no downlink delay, no downlink compensation."""
    cfg = replace(config, uplink_mean_s=mean_delay, downlink_mean_s=0.0)
    sim = Simulator(base_scenario(seed, "step", "none", cfg))
    result = _test(sim, cfg.fig1_duration_s, cfg)
    distance = result.tracking_error_per_step()
    initial = float(np.linalg.norm(np.subtract(STEP_TARGET, STEP_START)))
    settle = settling_time(result.times, distance, 0.05 * initial)
    settled = math.isfinite(settle)
    return {"settling_time_s": settle if settled else float(result.duration_s), "settled": settled,
            "overshoot_m": overshoot(result.positions[:, :, :2], STEP_START, STEP_TARGET),
            "tracking_error_m": result.tracking_error(), "series": _series(result, 2)}


def run_fig2(seed: int, mode: str, config: ExperimentConfig) -> dict[str, Any]:
    """Fig. 2: waypoints, downlink N(2.5, .2), uplink N(0.7, .2); train (learning modes) then test."""
    sim = Simulator(base_scenario(seed, "waypoints", mode, config))
    errors: list[float] = []
    samples: list[list[int]] = []
    if mode in ("batch", "online"):
        errors, samples, _ = _train(sim, config.fig2_train_episodes, config.fig2_duration_s, config)
    result = _test(sim, config.fig2_duration_s, config)
    return {"tracking_error_m": result.tracking_error(), "input_chattering": result.input_chattering(),
            "train_error_m": errors, "train_samples": samples, "series": _series(result, 2)}


def run_fig3(seed: int, mode: str, config: ExperimentConfig) -> dict[str, Any]:
    """Fig. 3: step, ``fig3_iterations`` training iterations, then a test episode."""
    sim = Simulator(base_scenario(seed, "step", mode, config))
    t0 = time.perf_counter()
    errors, samples, update_s = _train(sim, config.fig3_iterations, config.fig3_duration_s, config)
    train_wall = time.perf_counter() - t0
    result = _test(sim, config.fig3_duration_s, config)
    return {"test_tracking_error_m": result.tracking_error(), "train_error_m": errors,
            "train_samples": samples, "final_train_samples": max(samples[-1]) if samples else 0,
            "learner_update_s": update_s, "train_wall_s": train_wall, "series": _series(result, 2)}


def run_fig4(seed: int, config: ExperimentConfig) -> dict[str, Any]:
    """Fig. 4: online learner; downlink N(1.5, .2) then N(2.5, .2) after the switch; tests at both."""
    before, after = config.fig4_means_s
    scen = {m: base_scenario(seed, "step", "online", replace(config, downlink_mean_s=m)) for m in (before, after)}
    relays = {m: relay_config_from_parameters(s.node_parameters("relay"), s.base_dir) for m, s in scen.items()}
    sim = Simulator(scen[before])
    switch = config.fig4_iterations_before

    def set_delay(s: Simulator, i: int) -> None:
        # The ground station (and its learner) persists; only the links change.
        s.relay_config = relays[before if i < switch else after]

    errors, samples, _ = _train(sim, switch + config.fig4_iterations_after, config.fig4_duration_s, config,
                                set_delay)
    count, recovered, level = recovery_iterations(errors, switch, config.recovery_window)
    out: dict[str, Any] = {"train_error_m": errors, "train_samples": samples, "recovery_iterations": count,
                           "recovered": recovered, "pre_switch_level_m": level, "switch_index": switch}
    for m in (before, after):
        sim.relay_config = relays[m]
        test = _test(sim, config.fig4_duration_s, config)
        out[f"test_tracking_error_m.delay_{m:g}"] = test.tracking_error()
        out[f"series.delay_{m:g}"] = _series(test, 2)
        # The linear compensation at the same delay and test episode, for context.
        lin = Simulator(base_scenario(seed, "step", "linear", replace(config, downlink_mean_s=m)))
        out[f"linear_tracking_error_m.delay_{m:g}"] = _test(lin, config.fig4_duration_s, config).tracking_error()
    return out


def make_tasks(config: ExperimentConfig, experiments: Sequence[str] = EXPERIMENTS) -> list[Task]:
    """Every (experiment, seed, variant) of ``config``, longest first."""
    tasks: list[Task] = []
    for seed in config.seeds:
        if "fig1" in experiments:
            tasks += [Task("fig1", seed, f"{d:g}", config) for d in config.fig1_delays]
        if "fig2" in experiments:
            tasks += [Task("fig2", seed, m, config) for m in FIG2_MODES]
        if "fig3" in experiments:
            tasks += [Task("fig3", seed, m, config) for m in FIG3_MODES]
        if "fig4" in experiments:
            tasks.append(Task("fig4", seed, "online", config))
    return sorted(tasks, key=lambda t: -t.cost())


def run_task(task: Task) -> dict[str, Any]:
    """Run one task; returns its metrics with ``experiment``, ``seed``, ``variant`` and ``wall_s``."""
    t0 = time.perf_counter()
    if task.experiment == "fig1":
        out = run_fig1(task.seed, float(task.variant), task.config)
    elif task.experiment == "fig2":
        out = run_fig2(task.seed, task.variant, task.config)
    elif task.experiment == "fig3":
        out = run_fig3(task.seed, task.variant, task.config)
    elif task.experiment == "fig4":
        out = run_fig4(task.seed, task.config)
    else:
        raise ValueError(f"unknown experiment {task.experiment!r}")
    out.update(experiment=task.experiment, seed=task.seed, variant=task.variant,
               wall_s=time.perf_counter() - t0)
    return out


def _by(results: Sequence[dict[str, Any]], experiment: str, variant: str | None = None) -> list[dict[str, Any]]:
    rows = [r for r in results if r["experiment"] == experiment and (variant is None or r["variant"] == variant)]
    return sorted(rows, key=lambda r: r["seed"])


def summarize(results: Sequence[dict[str, Any]], config: ExperimentConfig) -> dict[str, dict[str, float | int]]:
    """Flat dotted keys -> ``{"mean", "std", "n"}`` over seeds.

    Keys: ``fig1.settling_time_s.<mean>``, ``fig1.overshoot_m.<mean>``,
    ``fig1.unsettled.<mean>`` (fraction), ``fig2.tracking_error_m.<mode>``,
    ``fig2.input_chattering.<mode>``, ``fig3.test_tracking_error_m.<mode>``,
    ``fig3.final_train_samples.<mode>`` (per UAV), ``fig3.train_error_m.<mode>.iter_NN``,
    ``fig3.train_samples.<mode>.iter_NN``, ``fig4.recovery_iterations``,
    ``fig4.recovered`` (fraction), ``fig4.test_tracking_error_m.delay_<m>``,
    ``fig4.linear_tracking_error_m.delay_<m>``, ``fig4.train_error_m.iter_NN``.
    Iterations are numbered from 1. Experiments without results are left out.
    """
    out: dict[str, dict[str, float | int]] = {}
    for d in config.fig1_delays:
        rows = _by(results, "fig1", f"{d:g}")
        if rows:
            key = str(float(d))  # "0.0", "0.5", "1.0", "1.5"
            out[f"fig1.settling_time_s.{key}"] = mean_std([r["settling_time_s"] for r in rows])
            out[f"fig1.overshoot_m.{key}"] = mean_std([r["overshoot_m"] for r in rows])
            out[f"fig1.unsettled.{key}"] = mean_std([0.0 if r["settled"] else 1.0 for r in rows])
            out[f"fig1.tracking_error_m.{key}"] = mean_std([r["tracking_error_m"] for r in rows])
    for mode in FIG2_MODES:
        rows = _by(results, "fig2", mode)
        if rows:
            out[f"fig2.tracking_error_m.{mode}"] = mean_std([r["tracking_error_m"] for r in rows])
            out[f"fig2.input_chattering.{mode}"] = mean_std([r["input_chattering"] for r in rows])
    for mode in FIG3_MODES:
        rows = _by(results, "fig3", mode)
        if rows:
            out[f"fig3.test_tracking_error_m.{mode}"] = mean_std([r["test_tracking_error_m"] for r in rows])
            out[f"fig3.final_train_samples.{mode}"] = mean_std([r["final_train_samples"] for r in rows])
            for i in range(len(rows[0]["train_error_m"])):
                out[f"fig3.train_error_m.{mode}.iter_{i + 1:02d}"] = mean_std([r["train_error_m"][i] for r in rows])
                out[f"fig3.train_samples.{mode}.iter_{i + 1:02d}"] = mean_std(
                    [max(r["train_samples"][i]) for r in rows])
    rows = _by(results, "fig4")
    if rows:
        out["fig4.recovery_iterations"] = mean_std([r["recovery_iterations"] for r in rows])
        out["fig4.recovered"] = mean_std([1.0 if r["recovered"] else 0.0 for r in rows])
        out["fig4.pre_switch_level_m"] = mean_std([r["pre_switch_level_m"] for r in rows])
        for m in config.fig4_means_s:
            out[f"fig4.test_tracking_error_m.delay_{m:g}"] = mean_std(
                [r[f"test_tracking_error_m.delay_{m:g}"] for r in rows])
            out[f"fig4.linear_tracking_error_m.delay_{m:g}"] = mean_std(
                [r[f"linear_tracking_error_m.delay_{m:g}"] for r in rows])
        # Diagnostic: recovery to the steady level of a learner trained only at
        # the new delay (Fig. 3's online run of the same seed, last iterations).
        steady = {r["seed"]: float(np.max(r["train_error_m"][-config.recovery_window:]))
                  for r in _by(results, "fig3", "online")}
        if all(r["seed"] in steady for r in rows):
            rec = [recovery_iterations(r["train_error_m"], r["switch_index"], config.recovery_window,
                                       level=steady[r["seed"]]) for r in rows]
            out["fig4.recovery_iterations_vs_fig3_level"] = mean_std([c for c, _, _ in rec])
            out["fig4.fig3_steady_level_m"] = mean_std([lv for _, _, lv in rec])
        for i in range(len(rows[0]["train_error_m"])):
            out[f"fig4.train_error_m.iter_{i + 1:02d}"] = mean_std([r["train_error_m"][i] for r in rows])
    return out
