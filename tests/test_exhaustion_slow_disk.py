"""Slow consumer: the recorder writing to a throttled disk (issue 15, item 3, recorder side).

The disk is slow for real (``tests/support/slow_disk.py``: a sync-mounted
loop ext4 whose writes the kernel throttles to ``DISK_BPS`` for the
recorder's process only, a cgroup v1 blkio limit; why not a FIFO or FUSE is
said there).  The 2-UAV graph runs (relay, vehicles, ground station) and the
recorder under test records its topics plus ``/slow/data``, which a test
publisher we control sends at ``RATE`` Hz with ~4 KiB messages carrying their
sequence number (``header.stamp.sec``), ~10x what the disk takes, for
``PUBLISH_S``.  A second recorder on the normal disk is the judge
(``/ground/diagnostics``, ``/diagnostics``).

Checks, and the oracle of each:

* memory: the recorder's VmRSS (sampled from outside) grows less than
  ``RSS_BOUND_MIB`` while the disk is slow; an unbounded buffer would hold
  most of the ~``RATE * PUBLISH_S * 4 KiB`` (~14 MiB) published;
* the control loop: the ground station's diagnostics stamps (the judge's
  bag) keep the 0.1 s period over the slow window (misses < 2 %);
* drops are counted, and count what is missing: the publisher reports how
  many it sent (``N``); the bag's ``/slow/data`` messages (``R``, distinct
  sequence numbers) plus the recorder's count of dropped ``/slow/data``
  messages (``D`` > 0, from metadata.yaml ``custom_data``) add up to ``N``
  up to what DDS may lose before the recorder takes it (reliable, the
  publisher's keep-last 10 history: at most 1 %, ``N - R - D >= 0``);
* WARN on ``/diagnostics`` with ``dropped_write_backlog`` > 0 while dropping;
  the same total in the ``stopping:`` line and in metadata.yaml;
* the bag opens: mcap's summary, metadata.yaml and a full read agree.

The throttle is lifted before the stop, so the stop's drain writes what is
queued (none of the drops is the stop's).  ~35 s.
"""

from __future__ import annotations

import re
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from support.bags import bag_counts, decoded_messages
from support.processes import REPO, ros2_run_command, ros_env, wait_until
from support.procstat import rss_kib
from support.slow_disk import slow_disk

from netuav_bag.write_backlog import DROPPED_KEY, DROPPED_TOPICS_KEY

# exclusive (support/cpu_share.py): the RSS bound was set running alone, and beside two neighbours
# (three workers) one suite saw +9.0 MiB against the 8 MiB bound, in 1 of 7 runs.
pytestmark = [pytest.mark.needs_root, pytest.mark.exclusive]

STEP = REPO / "netuav_sim" / "config" / "step.yaml"
PUBLISHER = Path(__file__).parent / "support" / "publisher.py"
DISK_BPS = 100 * 1024  # the throttled disk, bytes/s
RATE, PUBLISH_S, PAYLOAD = 250.0, 14.0, 4000  # the test topic: Hz, s, bytes of frame_id
QUEUE_BYTES, QUEUE_MESSAGES = 1 << 20, 5000  # the recorder's backlog bounds
# The queue's 1 MiB + 5000 queued messages' objects (~1 MiB) + the DDS histories (100 x 4 KiB) and allocator
# slack (first run: +4.9 MiB); an unbounded buffer would hold ~12 MiB of the ~14 MiB sent past a 1.4 MiB disk.
RSS_BOUND_MIB = 8.0
CONTROL_PERIOD_S = 0.1
TOPIC = "/slow/data"


def test_slow_disk_bounded_backlog_counted_drops(tmp_path, ros_domain, processes):
    env = ros_env(ros_domain)
    logs = tmp_path / "logs"
    logs.mkdir()
    judge_bag = tmp_path / "judge_bag"
    judge_log = logs / "judge.log"
    judge = processes.start(ros2_run_command("netuav_bag", "recorder", [
        "--ros-args", "-r", "__node:=judge_recorder", "-p", f"output:={judge_bag}",
        "-p", "topics:=['/ground/diagnostics', '/diagnostics']"]), env=env, log=judge_log)
    with slow_disk(tmp_path / "disk") as disk:
        bag = disk.mount / "bag"
        rec_log = logs / "recorder.log"
        rec = processes.start(ros2_run_command("netuav_bag", "recorder", [
            "--ros-args", "-r", "__node:=slow_recorder", "-p", f"output:={bag}", "-p", "compression:=none",
            "-p", f"topics:=['{TOPIC}']", "-p", "topic_prefixes:=['uav', 'ground', 'netem', '/diagnostics']",
            "-p", "qos_depth:=100", "-p", f"write_queue_bytes:={QUEUE_BYTES}",
            "-p", f"write_queue_messages:={QUEUE_MESSAGES}"]), env=env, log=rec_log)
        disk.add(rec.pid)  # the recorder's process (all its threads) writes through the throttle
        common = ["--ros-args", "--params-file", str(STEP), "-p", "n_uav:=2"]
        graph = [processes.start(ros2_run_command("netuav_netem", "delay_relay", common), env=env,
                                 log=logs / "relay.log")]
        for i in (1, 2):
            graph.append(processes.start(ros2_run_command(
                "netuav_vehicle", "vehicle", [*common, "-r", f"__ns:=/uav{i}", "-p", f"uav_id:={i}"]),
                env=env, log=logs / f"vehicle{i}.log"))
        graph.append(processes.start(ros2_run_command("netuav_ground", "ground_station", common), env=env,
                                     log=logs / "ground.log"))
        ready = lambda log, text: lambda: text in log.read_text(errors="replace")  # noqa: E731
        assert wait_until(ready(rec_log, "recording /ground/diagnostics "), 90.0, 0.2), rec_log.read_text()[-2000:]
        assert wait_until(ready(judge_log, "recording /ground/diagnostics "), 30.0, 0.2), judge_log.read_text()

        disk.throttle(DISK_BPS)
        base_kib = rss_kib(rec.pid) or 0
        pub_log = logs / "publisher.log"
        fields = f'{{"stamp.sec": "$seq", "frame_id": "{"x" * PAYLOAD}"}}'
        count = int(RATE * PUBLISH_S)
        pub = processes.start([sys.executable, str(PUBLISHER), TOPIC, "std_msgs/msg/Header", fields, str(RATE),
                               str(count), "--wait-subscriber=30"], env=env, log=pub_log)
        assert wait_until(ready(pub_log, "matched on"), 30.0, 0.05), pub_log.read_text()
        t0_ns, written0 = time.time_ns(), disk.written_bytes()
        peak_kib = base_kib
        while pub.poll() is None and time.time_ns() - t0_ns < (PUBLISH_S + 30) * 1e9:
            peak_kib = max(peak_kib, rss_kib(rec.pid) or 0)
            time.sleep(0.2)
        t1_ns, written1 = time.time_ns(), disk.written_bytes()
        assert pub.wait(10) == 0, pub_log.read_text()
        disk.throttle(0)  # the disk is back: the stop drains the backlog
        for proc in reversed(graph):
            assert processes.stop(proc, signal.SIGINT, timeout=30.0) == 0
        code = processes.stop(rec, signal.SIGINT, timeout=30.0)
        text = rec_log.read_text(errors="replace")
        assert code == 0, text[-3000:]
        counts = bag_counts(bag)
        seqs = [m.stamp.sec for m in decoded_messages(bag, [TOPIC])]
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert processes.stop(judge, signal.SIGINT, timeout=30.0) == 0

    sent = int(re.search(r"publisher: sent (\d+)", pub_log.read_text()).group(1))
    custom = info["custom_data"]
    dropped = int(custom[DROPPED_KEY])
    per_topic = dict((t, int(n)) for t, n in re.findall(r"(\S+): (\d+)", custom.get(DROPPED_TOPICS_KEY, "")))
    recorded = counts.read.get(TOPIC, 0)
    lost_in_dds = sent - recorded - per_topic.get(TOPIC, 0)
    rate_disk = (written1 - written0) / ((t1_ns - t0_ns) * 1e-9)
    print(f"\nslow disk ({DISK_BPS / 1024:.0f} KiB/s; the recorder's writes measured {rate_disk / 1024:.0f} KiB/s): "
          f"{TOPIC} sent {sent}, recorded {recorded}, dropped {per_topic.get(TOPIC, 0)} (all topics {dropped}), "
          f"lost before the recorder {lost_in_dds}; recorder RSS {base_kib / 1024:.1f} MiB before, "
          f"peak {peak_kib / 1024:.1f} MiB (+{(peak_kib - base_kib) / 1024:.1f})")

    # The disk was slow for real: the kernel let the recorder write about DISK_BPS.
    assert rate_disk < 1.5 * DISK_BPS
    # Bounded memory.
    assert (peak_kib - base_kib) / 1024 < RSS_BOUND_MIB
    # Counted drops account for what is missing; sequence numbers are distinct (nothing recorded twice).
    assert per_topic.get(TOPIC, 0) > 0 and dropped == sum(per_topic.values())
    assert len(set(seqs)) == len(seqs) == recorded
    assert 0 <= lost_in_dds <= max(10, 0.01 * sent), (sent, recorded, per_topic)
    assert f"{dropped} dropped (write backlog full)" in text
    # The bag opens, its three counts agree (metadata.yaml's total too).
    assert counts.read == counts.metadata == counts.statistics and counts.metadata_total == sum(counts.read.values())
    # WARN on /diagnostics while dropping.
    statuses = [s for m in decoded_messages(judge_bag, ["/diagnostics"]) for s in m.status
                if s.name == "slow_recorder"]
    warned = [s for s in statuses if int(s.level if isinstance(s.level, int) else s.level[0]) == 1]
    assert warned and all(int({kv.key: kv.value for kv in s.values}["dropped_write_backlog"]) > 0 for s in warned)
    # The control loop kept its period while the recorder's disk was slow.
    stamps = sorted(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                    for m in decoded_messages(judge_bag, ["/ground/diagnostics"]))
    window = [t for t in stamps if t0_ns <= t <= t1_ns]
    misses = int(np.sum(np.diff(window) * 1e-9 > 1.5 * CONTROL_PERIOD_S))
    print(f"ground station over the slow window: {len(window)} steps, {misses} deadline misses")
    assert len(window) >= 0.9 * (t1_ns - t0_ns) * 1e-9 / CONTROL_PERIOD_S
    assert misses / max(1, len(window)) < 0.02
