"""The train-then-test protocol: training iterations, the common test episode, and what a method cost.

Every test episode uses episode index ``test_episode`` whatever the mode
(common random numbers); the learners do not learn from it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from netuav_sim.scenario import Scenario
from netuav_sim.simulator import EpisodeResult, Simulator

from .config import ExperimentConfig

__all__ = ["episode_series", "delays_seen", "episode_metrics", "train", "run_test_episode", "learned_then_tested",
           "learned_then_tested_metrics"]


def episode_series(result: EpisodeResult, stride: int = 1) -> dict[str, Any]:
    """Plot series of one episode (x-y positions, reference, inputs), decimated."""
    sl = slice(None, None, stride)
    return {"times": result.times[sl].round(3).tolist(),
            "reference": result.reference[sl].round(4).tolist(),
            "positions": result.positions[sl, :, :2].round(4).tolist(),
            "inputs": result.applied_inputs[sl].round(4).tolist(),
            "error": result.tracking_error_per_step()[sl].round(4).tolist()}


def delays_seen(result: EpisodeResult) -> dict[str, float]:
    """Per-packet downlink delays against the observation ages the estimator used."""
    delays = np.concatenate([np.asarray(d, dtype=float) for d in result.downlink_delays])
    ages = result.observation_ages()
    return {"downlink_delay_mean_s": float(delays.mean()), "downlink_delay_std_s": float(delays.std()),
            "observation_age_mean_s": float(ages.mean()), "observation_age_std_s": float(ages.std())}


def episode_metrics(result: EpisodeResult) -> dict[str, Any]:
    return {"tracking_error_m": result.tracking_error(), "planner_tracking_error_m": result.planner_tracking_error(),
            "input_chattering": result.input_chattering(),
            "estimation_error_m": result.estimation_error(), "estimate_lead_m": result.estimate_lead(),
            "estimate_lead_decelerating_m": result.estimate_lead(phase="decelerating"), **delays_seen(result)}


def train(sim: Simulator, iterations: int, duration_s: float,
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


def run_test_episode(sim: Simulator, duration_s: float, config: ExperimentConfig) -> EpisodeResult:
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


def learned_then_tested(scenario: Scenario, episodes: int, duration_s: float,
                         config: ExperimentConfig) -> tuple[EpisodeResult, dict[str, Any]]:
    """Train a method that learns for ``episodes`` iterations (the others not at all), then test.

    The training record carries the method's costs (:func:`_method_costs`).
    """
    sim = Simulator(scenario)
    step_times: list[np.ndarray] = []
    learns = sim.ground.estimators[0].uses_learner
    training: dict[str, Any] = train(sim, episodes, duration_s, step_times=step_times) if learns else {}
    test = run_test_episode(sim, duration_s, config)
    return test, {**training, **_method_costs(sim, [*step_times, test.estimator_time_s], training)}


def learned_then_tested_metrics(scenario: Scenario, episodes: int, duration_s: float,
                                config: ExperimentConfig) -> dict[str, Any]:
    """The train-then-test protocol of Fig. 2 and the map on any scenario: test metrics, training record, costs."""
    result, training = learned_then_tested(scenario, episodes, duration_s, config)
    return {**episode_metrics(result), **training}
