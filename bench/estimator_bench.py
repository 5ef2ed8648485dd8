"""Compensation methods: wall time per control step of every installed method, ms.

``netuav_sim/config/step.yaml`` (2 UAVs, downlink N(2.5, 0.2)) with
``compensation`` set to the method (its own parameters at their defaults),
in the in-process simulator: a learning method first gets one training
episode and its episode training, then one measured episode, in which it
goes on learning as in a live run (no test mode). A sample is one control
step's ``EpisodeResult.estimator_time_s``: for every UAV, forming ``gamma``
(eq. 4) and the observation and the method's estimate, plus the learning
after the step (``train_pending``); so ``linear`` is the floor every method
pays. The episode training at the end is not in it (``lssvr.batch_refit_ms``
is the LS-SVR's).
"""

from __future__ import annotations

from typing import Any

from netuav_ground.estimators import installed_estimators
from netuav_sim.scenario import Scenario
from netuav_sim.simulator import Simulator

from .common import REPO, figure, null_figure


def step_ms(method: str, duration_s: float) -> dict[str, Any]:
    """The figure of ``method``: per-step estimator time of one measured episode."""
    base = Scenario.from_file(REPO / "netuav_sim" / "config" / "step.yaml")
    sim = Simulator(base.with_overrides(ground={"compensation": method}))
    if sim.ground.estimators[0].uses_learner:
        sim.run_episode(duration_s)
        sim.end_episode()
    result = sim.run_episode(duration_s)
    return figure(result.estimator_time_s * 1e3, "ms", simulated_s=duration_s, n_uav=sim.ground_config.n_uav,
                  samples_held=sim.ground.learner_samples, fallbacks=sim.ground.estimator_fallbacks)


def run(quick: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    duration = 5.0 if quick else 30.0
    for method in installed_estimators():
        try:
            out[f"estimator.step_ms.{method}"] = step_ms(method, duration)
        except (ValueError, TypeError) as exc:  # a plugin that needs parameters, or will not build
            out[f"estimator.step_ms.{method}"] = null_figure(f"could not build: {exc}"[:300], unit="ms")
    return out
