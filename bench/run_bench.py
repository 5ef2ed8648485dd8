"""netuav benchmark harness: ``scripts/bench.sh [--quick] [--out DIR] [--only SECTION,...]``.

Writes ``DIR/bench.json`` (every key below, plus ``machine``), ``DIR/bench.md``
(a markdown table) and ``DIR/bench.png`` (MPC time against N and LS-SVR
update against B).  Default DIR: ``results/bench``.

Every figure is ``{"median", "p99", "min", "max", "n", "unit", ...}`` over its
samples (per step for the MPC/LS-SVR timings, per repeated run for the
others); a figure that was not measured has ``median`` and ``p99`` null and a
``reason``.

Keys
----
``mpc.solve_ms.n<N>`` (N = 1, 2, 4, 8, 16, 32, 50; Np = Nu = 20)
    wall time of ``JointMPC.solve`` per closed-loop step, warm-started, ms.
``mpc.iterations.n<N>``
    OSQP iterations per step.
``mpc.scaling_ratio.n50_over_n2``
    median(n50) / median(n2) (target <= 25).
``mpc.cvxpy_ms.n2``, ``mpc.cvxpy_iterations.n2``, ``mpc.cvxpy_ratio``
    the same 2-UAV problem through cvxpy (Problem built once with
    Parameters, OSQP, warm start) and its time over ours (target >= 20);
    ``mpc.cvxpy_rebuild_ratio``: cvxpy Problem rebuilt every step.
``lssvr.update_ms.b<B>`` (B = 500, 1000, 3000, 5000)
    ``OnlineLSSVR.partial_fit`` of one sample on a full learner (add + prune), ms;
    ``lssvr.update_pruned_ms.b<B>``: only the updates that replaced a sample.
``lssvr.predict_ms.b<B>``, ``lssvr.batch_refit_ms.b<B>``
    one-point predict; ``LSSVR.fit`` on B samples, ms.
``lssvr.grow_ms.b3000``
    ``OnlineLSSVR.partial_fit`` of one sample while filling a learner from 0 to 3000 samples, ms (null in --quick).
``lssvr.matvec_floor_ms.3001``, ``lssvr.floor_ratio.b3000``, ``lssvr.refit_over_update.b3000``
    one 3001 x 3001 float64 mat-vec; update / mat-vec (target <= 4);
    refit / update (target >= 20).
``relay.added_latency_ms.p50`` / ``.p99``
    DelayRecord actual - scheduled release at 10 UAVs x 2 directions x 10 Hz, ms.
``relay.subscriber_latency_ms.p50`` / ``.p99``
    a subscriber's receive time - scheduled release, ms.
``relay.max_passthrough_msgs_per_s``
    zero delay, no loss: highest offered rate with nothing lost (target >= 5000).
``sim.realtime_factor.n<N>`` (N = 1, 2, 4, 8, 16, 32)
    in-process simulator, step.yaml, linear compensation (target >= 50 at N = 2).
``sweep.tasks_per_s.local1`` / ``.local2``, ``sweep.overhead_fraction``
    one small grid study (12 tasks of a few seconds) through the sweep runner on a local Dask
    cluster of 1 and 2 workers: tasks per wall second; on 1 worker, (wall - task compute) / task
    compute (target <= 0.05).
``graph.deadline_miss_fraction.n<N>``, ``graph.realtime_ok.n<N>`` (N = 2, 5, 10)
    the ROS graph (run_graph.sh) for 30 s: control deadline misses and backlog.
``graph.release_lateness_ms.n<N>``
    the relay's release lateness (actual - scheduled) over every packet of that run, ms (n2 target <= 5).
``recorder.max_msgs_per_s``
    small messages into MCAP with none lost (target >= 20000).
``bridge.added_latency_ms.p50`` / ``.p99``
    Foxglove bridge: a WebSocket client's receive time - the bridge's DDS receive time, 200 msg/s, ms.
``bridge.max_msgs_per_s``
    highest offered rate with every message at one WebSocket client.
``graph.realtime_ok.n10_bridge``, ``graph.deadline_miss_fraction.n10_bridge``
    as ``.n10``, with ``--foxglove`` and a WebSocket client on the shipped layout's topics.
``graph.realtime_ok.n30`` / ``.n50``, ``graph.deadline_miss_fraction.n30`` / ``.n50``
    30 and 50 UAVs in one fleet process (``--fleet``); n30 target: holds, n50 (issue 11): < 1 %.
``ns3.sim_realtime_factor.n<N>`` (N = 2, 10), ``ns3.relay_late_fraction.n10``
    the in-process simulator and the graph with ns-3 802.11 links (ns3_step.yaml); null in --quick.
``flood.rate_msgs_per_s``, ``flood.rss_growth_mib.delay_relay`` / ``.ground_station``
    a 10 s unpaced flood of ``/uav1/state`` during a 2-UAV graph run: the rate reached and the RSS
    growth of the relay and the ground station (bench/flood_bench.py); null in --quick.
``exhaustion.flood.*``, ``exhaustion.slow_disk.*`` (root only; null in --quick)
    the tests' resource-exhaustion runs (a flood at 5000 msg/s on a filling disk; a recorder on a
    throttled disk): deadline misses, the other UAV's release lateness, RSS growth, the throttle
    (bench/exhaustion_bench.py).
``lockstep.rtf.n<N>`` (N = 2, 10, 50, 100), ``lockstep.barrier_ms.n<N>`` (N = 2, 50)
    the graph in lockstep (``run_graph.sh --lockstep --fleet``, step.yaml) for 30 simulated s:
    simulated seconds per wall second (targets: n2 >= 5, n50 >= 0.5, n100 >= 0.25) and the median
    wall time per tick of the barrier itself, ms (bench/lockstep_bench.py); null in --quick.
``estimator.step_ms.<name>`` (every installed compensation method, plugins included)
    wall time of the method per control step of step.yaml (2 UAVs): both estimates plus the
    learning after the step, median over one episode's steps (after one training episode), ms.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    __package__ = "bench"

from bench import common  # noqa: E402
from netuav_ground.estimators import BUILTIN_ESTIMATORS  # noqa: E402

SECTIONS = ("mpc", "lssvr", "estimator", "relay", "sim", "sweep", "graph", "recorder", "bridge", "ns3", "flood",
            "exhaustion", "lockstep")

# key -> (comparison, threshold, description); checked against the median.
TARGETS: dict[str, tuple[str, float, str]] = {
    "mpc.solve_ms.n2": ("<=", 0.5, "<= 0.5 ms"),
    "lockstep.rtf.n2": (">=", 5.0, ">= 5x"),
    "lockstep.rtf.n50": (">=", 0.5, ">= 0.5x"),
    "lockstep.rtf.n100": (">=", 0.25, ">= 0.25x"),
    "mpc.scaling_ratio.n50_over_n2": ("<=", 25.0, "<= 25x n2"),
    "mpc.cvxpy_ratio": (">=", 20.0, ">= 20"),
    "lssvr.floor_ratio.b3000": ("<=", 4.0, "<= 4"),
    "lssvr.refit_over_update.b3000": (">=", 20.0, ">= 20"),
    "lssvr.predict_ms.b3000": ("<=", 0.5, "<= 0.5 ms"),
    "relay.added_latency_ms.p50": ("<=", 0.5, "<= 0.5 ms"),
    "relay.added_latency_ms.p99": ("<=", 2.0, "<= 2 ms"),
    "relay.max_passthrough_msgs_per_s": (">=", 5000.0, ">= 5000"),
    "sim.realtime_factor.n2": (">=", 50.0, ">= 50"),
    "sweep.overhead_fraction": ("<=", 0.05, "<= 0.05"),
    "graph.release_lateness_ms.n2": ("<=", 5.0, "<= 5 ms"),
    "graph.realtime_ok.n10": (">=", 1.0, "1 (holds)"),
    "graph.realtime_ok.n10_bridge": (">=", 1.0, "1 (holds)"),
    "graph.realtime_ok.n30": (">=", 1.0, "1 (holds)"),
    "graph.realtime_ok.n50": (">=", 1.0, "1 (holds)"),
    "recorder.max_msgs_per_s": (">=", 20000.0, ">= 20000"),
    "exhaustion.flood.rate_msgs_per_s": (">=", 4750.0, ">= 4750"),
    "exhaustion.flood.deadline_miss_fraction": ("<=", 0.01, "<= 0.01"),
    "exhaustion.flood.uav2_release_lateness_ms.p50": ("<=", 5.0, "<= 5 ms"),
    "exhaustion.flood.uav2_release_lateness_ms.p99": ("<=", 50.0, "<= 50 ms"),
    "exhaustion.flood.rss_growth_mib.delay_relay": ("<=", 16.0, "<= 16 MiB"),
    "exhaustion.flood.rss_growth_mib.ground_station": ("<=", 16.0, "<= 16 MiB"),
    "exhaustion.slow_disk.write_bytes_per_s": ("<=", 1.5 * 100 * 1024, "<= 150 KiB/s"),
    "exhaustion.slow_disk.recorder_rss_growth_mib": ("<=", 8.0, "<= 8 MiB"),
    "exhaustion.slow_disk.deadline_miss_fraction": ("<=", 0.02, "<= 0.02"),
}

# Keys every run produces (the test checks them).
EXPECTED_KEYS = (
    [f"mpc.solve_ms.n{n}" for n in (1, 2, 4, 8, 16, 32, 50)]
    + [f"mpc.iterations.n{n}" for n in (1, 2, 4, 8, 16, 32, 50)]
    + ["mpc.cvxpy_ratio"]
    + [f"lssvr.{k}.b{b}" for k in ("update_ms", "predict_ms", "batch_refit_ms") for b in (500, 1000, 3000, 5000)]
    + ["lssvr.floor_ratio.b3000", "lssvr.grow_ms.b3000",
       "relay.added_latency_ms.p50", "relay.added_latency_ms.p99",
       "relay.subscriber_latency_ms.p50", "relay.subscriber_latency_ms.p99",
       "relay.max_passthrough_msgs_per_s"]
    + [f"sim.realtime_factor.n{n}" for n in (1, 2, 4, 8, 16, 32)]
    + ["sweep.tasks_per_s.local1", "sweep.tasks_per_s.local2", "sweep.overhead_fraction"]
    + [f"graph.{k}.n{n}" for k in ("realtime_ok", "deadline_miss_fraction", "release_lateness_ms") for n in (2, 5, 10)]
    + ["graph.realtime_ok.n10_bridge", "graph.deadline_miss_fraction.n10_bridge"]
    + ["recorder.max_msgs_per_s"]
    + ["bridge.added_latency_ms.p50", "bridge.added_latency_ms.p99", "bridge.max_msgs_per_s"]
    + ["ns3.sim_realtime_factor.n2", "ns3.sim_realtime_factor.n10", "ns3.relay_late_fraction.n10"]
    + ["flood.rate_msgs_per_s", "flood.rss_growth_mib.delay_relay", "flood.rss_growth_mib.ground_station"]
    + [f"lockstep.rtf.n{n}" for n in (2, 10, 50, 100)] + ["lockstep.barrier_ms.n2", "lockstep.barrier_ms.n50"]
    + [f"estimator.step_ms.{name}" for name in BUILTIN_ESTIMATORS]
    + [f"exhaustion.flood.{k}" for k in ("rate_msgs_per_s", "deadline_miss_fraction",
                                         "uav2_release_lateness_ms.p50", "uav2_release_lateness_ms.p99",
                                         "rss_growth_mib.delay_relay", "rss_growth_mib.ground_station")]
    + [f"exhaustion.slow_disk.{k}" for k in ("write_bytes_per_s", "recorder_rss_growth_mib", "deadline_miss_fraction")]
)


def run_section(name: str, quick: bool, work: Path) -> dict[str, Any]:
    if name == "mpc":
        from bench import mpc_bench
        return mpc_bench.run(quick)
    if name == "lssvr":
        from bench import lssvr_bench
        return lssvr_bench.run(quick)
    if name == "estimator":
        from bench import estimator_bench
        return estimator_bench.run(quick)
    if name == "relay":
        from bench import relay_bench
        return relay_bench.run(quick, work / "relay")
    if name == "sim":
        from bench import sim_bench
        return sim_bench.run(quick)
    if name == "sweep":
        from bench import sweep_bench
        return sweep_bench.run(quick)
    if name == "graph":
        from bench import graph_bench
        return graph_bench.run(quick, work / "graph")
    if name == "recorder":
        from bench import recorder_bench
        return recorder_bench.run(quick, work / "recorder")
    if name == "bridge":
        from bench import bridge_bench
        return bridge_bench.run(quick, work / "bridge")
    if name == "ns3":
        from bench import ns3_bench
        return ns3_bench.run(quick, work / "ns3")
    if name == "lockstep":
        from bench import lockstep_bench
        return lockstep_bench.run(quick, work / "lockstep")
    if name == "flood":
        from bench import flood_bench
        return flood_bench.run(quick, work / "flood")
    if name == "exhaustion":
        from bench import exhaustion_bench
        return exhaustion_bench.run(quick, work / "exhaustion")
    raise ValueError(name)


def verdict(key: str, fig: dict[str, Any]) -> str:
    if key not in TARGETS:
        return ""
    op, thr, _ = TARGETS[key]
    v = fig.get("median")
    if v is None:
        return "n/a"
    return "met" if (v <= thr if op == "<=" else v >= thr) else "MISSED"


def _fmt(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        a = abs(v)
        return f"{v:.0f}" if a >= 1000 else f"{v:.3g}" if a >= 0.01 or a == 0 else f"{v:.2e}"
    return str(v)


def markdown(results: dict[str, Any], machine: dict[str, Any], quick: bool, wall_s: float) -> str:
    lines = [f"# netuav benchmark{' (--quick)' if quick else ''}", "",
             f"Run {machine.get('date', 'unknown')} at commit {machine.get('commit', 'unknown')}. "
             f"Machine: {machine['cpu_model']}, {machine['cores_usable']} cores usable "
             f"(load average at start {', '.join(f'{x:.2f}' for x in machine['load_average_at_start'])}), "
             f"Python {machine['python']}, numpy {machine['numpy']} (BLAS: {machine['blas']}), "
             f"osqp {machine['osqp']}, scipy {machine['scipy']}, cvxpy {machine.get('cvxpy')}, "
             f"{machine['rmw']}. Wall time {wall_s:.0f} s.", "",
             "| key | median | p99 | n | unit | target | |", "|---|---|---|---|---|---|---|"]
    for key, fig in results.items():
        target = TARGETS.get(key, ("", 0, ""))[2]
        note = fig.get("reason", "")
        lines.append(f"| `{key}` | {_fmt(fig.get('median'))} | {_fmt(fig.get('p99'))} | {fig.get('n', 0)} | "
                     f"{fig.get('unit', '')} | {target} | {verdict(key, fig)}{' ' + note if note else ''} |")
    lines.append("")
    return "\n".join(lines)


def plot(results: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    ns = [n for n in (1, 2, 4, 8, 16, 32, 50) if results.get(f"mpc.solve_ms.n{n}", {}).get("median") is not None]
    if ns:
        med = [results[f"mpc.solve_ms.n{n}"]["median"] for n in ns]
        p99 = [results[f"mpc.solve_ms.n{n}"]["p99"] for n in ns]
        a1.loglog(ns, med, "o-", label="median")
        a1.loglog(ns, p99, "s--", label="p99")
        a1.set_xlabel("UAVs N")
        a1.set_ylabel("JointMPC.solve, ms")
        a1.set_title("MPC step (Np = 20, warm-started)")
        a1.grid(True, which="both", alpha=0.3)
        a1.legend()
    bs = [b for b in (500, 1000, 3000, 5000) if results.get(f"lssvr.update_ms.b{b}", {}).get("median") is not None]
    if bs:
        for key, label in (("update_ms", "online update (add + prune)"), ("batch_refit_ms", "batch refit"),
                           ("predict_ms", "predict (1 point)")):
            vals = [results.get(f"lssvr.{key}.b{b}", {}).get("median") for b in bs]
            a2.loglog(bs, vals, "o-", label=label)
        a2.set_xlabel("budget B (samples)")
        a2.set_ylabel("ms (median)")
        a2.set_title("LS-SVR")
        a2.grid(True, which="both", alpha=0.3)
        a2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny repeat counts, short runs, graph skipped (< 1 min)")
    ap.add_argument("--out", default=str(common.REPO / "results" / "bench"))
    ap.add_argument("--only", default="", help="comma-separated sections: " + ", ".join(SECTIONS))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sections = [s for s in args.only.split(",") if s] or list(SECTIONS)
    t0 = time.monotonic()
    machine = common.machine_info()
    results: dict[str, Any] = {}
    work = Path(tempfile.mkdtemp(prefix="netuav-bench-"))
    timings = {}
    for name in sections:
        ts = time.monotonic()
        print(f"[bench] {name} ...", file=sys.stderr, flush=True)
        try:
            results.update(run_section(name, args.quick, work))
        except Exception as exc:  # noqa: BLE001 - one failed section must not lose the others
            traceback.print_exc()
            for key in EXPECTED_KEYS:
                if key.startswith(name + ".") and key not in results:
                    results[key] = common.null_figure(f"{name} section failed: {exc!r}"[:300])
        timings[name] = time.monotonic() - ts
        print(f"[bench] {name}: {timings[name]:.1f} s", file=sys.stderr, flush=True)
    for key in EXPECTED_KEYS:
        if key.split(".")[0] in sections and key not in results:
            results[key] = common.null_figure("not produced by its section")
    for key, fig in results.items():
        if key in TARGETS:
            fig["target"] = TARGETS[key][2]
            fig["verdict"] = verdict(key, fig)
    wall = time.monotonic() - t0
    machine["load_average_at_end"] = list(__import__("os").getloadavg())
    doc = {"quick": args.quick, "wall_time_s": wall, "section_time_s": timings, "machine": machine,
           "work_dir": str(work), "results": results}
    (out / "bench.json").write_text(json.dumps(doc, indent=1, default=float) + "\n")
    (out / "bench.md").write_text(markdown(results, machine, args.quick, wall))
    try:
        plot(results, out / "bench.png")
    except Exception:  # noqa: BLE001 - the numbers matter more than the picture
        traceback.print_exc()
    print((out / "bench.md").read_text())
    print(f"[bench] wrote {out}/bench.json, bench.md, bench.png in {wall:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
