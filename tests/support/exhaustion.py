"""One 2-UAV graph run whose disk fills up while one UAV's topic is flooded, and what to judge it by.

Shared by the behavioural tests (tests/test_exhaustion_graph.py: the graph survives, drops are
counted, the other UAV loses nothing) and by the bench, which owns the thresholds on the same run's
timing and memory (bench/exhaustion_bench.py: deadline misses, release lateness, RSS growth).

The run, made the way a user would meet it:

* its ``--out`` is a 256 KiB tmpfs (root only), which the bag fills after a few seconds;
* a separate process (``support/flood.py``) publishes ``UavState`` for UAV 1 on ``/uav1/state``
  at ``FLOOD_RATE`` msg/s for ``FLOOD_S`` seconds while the graph runs, from ``SETTLE_S`` after its
  DDS discovery is done (unpaced it takes a core of the two for itself: ``bench/flood_bench.py``);
* a second recorder on the ordinary disk records ``/netem/records``, ``/ground/diagnostics`` and
  ``/diagnostics`` to judge the run by;
* resident memory (VmRSS) of the relay and the ground station is sampled every ``SAMPLE_S``.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from netuav_testing.tmpfs import small_tmpfs
from support.bags import decoded_messages
from support.domains import claim_domain
from support.processes import REPO, ProcessGroup, ros2_run_command, ros_env, wait_until
from support.procstat import RssSampler

FLOOD = REPO / "tests" / "support" / "flood.py"
STEP = REPO / "netuav_sim" / "config" / "step.yaml"
TMPFS_SIZE = "256k"
DURATION_S = 34.0
FLOOD_S = 10.0
FLOOD_START_S = 4.0  # after the ground station's first plan; the flooder then joins and settles
#: The flooder waits this long after its reader matched before it floods (support/flood.py ``--settle``).
SETTLE_S = 2.0
SAMPLE_S = 0.5
CONTROL_PERIOD_S = 0.1
RSS_NODES = ("delay_relay", "ground_station")
FLOOD_RATE = 5000.0


@dataclass
class ExhaustionRun:
    out: Path
    judge_bag: Path
    returncode: int
    stdout: str
    stderr: str
    flood_line: str
    flood_window_ns: tuple[int, int]
    join_window_ns: tuple[int, int]  # the flooder's process start and DDS discovery, before it floods
    rss: RssSampler
    flood_window_mono: tuple[float, float]

    @property
    def flood_rate(self) -> float:
        """The rate the flooder reached (msg/s; 0 if it said none)."""
        return float(self.flood_line.split("(")[1].split()[0]) if "(" in self.flood_line else 0.0


@contextmanager
def exhaustion_run(tmp: Path) -> Iterator[ExhaustionRun]:
    """Run the graph on a small tmpfs with a flood of ``/uav1/state`` (needs root); yield what it left."""
    with small_tmpfs(tmp / "small_disk", TMPFS_SIZE) as disk, claim_domain() as domain, ProcessGroup() as group:
        env = ros_env(domain)
        out = disk / "run"
        judge_bag = tmp / "judge_bag"
        judge = group.start(ros2_run_command("netuav_bag", "recorder", [
            "--ros-args", "-p", f"output:={judge_bag}",
            "-p", "topics:=['/netem/records', '/ground/diagnostics', '/diagnostics']"]),
            env=env, log=tmp / "judge_recorder.log")
        assert wait_until(lambda: "recorder ready" in (tmp / "judge_recorder.log").read_text(), 60.0)
        graph = subprocess.Popen([str(REPO / "scripts" / "run_graph.sh"), "--config", str(STEP), "--mode", "linear",
                                  "--duration", str(DURATION_S), "--out", str(out)], env=env,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
        sampler = RssSampler(graph.pid, list(RSS_NODES), SAMPLE_S).__enter__()
        try:
            ground_log = out / "logs" / "ground_station.log"
            started = wait_until(lambda: graph.poll() is not None or (
                ground_log.is_file() and "ground station:" in ground_log.read_text(errors="replace")), 90.0)
            assert started and graph.poll() is None, "the graph did not start"
            time.sleep(FLOOD_START_S)
            flood_log = tmp / "flood.log"
            join_ns, t0 = time.time_ns(), time.monotonic()
            flood = group.start([sys.executable, str(FLOOD), "/uav1/state", "netuav_msgs/msg/UavState",
                                 '{"uav_id": 1, "header.stamp": "$now", "position.z": 1.0}', str(FLOOD_S),
                                 f"--rate={FLOOD_RATE:g}", f"--settle={SETTLE_S:g}"], env=env, log=flood_log)
            flood.wait(FLOOD_S + 60.0)
            t1_ns, t1 = time.time_ns(), time.monotonic()
            stdout, stderr = graph.communicate(timeout=DURATION_S + 120.0)
        except BaseException:
            if graph.poll() is None:
                os.killpg(graph.pid, signal.SIGINT)
                graph.communicate(timeout=60)
            raise
        finally:
            sampler.__exit__()
        judge.send_signal(signal.SIGINT)
        assert judge.wait(30) == 0
        flood_text = flood_log.read_text()
        flood_line = next((line for line in flood_text.splitlines() if " msg/s" in line), "")
        started_at = re.search(r"flood: started on \S+ at (\d+)", flood_text)
        assert started_at, f"the flooder never said when it started:\n{flood_text[-2000:]}"
        t0_ns = int(started_at.group(1))  # same host clock
        yield ExhaustionRun(out, judge_bag, graph.returncode, stdout, stderr, flood_line, (t0_ns, t1_ns),
                            (join_ns, t0_ns), sampler, (t0, t1))


def control_steps(bag: Path, window_ns: tuple[int, int]) -> list[int]:
    """The ground station's control step stamps (ns, its /ground/diagnostics) within ``window_ns``."""
    stamps = sorted(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                    for m in decoded_messages(bag, ["/ground/diagnostics"]))
    return [t for t in stamps if window_ns[0] <= t <= window_ns[1]]


def deadline_misses(steps_ns: Sequence[int], period_s: float = CONTROL_PERIOD_S) -> int:
    """Gaps between consecutive control steps longer than 1.5 periods."""
    return int(np.sum(np.diff(np.asarray(steps_ns)) * 1e-9 > 1.5 * period_s))


def uav2_lateness(judge_bag: Path, window: tuple[int, int]) -> tuple[list[float], int, int, int]:
    """UAV 2's release lateness (s) of packets sent in ``window``; its dropped and total packets; UAV 1's admitted."""
    f0, f1 = window
    late, dropped, n, admitted = [], 0, 0, 0
    for rec in decoded_messages(judge_bag, ["/netem/records"]):
        sent = rec.sent.sec * 1_000_000_000 + rec.sent.nanosec
        if rec.uav_id == 1 and rec.direction == 1 and f0 <= sent <= f1:
            admitted += 1
        if rec.uav_id != 2 or not f0 <= sent <= f1:
            continue
        n += 1
        if rec.dropped:
            dropped += 1
            continue
        actual = rec.actual_release.sec * 1_000_000_000 + rec.actual_release.nanosec
        scheduled = rec.scheduled_release.sec * 1_000_000_000 + rec.scheduled_release.nanosec
        late.append((actual - scheduled) * 1e-9)
    return late, dropped, n, admitted
