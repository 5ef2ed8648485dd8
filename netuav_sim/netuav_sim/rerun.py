"""Re-run a recorded graph run in-process and print how far the two are apart.

``scripts/rerun.sh BAG`` (``ros2_run netuav_sim rerun BAG``): the bag's
experiment (:mod:`netuav_sim.experiment`) is flown by the in-process
simulator for the run's duration, and each UAV's true position from the
bag's ``uav<i>/ground_truth`` is compared with the simulator's at every
control tick. Time zero of the graph run is the ground station's first step
(its first ``/ground/diagnostics``), as it is the simulator's: before it the
vehicles hold their start in both.

A graph run on the wall clock (``clock: realtime``) depends on the machine:
when each node started, how the scheduler interleaved them, the delays as
the wall clock realised them. Its difference from the in-process run is
what that costs, not a bug; the in-process run is the deterministic one.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from netuav_common.errors import BagError, NetuavError
from netuav_common.errors import report as report_error

from .bag_evaluation import load_bag_run
from .code_digest import graph_digest
from .experiment import experiment_of_bag
from .simulator import Simulator

__all__ = ["UavDifference", "RerunReport", "rerun", "format_report", "main"]


@dataclass(frozen=True)
class UavDifference:
    """One UAV's positions, bag against in-process, over the compared ticks."""

    uav: int
    ticks: int  # control ticks compared
    max_m: float  # max ||p_bag - p_sim|| (x, y), m
    rms_m: float  # RMS of the same, m
    tracking_bag_m: float  # mean ||p - r|| in the bag, m
    tracking_sim_m: float  # mean ||p - r|| in-process, m
    input_max: float = 0.0  # max ||u_bag - u_sim|| of the applied inputs, m/s


@dataclass(frozen=True)
class LinkDifference:
    """One (direction, UAV)'s sampled delays, bag (records, in send order) against in-process."""

    direction: str
    uav: int
    packets_bag: int
    packets_sim: int
    max_s: float  # max |delay_bag - delay_sim| over the packets both have, s


@dataclass(frozen=True)
class RerunReport:
    bag: Path
    clock: str
    seed: int
    compensation: str
    duration_s: float
    same_code: bool  # the bag's source digest is this code's
    uavs: tuple[UavDifference, ...]
    links: tuple[LinkDifference, ...] = ()

    @property
    def max_m(self) -> float:
        """The largest position difference of any UAV, m."""
        return max((u.max_m for u in self.uavs), default=0.0)


def rerun(bag: str | Path) -> RerunReport:
    """Fly ``bag``'s experiment in-process and compare it with the bag.

    Raises
    ------
    BagError
        The bag has no experiment, no ground truth or no ground-station step.
    """
    bag = Path(bag)
    experiment = experiment_of_bag(bag)
    run = load_bag_run(bag)
    if run.diagnostics.shape[0] == 0:
        raise BagError("no /ground/diagnostics: the ground station never stepped, nothing to compare", bag)
    t0 = float(run.diagnostics[0, 0])
    recorded = float(max(truth[-1, 0] for truth in run.truth.values()) - t0) if run.truth else 0.0
    if recorded <= 0:
        raise BagError("no ground truth after the ground station's first step", bag)
    simulator = Simulator(experiment.scenario)
    # through the last recorded tick (ticks at 0, T, ..., so one period beyond the span), within the run's duration
    duration = min(experiment.duration_s or math.inf, recorded + simulator.ground_config.control_period)
    result = simulator.run_episode(duration)
    uavs = []
    for q in range(simulator.ground_config.n_uav):
        truth = run.truth.get(q + 1)
        if truth is None or len(truth) < 2:
            raise BagError(f"no ground truth of UAV {q + 1} (uav{q + 1}/ground_truth)", bag)
        slack = 1e-6  # s: stamps are float seconds (wall-clock ones resolve ~0.2 us)
        inside = (result.times >= truth[0, 0] - t0 - slack) & (result.times <= truth[-1, 0] - t0 + slack)
        times = result.times[inside]
        bag_xy = np.column_stack([np.interp(times, truth[:, 0] - t0, truth[:, k]) for k in (1, 2)])
        sim_xy = result.positions[inside, q, :2]
        reference = result.reference[inside]
        gap = np.linalg.norm(bag_xy - sim_xy, axis=1)
        # A state reports the input applied at the tick before it: compare with the simulator's of that tick.
        applied = np.array([np.interp(times, truth[:, 0] - t0, truth[:, k]) for k in (6, 7)]).T
        before = np.flatnonzero(inside) - 1
        keep = before >= 0
        inputs = np.linalg.norm(applied[keep] - result.applied_inputs[before[keep], q], axis=1)
        uavs.append(UavDifference(
            uav=q + 1, ticks=int(inside.sum()), max_m=float(gap.max()), rms_m=float(np.sqrt(np.mean(gap ** 2))),
            tracking_bag_m=float(np.linalg.norm(bag_xy - reference, axis=1).mean()),
            tracking_sim_m=float(np.linalg.norm(sim_xy - reference, axis=1).mean()),
            input_max=float(inputs.max()) if inputs.size else 0.0))
    links = []
    for direction, sim_delays in (("uplink", result.uplink_delays), ("downlink", result.downlink_delays)):
        for q, sim_link in enumerate(sim_delays):
            bag_link = run.held_delays.get((direction, q + 1), [])
            both = min(len(bag_link), len(sim_link))
            gap_s = np.abs(np.asarray(bag_link[:both]) - np.asarray(sim_link[:both]))
            links.append(LinkDifference(direction, q + 1, len(bag_link), len(sim_link),
                                        float(gap_s.max()) if both else 0.0))
    return RerunReport(bag, experiment.clock, experiment.seed, str(experiment.scenario.ground.get("compensation", "")),
                       duration, experiment.source_digest == graph_digest(), tuple(uavs), tuple(links))


def format_report(report: RerunReport) -> str:
    head = (f"rerun: {report.bag} (clock {report.clock}, seed {report.seed}, "
            f"compensation {report.compensation or '-'}, {report.duration_s:.1f} s) against the in-process simulator")
    if not report.same_code:
        head += "; note: the bag was recorded by other code (source digest differs)"
    lines = [head, "uav  ticks  max |dp| m  rms |dp| m  max |du|    tracking bag m  tracking in-process m"]
    lines += [f"{u.uav:<4} {u.ticks:<6} {u.max_m:<11.4g} {u.rms_m:<11.4g} {u.input_max:<11.4g} "
              f"{u.tracking_bag_m:<15.4f} {u.tracking_sim_m:.4f}" for u in report.uavs]
    lines += [f"{link.direction} uav{link.uav}: {link.packets_bag} packets in the bag, {link.packets_sim} "
              f"in-process, max |delay difference| {link.max_s:.4g} s" for link in report.links]
    if report.clock == "realtime":
        lines.append("a realtime run depends on the machine (start offsets, scheduling, delays on the wall clock): "
                     "the difference is what that costs; the in-process run is the deterministic one")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="rerun", description=__doc__.splitlines()[0])
    parser.add_argument("bag", help="a bag directory recorded by scripts/run_graph.sh")
    args = parser.parse_args(argv)
    try:
        print(format_report(rerun(args.bag)))
    except NetuavError as exc:
        return report_error("rerun", exc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
