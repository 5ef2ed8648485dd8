"""Resources running out during a real run: the disk fills up and one UAV's topic is flooded.

One 2-UAV graph run serves every test here (``scripts/run_graph.sh``, linear
compensation), made the way a user would meet it:

* its ``--out`` is a 256 KiB tmpfs the test mounts (root only), which the
  bag fills after a few seconds;
* a separate process (``support/flood.py``) publishes ``UavState`` for
  UAV 1 on ``/uav1/state`` at ``FLOOD_RATE`` msg/s for ``FLOOD_S`` seconds
  while the graph runs, from ``SETTLE_S`` after its DDS discovery is done
  (the rate it reached is printed; unpaced it reaches about 24,000 msg/s
  here, and then takes a core of the two for itself: the bench measures
  that case, ``bench/flood_bench.py``);
* a second recorder on the ordinary disk records ``/netem/records``,
  ``/ground/diagnostics`` and ``/diagnostics`` to judge the run by;
* resident memory (VmRSS) of the relay and the ground station is sampled
  from ``/proc`` every ``SAMPLE_S``.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from support.bags import decoded_messages
from support.domains import claim_domain
from support.processes import REPO, ProcessGroup, ros2_run_command, ros_env, wait_until
from support.procstat import RssSampler

from netuav_common.tmpfs import small_tmpfs

# exclusive and quiet (support/cpu_share.py): a flood; checks control deadlines and release lateness
pytestmark = [pytest.mark.needs_root, pytest.mark.exclusive, pytest.mark.quiet]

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
#: Bounds on resident memory growth from before the flood to its end (RSS, MiB).
RSS_GROWTH_MIB = {"delay_relay": 16.0, "ground_station": 16.0}
FLOOD_RATE = 5000.0


@dataclass
class Run:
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


def _level(level) -> int:
    return level if isinstance(level, int) else level[0]


@pytest.fixture(scope="module")
def exhausted(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("exhaustion")
    with small_tmpfs(tmp / "small_disk", TMPFS_SIZE) as disk, claim_domain() as domain, ProcessGroup() as group:
        env = ros_env(domain)
        out = disk / "run"
        judge_bag = tmp / "judge_bag"
        judge = group.start(ros2_run_command("netuav_bag", "recorder", [
            "--ros-args", "-p", f"output:={judge_bag}",
            "-p", "topics:=['/netem/records', '/ground/diagnostics', '/diagnostics']"]),
            env=env, log=tmp / "judge_recorder.log")
        assert wait_until(lambda: "recorder ready" in (tmp / "judge_recorder.log").read_text(), 30.0)
        graph = subprocess.Popen([str(REPO / "scripts" / "run_graph.sh"), "--config", str(STEP), "--mode", "linear",
                                  "--duration", str(DURATION_S), "--out", str(out)], env=env,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
        sampler = RssSampler(graph.pid, list(RSS_GROWTH_MIB), SAMPLE_S).__enter__()
        try:
            ground_log = out / "logs" / "ground_station.log"
            started = wait_until(lambda: graph.poll() is not None or (
                ground_log.is_file() and "ground station:" in ground_log.read_text(errors="replace")), 60.0)
            assert started and graph.poll() is None, "the graph did not start"
            time.sleep(FLOOD_START_S)
            flood_log = tmp / "flood.log"
            join_ns, t0 = time.time_ns(), time.monotonic()
            flood = group.start([sys.executable, str(FLOOD), "/uav1/state", "netuav_msgs/msg/UavState",
                                 '{"uav_id": 1, "header.stamp": "$now", "position.z": 1.0}', str(FLOOD_S),
                                 f"--rate={FLOOD_RATE:g}", f"--settle={SETTLE_S:g}"], env=env, log=flood_log)
            flood.wait(FLOOD_S + 30.0)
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
        run = Run(out, judge_bag, graph.returncode, stdout, stderr, flood_line, (t0_ns, t1_ns), (join_ns, t0_ns),
                  sampler, (t0, t1))
        print(f"\nexhaustion run: {flood_line}")
        yield run


def test_disk_full_keeps_the_graph_running_and_the_bag(exhausted: Run):
    """The recorder fails once, reports it, keeps running; every node exits 0; the bag opens with what it kept."""
    from netuav_bag.rosbag2 import Rosbag2McapReader, incomplete_reason

    run = exhausted
    logs = run.out / "logs"
    assert run.returncode == 0, run.stderr[-3000:]
    assert "bag incomplete" in run.stderr and "write failed" in run.stderr, run.stderr[-2000:]
    assert "exited early" not in run.stderr
    # Each node's exit code: its <node>.exit, or the launcher's warning when the full disk took that too.
    exits = {f.stem: f.read_text().strip() for f in logs.glob("*.exit")}
    exits.update(re.findall(r"could not write (\S+)\.exit \(.*?\); exit (-?\d+)", run.stderr))
    assert exits == {name: "0" for name in ("recorder", "delay_relay", "vehicle_uav1", "vehicle_uav2",
                                            "ground_station")}, exits
    recorder_log = (logs / "recorder.log").read_text(errors="replace")
    assert recorder_log.count("stopped writing") == 1, recorder_log[-2000:]
    assert "Traceback" not in recorder_log
    bag = run.out / "bag"
    reason = incomplete_reason(bag)
    assert reason is not None and "write failed" in reason
    reader = Rosbag2McapReader(bag)
    counts: dict[str, int] = {}
    for topic, _data, _t, _p in reader.messages():
        counts[topic] = counts.get(topic, 0) + 1
    assert sum(counts.values()) > 100
    print(f"disk full: the bag kept {sum(counts.values())} messages on {len(counts)} topics "
          f"({(bag / f'{bag.name}_0.mcap').stat().st_size} bytes); {reason}")
    import yaml

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == sum(counts.values())
    meta = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert {k: v for k, v in meta.items() if v} == counts
    # The recorder's ERROR on /diagnostics, seen by the second recorder, once the disk was full.
    errors = [s for m in decoded_messages(run.judge_bag, ["/diagnostics"]) for s in m.status
              if s.hardware_id == "recorder" and _level(s.level) == 2]
    assert errors and "stopped writing" in errors[-1].message
    dropped = {kv.key: kv.value for kv in errors[-1].values}["dropped"]
    assert int(dropped) > 0


def test_flood_is_bounded_and_counted(exhausted: Run):
    """A flood of one UAV's state: bounded memory, counted drops, the control period kept, UAV 2 none dropped."""
    run = exhausted
    rate = float(run.flood_line.split("(")[1].split()[0]) if "(" in run.flood_line else 0.0
    assert rate >= 0.95 * FLOOD_RATE, run.flood_line
    t0, t1 = run.flood_window_mono
    for name, bound in RSS_GROWTH_MIB.items():
        before, most, growth = run.rss.growth_mib(name, t0, t1 + 2.0)
        print(f"{name}: RSS {before:.1f} MiB before the flood, max {most:.1f} MiB during (+{growth:.1f} MiB)")
        assert growth < bound, f"{name}: RSS grew {growth:.1f} MiB during the flood"
    f0, f1 = run.flood_window_ns
    # Drops counted on the relay's /diagnostics, for UAV 1's downlink only.
    link_drops: dict[tuple[str, str], int] = {}
    queue_full = held = 0
    for msg in decoded_messages(run.judge_bag, ["/diagnostics"]):
        for s in msg.status:
            if s.hardware_id in ("uav1", "uav2") and ("downlink" in s.name or "uplink" in s.name):
                values = {kv.key: kv.value for kv in s.values}
                if "dropped.rate_limit" in values:
                    key = (s.hardware_id, s.name.rsplit(" ", 1)[-1])
                    link_drops[key] = max(link_drops.get(key, 0), int(values["dropped.rate_limit"])
                                          + int(values["dropped.queue_full"]))
                    if key == ("uav1", "downlink"):
                        queue_full = max(queue_full, int(values["dropped.queue_full"]))
                        held = max(held, int(values["held"]))
    print(f"relay overload drops per link: {link_drops}; uav1 downlink: {queue_full} of them queue_full, "
          f"at most {held} held")
    # 200/s admitted over a 2.5 s downlink delay fill the 500 held packets: the tail drop is counted too.
    assert queue_full > 0 and held <= 500
    # Most of the flood reached the relay and was counted; the rest was overwritten in the flooder's own
    # keep-last 10 writer history before the relay took it, which DDS reports to no reader.
    assert link_drops.get(("uav1", "downlink"), 0) > 0.5 * rate * FLOOD_S
    assert all(n == 0 for key, n in link_drops.items() if key != ("uav1", "downlink"))
    # The ground station's control period: gaps between its diagnostics stamps over 1.5 periods, during the flood.
    stamps = sorted(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                    for m in decoded_messages(run.judge_bag, ["/ground/diagnostics"]))
    window = [t for t in stamps if f0 <= t <= f1]
    gaps = np.diff(window) * 1e-9
    misses = int(np.sum(gaps > 1.5 * CONTROL_PERIOD_S))
    print(f"ground station during the flood: {len(window)} steps, {misses} deadline misses")
    assert len(window) >= 0.9 * FLOOD_S / CONTROL_PERIOD_S
    assert misses / max(1, len(window)) < 0.01
    # UAV 2's packets during the flood: none dropped, on schedule at the median (its tail: below).
    late, dropped, n, admitted = _uav2_lateness(run, run.flood_window_ns)
    print(f"uav1 downlink during the flood: {admitted} packets admitted (records), "
          f"{link_drops.get(('uav1', 'downlink'), 0)} dropped and counted, of {round(rate * FLOOD_S)} sent")
    worst_ms = sorted((x * 1e3 for x in late), reverse=True)[:5]
    print(f"uav2 during the flood: {n} packets, {dropped} dropped, release lateness p50 "
          f"{np.median(late) * 1e3:.1f} ms, p99 {np.percentile(late, 99) * 1e3:.1f} ms, the 5 latest "
          f"{[round(x, 1) for x in worst_ms]} ms")
    joined, _d, n_joined, _a = _uav2_lateness(run, run.join_window_ns)
    print(f"uav2 while the flooder joined (before it flooded): {n_joined} packets, the 3 latest "
          f"{[round(x * 1e3, 1) for x in sorted(joined, reverse=True)[:3]]} ms")
    assert n >= 0.8 * 2 * FLOOD_S / CONTROL_PERIOD_S  # both directions at 10 Hz
    assert dropped == 0
    assert np.median(late) < 0.005


def _uav2_lateness(run: Run, window: tuple[int, int]) -> tuple[list[float], int, int, int]:
    """UAV 2's release lateness (s) of packets sent in ``window``; its dropped and total packets; UAV 1's admitted."""
    f0, f1 = window
    late, dropped, n, admitted = [], 0, 0, 0
    for rec in decoded_messages(run.judge_bag, ["/netem/records"]):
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


def test_flood_leaves_the_other_uav_on_schedule(exhausted: Run):
    """UAV 2's packets within 50 ms of their schedule at p99 during the flood (the issue: its configured delays kept).

    From the flood's first message: the flooder's joining the domain before it
    stalls the relay's publishes for up to 0.33 s in some runs, as any process
    joining does (Fast DDS; docs/faults.md, support/join_stall.py); that is
    printed by the test above, not checked.
    """
    late, _dropped, _n, _admitted = _uav2_lateness(exhausted, exhausted.flood_window_ns)
    assert np.percentile(late, 99) < 0.05, sorted(late)[-5:]
