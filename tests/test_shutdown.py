"""Stop cleanly, every time: the 2-UAV graph started and stopped over and over by scripts/run_graph.sh.

Knobs (``scripts/soak.sh --shutdown-cycles N`` sets them): ``NETUAV_SHUTDOWN_CYCLES``
(default 3 runs: batch, linear, then batch with the cores busy), ``NETUAV_SHUTDOWN_LOAD_EVERY``
(every k-th run with a busy process on each core; default 3; 0: never),
``NETUAV_SHUTDOWN_DURATION`` (s per run, default 5; twice that with busy cores). The runs with busy
cores are a test of their own.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml
from support.bags import bag_counts, decoded_messages
from support.domains import claim_domain
from support.processes import REPO, ros2_run_command, ros_env, run_script, wait_until

RUN_GRAPH = REPO / "scripts" / "run_graph.sh"
STEP = REPO / "netuav_sim" / "config" / "step.yaml"
CYCLES = int(os.environ.get("NETUAV_SHUTDOWN_CYCLES", "3"))
LOAD_EVERY = int(os.environ.get("NETUAV_SHUTDOWN_LOAD_EVERY", "3"))
# 5 s: in 3 s runs the relay sometimes got no packet at all to hold at the stop (2 of 2 runs of one
# suite): the vehicles ticked, but discovery between them and the relay ended late (cause not found).
DURATION_S = os.environ.get("NETUAV_SHUTDOWN_DURATION", "5")
NODES = ("recorder", "delay_relay", "vehicle_uav1", "vehicle_uav2", "ground_station")
BAD_LINE = re.compile(r"Traceback|context is invalid|\bERROR\b")


@contextmanager
def busy_cores(on: bool) -> Iterator[None]:
    """A CPU-bound process per core while the block runs (when ``on``); each ended by its PID."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 1)] \
        if on else []
    try:
        yield
    finally:
        for proc in procs:
            proc.kill()
            proc.wait(10)


def _short_episode_scenario(tmp_path: Path) -> Path:
    """step.yaml with a learner update every second, so a training thread is busy when the graph stops."""
    data = yaml.safe_load(STEP.read_text())
    data["/**/ground_station"]["ros__parameters"]["learner"]["episode_length"] = 1.0
    path = tmp_path / "step_short_episodes.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _problems(out: Path, proc: subprocess.CompletedProcess[str]) -> list[str]:
    """What went wrong in one run, as readable lines (empty: a clean stop)."""
    problems = []
    if proc.returncode != 0:
        problems.append(f"run_graph.sh exit {proc.returncode}: {proc.stderr[-1000:]}")
    if "did not stop on SIGINT" in proc.stderr:
        problems.append(f"a node had to be killed: {proc.stderr[-1000:]}")
    logs = {}
    for name in NODES:
        log = out / "logs" / f"{name}.log"
        exit_file = out / "logs" / f"{name}.exit"
        logs[name] = log.read_text() if log.exists() else ""
        code = exit_file.read_text().strip() if exit_file.exists() else "missing"
        if code != "0":
            problems.append(f"{name} exit code {code}")
        if f"[{name.split('_uav')[0]}] stopping:" not in logs[name]:
            problems.append(f"{name}: no 'stopping:' line (did not go through its stop order)")
        problems += [f"{name}: {line[:300]}" for line in logs[name].splitlines() if BAD_LINE.search(line)]
    bag = out / "bag"
    if not (bag / "metadata.yaml").is_file():
        return [*problems, "no metadata.yaml: the bag was not finished"]
    counts = bag_counts(bag)
    total = sum(counts.read.values())
    if not counts.read == counts.metadata == counts.statistics or counts.metadata_total != total:
        problems.append(f"bag counts disagree: read {counts.read}, metadata.yaml {counts.metadata} "
                        f"(total {counts.metadata_total}), summary {counts.statistics}")
    recorded = re.search(r"\[recorder\] stopping: (\d+) messages", logs["recorder"])
    if not recorded or int(recorded.group(1)) != total:
        problems.append(f"the recorder says {recorded and recorded.group(1)} messages, the bag has {total}")
    # Every packet the relay still held when it stopped is in the bag as discarded, with its reason.
    held = re.search(r"(\d+) held at shutdown, recorded as discarded", logs["delay_relay"])
    discarded = sum(1 for r in decoded_messages(bag, ["/netem/records"]) if r.reason == "shutdown" and r.dropped)
    if not held or int(held.group(1)) != discarded:
        problems.append(f"the relay held {held and held.group(1)} packets at shutdown, the bag has {discarded} "
                        "records with reason 'shutdown'")
    # The evaluation counts them apart from what the links dropped (none: no loss configured).
    from netuav_sim.bag_evaluation import load_bag_run, summarize

    delays = summarize(load_bag_run(bag))["delays"]
    if any(d["dropped"] for d in delays.values()) or sum(d["held_at_shutdown"] for d in delays.values()) != discarded:
        problems.append(f"evaluate_bag: {delays}; {discarded} records with reason 'shutdown'")
    return problems


def _stop_cycles(tmp_path: Path, loaded: bool) -> None:
    """The 2-UAV graph, started and stopped by run_graph.sh once per cycle of CYCLES that is (not) ``loaded``.

    Odd cycles use batch compensation with a learner update every second, so
    the ground station's training thread is busy when it stops; loaded ones
    (every LOAD_EVERY-th) have a busy process on each core. A run is clean
    when run_graph.sh and every node exit 0 (no SIGKILL), every node's log
    has its ``stopping:`` line and no traceback, ``context is invalid`` or
    ERROR line, the bag's counts agree (mcap's reader, its summary,
    metadata.yaml, the recorder's own count), and the relay's packets held at
    shutdown are in the bag as records with reason ``shutdown``, which the
    evaluation counts apart from link drops.
    """
    cycles = [c for c in range(1, CYCLES + 1) if (LOAD_EVERY > 0 and c % LOAD_EVERY == 0) == loaded]
    if not cycles:
        pytest.skip(f"no run {'with' if loaded else 'without'} busy cores in {CYCLES} "
                    f"(NETUAV_SHUTDOWN_LOAD_EVERY={LOAD_EVERY})")
    short = _short_episode_scenario(tmp_path)
    failures: dict[int, list[str]] = {}
    held_total = 0
    started = time.monotonic()
    for cycle in cycles:
        out = tmp_path / f"run{cycle}"
        # Busy cores slow every start and stop: twice the time, so that the relay still holds traffic at the stop.
        duration = str(2 * float(DURATION_S)) if loaded else DURATION_S
        cmd = [str(RUN_GRAPH), "--duration", duration, "--out", str(out)]
        cmd += ["--config", str(short), "--mode", "batch"] if cycle % 2 else ["--config", str(STEP)]
        with claim_domain() as domain, busy_cores(loaded):
            proc = run_script(cmd, env=ros_env(domain), timeout=120)
        problems = _problems(out, proc)
        if problems:
            failures[cycle] = problems
        held = re.search(r"(\d+) held at shutdown", (out / "logs" / "delay_relay.log").read_text())
        held_total += int(held.group(1)) if held else 0
        print(f"run {cycle}/{CYCLES}{' (loaded)' if loaded else ''}: "
              f"{'clean' if not problems else f'{len(problems)} problems'}", flush=True)
    print(f"{len(cycles) - len(failures)} of {len(cycles)} runs clean in {time.monotonic() - started:.0f} s; "
          f"{held_total} packets held by the relay at shutdown, all recorded", flush=True)
    assert not failures, "\n".join(f"run {c}: {p}" for c, ps in failures.items() for p in ps)
    # The discard check above was exercised: the relay held packets at some stop.
    assert held_total > 0


def test_graph_stops_cleanly_every_time(tmp_path):
    """The runs of the CYCLES (default 3; the soak runs more) without busy cores."""
    _stop_cycles(tmp_path, loaded=False)


def test_graph_stops_cleanly_with_the_cores_busy(tmp_path):
    """The runs of the CYCLES with a busy process on each core (every LOAD_EVERY-th; default the 3rd)."""
    _stop_cycles(tmp_path, loaded=True)


def test_idle_node_stops_at_once_on_sigint(tmp_path, ros_domain, processes):
    """A relay with no traffic (no timers either: its executor waits in rcl) stops within 2 s of SIGINT.

    The signal handler cannot run while the main thread waits in rcl; the
    wake-up pipe ends that wait.
    """
    log = tmp_path / "relay.log"
    proc = processes.start(ros2_run_command("netuav_netem", "delay_relay", ["--ros-args", "--params-file", str(STEP)]),
                           env=ros_env(ros_domain), log=log)
    assert wait_until(lambda: "relaying 2 UAV(s)" in log.read_text() or proc.poll() is not None, 60.0), \
        log.read_text()
    time.sleep(1.0)  # into its idle wait
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    assert wait_until(lambda: proc.poll() is not None, 2.0), f"still running 2 s after SIGINT:\n{log.read_text()}"
    print(f"stopped {time.monotonic() - sent:.3f} s after SIGINT")
    assert proc.returncode == 0, log.read_text()
    assert "[delay_relay] stopping: 0 released, 0 dropped, 0 held at shutdown" in log.read_text()
