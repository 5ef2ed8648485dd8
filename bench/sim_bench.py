"""In-process simulator benchmark: simulated seconds per wall second for N UAVs.

``netuav_sim/config/step.yaml`` with ``n_uav`` overridden in the shared
section, compensation ``linear`` (the profiles cycle over the UAVs; initial
positions on a 1 m grid so that the pybullet bodies do not overlap).  The
figure is ``EpisodeResult.realtime_factor`` of one episode, per repeat.
"""

from __future__ import annotations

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
    return base.with_overrides(shared={"n_uav": n}, ground={"compensation": "linear"},
                               vehicle={"initial_positions": positions})


def run(quick: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    duration, repeats = (2.0, 1) if quick else (20.0, 3)
    for n in NS:
        dur = duration if n <= 8 or not quick else 1.0
        rtf = []
        for _ in range(repeats):
            sim = Simulator(scenario(n))
            rtf.append(sim.run_episode(dur).realtime_factor)
        out[f"sim.realtime_factor.n{n}"] = figure(rtf, "x real time", simulated_s=dur, repeats=repeats,
                                                  compensation="linear")
    return out
