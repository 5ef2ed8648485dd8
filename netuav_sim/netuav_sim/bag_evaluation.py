"""Metrics and plots of a recorded graph run (a rosbag2 MCAP bag).

Reads, with :class:`netuav_bag.rosbag2.Rosbag2McapReader`:

* ``/uav<i>/ground_truth`` (UavState): true positions, applied inputs,
  failsafe flags;
* ``/ground/uav<i>/control`` (ControlSequence): the reference r(k+1) each
  plan was computed for (held until the next plan);
* ``/netem/records`` (DelayRecord): the realized delays per direction;
* ``/ground/diagnostics`` (GroundDiagnostics): MPC solve time, learner size, and
  the age of the observation each step used (the delay as the estimator saw
  it, which keep-newest makes smaller than the per-packet delay).

The configured delay distributions come from the scenario file that
``scripts/run_graph.sh`` copies next to the bag (``../scenario.yaml``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from netuav_bag.rosbag2 import Rosbag2McapReader
from netuav_common.errors import BagError, NetuavError
from netuav_common.errors import report as report_error
from netuav_common.stamps import stamp_seconds as _t
from netuav_netem.link import REASON_SHUTDOWN

from .scenario import Scenario

__all__ = ["BagRun", "load_bag_run", "failsafe_intervals", "summarize", "format_table", "main"]

DIRECTION_NAMES = {0: "uplink", 1: "downlink"}


@dataclass
class BagRun:
    """Time series extracted from one bag."""

    # uav -> (K, 8): t, x, y, z, failsafe, index, applied input x, y
    truth: dict[int, np.ndarray] = field(default_factory=dict)
    reference: dict[int, np.ndarray] = field(default_factory=dict)  # uav -> (M, 3): t, rx, ry
    delays: dict[str, list[tuple[int, float, float, float]]] = field(default_factory=dict)
    # direction -> (uav, sampled, realized = actual - sent, release error = actual - scheduled)
    dropped: dict[str, int] = field(default_factory=dict)  # "direction" and "direction.reason" -> count
    # (direction, uav) -> sampled delays of the packets the relay held (released, or discarded at its
    # stop), in send order: what the in-process simulator's delay lists hold
    held_delays: dict[tuple[str, int], list[float]] = field(default_factory=dict)
    diagnostics: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # t, solve ms, samples
    observation_ages: np.ndarray = field(default_factory=lambda: np.zeros(0))  # s, every step and active UAV
    topic_counts: dict[str, int] = field(default_factory=dict)


def _expected_type(topic: str) -> str:
    """The message type the evaluation reads ``topic`` as."""
    if topic.endswith("/ground_truth"):
        return "netuav_msgs/msg/UavState"
    if topic == "/netem/records":
        return "netuav_msgs/msg/DelayRecord"
    if topic == "/ground/diagnostics":
        return "netuav_msgs/msg/GroundDiagnostics"
    return "netuav_msgs/msg/ControlSequence"


def load_bag_run(bag: str | Path) -> BagRun:
    """Decode the topics the evaluation needs from ``bag``."""
    reader = Rosbag2McapReader(Path(bag))
    run = BagRun(topic_counts={name: info.count for name, info in reader.topics().items()})
    truth: dict[int, list] = defaultdict(list)
    reference: dict[int, list] = defaultdict(list)
    delays: dict[str, list] = defaultdict(list)
    held: dict[tuple[str, int], list[tuple[int, float]]] = defaultdict(list)
    dropped: dict[str, int] = defaultdict(int)
    diagnostics = []
    ages: list[float] = []
    wanted = [t for t in run.topic_counts if t.endswith("/ground_truth") or t == "/netem/records"
              or t == "/ground/diagnostics" or (t.startswith("/ground/uav") and t.endswith("/control"))]
    for topic in wanted:  # a topic of another type would be read field by field as if it were ours
        expected, found = _expected_type(topic), reader.topics()[topic].type
        if found != expected:
            raise BagError(f"topic {topic} has type {found}; expected {expected}", Path(bag), "metadata.yaml topics")
    for topic, msg, _log_ns in reader.decoded(wanted):
        if topic.endswith("/ground_truth"):
            truth[msg.uav_id].append((_t(msg.header.stamp), msg.position.x, msg.position.y, msg.position.z,
                                      float(msg.failsafe), float(msg.buffer_index), *msg.applied_input[:2]))
        elif topic == "/netem/records":
            direction = DIRECTION_NAMES.get(msg.direction, str(msg.direction))
            if not msg.dropped or msg.reason == REASON_SHUTDOWN:
                held[(direction, msg.uav_id)].append((msg.seq, msg.sampled_delay))
            if msg.dropped:
                if msg.reason != REASON_SHUTDOWN:  # held by the relay when it stopped: not the link's doing
                    dropped[direction] += 1
                dropped[f"{direction}.{msg.reason or 'unknown'}"] += 1
            else:
                delays[direction].append((msg.uav_id, msg.sampled_delay, _t(msg.actual_release) - _t(msg.sent),
                                          _t(msg.actual_release) - _t(msg.scheduled_release)))
        elif topic == "/ground/diagnostics":
            diagnostics.append((_t(msg.header.stamp), msg.solve_time_ms, msg.learner_samples))
            ages.extend(a for a, active in zip(msg.observation_age, msg.active) if active)
        elif len(msg.reference_x):
            reference[msg.uav_id].append((_t(msg.header.stamp), msg.reference_x[0], msg.reference_y[0]))
    run.truth = {u: np.array(v) for u, v in truth.items()}
    run.reference = {u: np.array(v) for u, v in reference.items()}
    run.delays = dict(delays)
    run.held_delays = {key: [d for _seq, d in sorted(v)] for key, v in held.items()}
    run.dropped = dict(dropped)
    run.diagnostics = np.array(diagnostics) if diagnostics else np.zeros((0, 3))
    run.observation_ages = np.array(ages, dtype=float)
    return run


def tracking_error(truth: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """x-y distance to the reference held at each truth sample (from the first plan on)."""
    idx = np.searchsorted(reference[:, 0], truth[:, 0], side="right") - 1
    valid = idx >= 0
    ref = reference[idx[valid], 1:]
    return np.linalg.norm(truth[valid, 1:3] - ref, axis=1)


def failsafe_intervals(truth: np.ndarray) -> list[list[float]]:
    """[start, end] (s since the first sample) of every run of failsafe ticks."""
    if not len(truth):
        return []
    t = truth[:, 0] - truth[0, 0]
    flag = truth[:, 4] > 0.5
    edges = np.flatnonzero(np.diff(np.concatenate([[False], flag, [False]]).astype(int)))
    return [[round(float(t[a]), 3), round(float(t[b - 1]), 3)] for a, b in zip(edges[::2], edges[1::2])]


def summarize(run: BagRun, scenario: Scenario | None = None) -> dict[str, Any]:
    """The evaluation's numbers as a JSON-able dict."""
    out: dict[str, Any] = {"uavs": {}, "delays": {}, "mpc": {}, "topics": run.topic_counts}
    for uav in sorted(run.truth):
        truth = run.truth[uav]
        entry: dict[str, Any] = {"samples": int(len(truth)), "failsafe_ticks": int(truth[:, 4].sum()),
                                 "failsafe_intervals_s": failsafe_intervals(truth)}
        if uav in run.reference and len(truth):
            err = tracking_error(truth, run.reference[uav])
            final_ref = run.reference[uav][-1, 1:]
            entry.update(tracking_error_m=float(err.mean()) if err.size else math.nan,
                         final_distance_m=float(np.linalg.norm(truth[-1, 1:3] - final_ref)))
        out["uavs"][uav] = entry
    relay = None
    if scenario is not None:
        from netuav_netem.relay_config import relay_config_from_parameters

        relay = relay_config_from_parameters(scenario.node_parameters("relay"), scenario.base_dir)
    for direction in ("uplink", "downlink"):
        rows = np.array(run.delays.get(direction, []), dtype=float).reshape(-1, 4)
        entry = {"packets": int(len(rows)), "dropped": int(run.dropped.get(direction, 0)),
                 "dropped_by_reason": {k.split(".", 1)[1]: v for k, v in run.dropped.items()
                                       if k.startswith(direction + ".") and not k.endswith("." + REASON_SHUTDOWN)},
                 "held_at_shutdown": int(run.dropped.get(f"{direction}.{REASON_SHUTDOWN}", 0))}
        if len(rows):
            entry.update(realized_mean_s=float(rows[:, 2].mean()), realized_std_s=float(rows[:, 2].std()),
                         release_error_ms_p50=float(np.median(rows[:, 3]) * 1e3),
                         release_error_ms_p99=float(np.percentile(rows[:, 3], 99) * 1e3))
        if relay is not None and not relay.uses_ns3(1, direction):  # ns-3 links have no configured mean
            model = relay.link(1, direction).delay
            entry.update(configured_mean_s=float(model.mean_at(0.0)), configured_std_s=float(model.std_at(0.0)))
        out["delays"][direction] = entry
    if run.observation_ages.size:
        out["delays"]["downlink"].update(observation_age_mean_s=float(run.observation_ages.mean()),
                                         observation_age_std_s=float(run.observation_ages.std()))
    if len(run.diagnostics):
        solve = run.diagnostics[:, 1]
        out["mpc"] = {"steps": int(len(solve)), "solve_ms_median": float(np.median(solve)),
                      "solve_ms_p99": float(np.percentile(solve, 99)),
                      "learner_samples_final": int(run.diagnostics[-1, 2])}
    return out


def format_table(summary: dict[str, Any]) -> str:
    """A short plain-text results table."""
    lines = ["UAV  tracking error [m]  final distance [m]  failsafe ticks  failsafe intervals [s]"]
    for uav, e in summary["uavs"].items():
        spans = ", ".join(f"{a:.1f}-{b:.1f}" for a, b in e.get("failsafe_intervals_s", [])) or "-"
        lines.append(f"{uav:>3}  {e.get('tracking_error_m', math.nan):>18.3f}  "
                     f"{e.get('final_distance_m', math.nan):>17.3f}  {e['failsafe_ticks']:>14d}  {spans}")
    lines.append("")
    lines.append("link      packets  dropped  realized mean/std [s]  configured mean/std [s]")
    for direction, e in summary["delays"].items():
        lines.append(f"{direction:<8}  {e['packets']:>7d}  {e['dropped']:>7d}  "
                     f"{e.get('realized_mean_s', math.nan):>10.3f} / {e.get('realized_std_s', math.nan):.3f}  "
                     f"{e.get('configured_mean_s', math.nan):>12.3f} / {e.get('configured_std_s', math.nan):.3f}")
    down = summary["delays"].get("downlink", {})
    if "observation_age_mean_s" in down:
        lines.append(f"observation age at use (downlink, as the estimator saw it): mean "
                     f"{down['observation_age_mean_s']:.3f} s, std {down['observation_age_std_s']:.3f} s")
    if summary["mpc"]:
        m = summary["mpc"]
        lines.append("")
        lines.append(f"MPC: {m['steps']} steps, solve time median {m['solve_ms_median']:.2f} ms, "
                     f"p99 {m['solve_ms_p99']:.2f} ms; learner samples at the end: {m['learner_samples_final']}")
    return "\n".join(lines)


def plot(run: BagRun, path: Path) -> None:
    """Trajectories against the reference, and tracking error over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_xy, ax_err) = plt.subplots(1, 2, figsize=(11, 4.5))
    for uav, truth in sorted(run.truth.items()):
        ax_xy.plot(truth[:, 1], truth[:, 2], label=f"UAV {uav}")
        if uav in run.reference:
            err = tracking_error(truth, run.reference[uav])
            ax_err.plot(truth[-len(err):, 0] - truth[0, 0], err, label=f"UAV {uav}")
    for _uav, ref in sorted(run.reference.items())[:1]:
        ax_xy.plot(ref[:, 1], ref[:, 2], "k*", markersize=10, label="reference")
    ax_xy.set(xlabel="x [m]", ylabel="y [m]", title="trajectories (world frame)")
    ax_xy.axis("equal")
    ax_xy.legend()
    ax_err.set(xlabel="time [s]", ylabel="distance to reference [m]", title="tracking error")
    ax_err.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Console script ``evaluate_bag BAG [--out DIR] [--config SCENARIO] [--table DIR]``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("bag", type=Path)
    parser.add_argument("--out", type=Path, default=None, help="directory for summary.json and plots "
                        "(default: the bag's parent)")
    parser.add_argument("--config", type=Path, default=None, help="scenario file (default: ../scenario.yaml)")
    parser.add_argument("--table", type=Path, default=None, metavar="DIR",
                        help="only write the bag as tables: one CSV per message type in DIR (netuav_sim.bag_tables)")
    args = parser.parse_args(argv)
    try:
        return _evaluate(args)
    except NetuavError as exc:  # a bag, metadata.yaml or scenario netuav refuses: one line
        return report_error("evaluate_bag", exc)


def _evaluate(args: argparse.Namespace) -> int:
    if not (args.bag / "metadata.yaml").is_file():
        raise BagError("not a bag directory (no metadata.yaml)", args.bag)
    if args.table is not None:
        from .bag_tables import write_tables

        for type_name, (path, rows) in write_tables(args.bag, args.table).items():
            print(f"{type_name}: {rows} rows -> {path}")
        return 0
    out = args.out or args.bag.parent
    out.mkdir(parents=True, exist_ok=True)
    config = args.config or args.bag.parent / "scenario.yaml"
    scenario = Scenario.from_file(config) if config.is_file() else None
    run = load_bag_run(args.bag)
    summary = summarize(run, scenario)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    plot(run, out / "trajectories.png")
    print(format_table(summary))
    print(f"\nwrote {out / 'summary.json'} and {out / 'trajectories.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
