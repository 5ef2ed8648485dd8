"""In-process simulator benchmark: simulated seconds per wall second for N UAVs.

``netuav_sim/config/step.yaml`` with ``n_uav`` overridden in the shared
section, compensation ``linear`` (the profiles cycle over the UAVs; initial
positions on a 1 m grid so that the pybullet bodies do not overlap).  The
figure is ``EpisodeResult.realtime_factor`` of one episode, per repeat.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from netuav_sim.scenario import Scenario
from netuav_sim.simulator import Simulator

from .common import REPO, figure

NS = (1, 2, 4, 8, 16, 32)


def scenario(n: int) -> Scenario:
    base = Scenario.from_file(REPO / "netuav_sim" / "config" / "step.yaml")
    positions: list[float] = []
    for i in range(n):
        positions += [float(i % 6), float(i // 6)]
    return base.with_overrides(shared={"n_uav": n, "initial_positions": positions}, ground={"compensation": "linear"})


def realtime_factor(scenario_of: Callable[[int], Scenario], n: int, duration_s: float, repeats: int) -> dict[str, Any]:
    """The figure of ``repeats`` fresh single episodes of ``scenario_of(n)``."""
    rtf = [Simulator(scenario_of(n)).run_episode(duration_s).realtime_factor for _ in range(repeats)]
    return figure(rtf, "x real time", simulated_s=duration_s, repeats=repeats, compensation="linear")


def run(quick: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    duration, repeats = (2.0, 1) if quick else (20.0, 3)
    for n in NS:
        dur = duration if n <= 8 or not quick else 1.0
        out[f"sim.realtime_factor.n{n}"] = realtime_factor(scenario, n, dur, repeats)
    return out
