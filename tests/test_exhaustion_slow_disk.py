"""Slow consumer: the recorder writing to a throttled disk (the recorder side of resource exhaustion).

The disk is slow for real (``tests/support/slow_disk.py``: a sync-mounted loop ext4 whose writes
the kernel throttles to ``DISK_BPS`` for the recorder's process only, a cgroup v1 blkio limit; why
not a FIFO or FUSE is said there). The 2-UAV graph runs (relay, vehicles, ground station) and the
recorder under test records its topics plus ``/slow/data``, which a test publisher we control sends
at ``RATE`` Hz with ~4 KiB messages carrying their sequence number (``header.stamp.sec``), ~10x what
the disk takes, for ``PUBLISH_S``. A second recorder on the normal disk is the judge
(``/ground/diagnostics``, ``/diagnostics``).

Checks, and the oracle of each:

* drops are counted, and count what is missing: the publisher reports how many it sent (``N``);
  the bag's ``/slow/data`` messages (``R``, distinct sequence numbers) plus the recorder's count of
  dropped ``/slow/data`` messages (``D`` > 0, from metadata.yaml ``custom_data``) add up to ``N`` up
  to what DDS may lose before the recorder takes it (reliable, the publisher's keep-last 10
  history: at most 1 %, ``N - R - D >= 0``);
* WARN on ``/diagnostics`` with ``dropped_write_backlog`` > 0 while dropping; the same total in
  the ``stopping:`` line and in metadata.yaml;
* the bag opens: mcap's summary, metadata.yaml and a full read agree;
* the control loop kept stepping while the recorder's disk was slow.

The recorder's memory while it drops (bounded backlog) and the control loop's deadline misses over
the slow window are the bench's targets on the same run (``exhaustion.slow_disk.*``,
bench/exhaustion_bench.py). ~35 s.
"""

from __future__ import annotations

import re

import pytest
from support.bags import decoded_messages
from support.exhaustion import control_steps
from support.processes import ros_env
from support.slow_disk import DISK_BPS, TOPIC, slow_disk_run

from netuav_bag.write_backlog import DROPPED_KEY, DROPPED_TOPICS_KEY

pytestmark = [pytest.mark.needs_root]


def test_slow_disk_bounded_backlog_counted_drops(tmp_path, ros_domain, processes):
    run = slow_disk_run(tmp_path, ros_env(ros_domain), processes)
    custom = run.info["custom_data"]
    dropped = int(custom[DROPPED_KEY])
    per_topic = dict((t, int(n)) for t, n in re.findall(r"(\S+): (\d+)", custom.get(DROPPED_TOPICS_KEY, "")))
    recorded = run.counts.read.get(TOPIC, 0)
    lost_in_dds = run.sent - recorded - per_topic.get(TOPIC, 0)
    print(f"\nslow disk ({DISK_BPS / 1024:.0f} KiB/s; the recorder's writes measured "
          f"{run.written_bytes_per_s / 1024:.0f} KiB/s): {TOPIC} sent {run.sent}, recorded {recorded}, dropped "
          f"{per_topic.get(TOPIC, 0)} (all topics {dropped}), lost before the recorder {lost_in_dds}; recorder RSS "
          f"{run.rss_base_kib / 1024:.1f} MiB before, peak {run.rss_peak_kib / 1024:.1f} MiB")

    # Counted drops account for what is missing; sequence numbers are distinct (nothing recorded twice).
    assert per_topic.get(TOPIC, 0) > 0 and dropped == sum(per_topic.values())
    assert len(set(run.seqs)) == len(run.seqs) == recorded
    assert 0 <= lost_in_dds <= max(10, 0.01 * run.sent), (run.sent, recorded, per_topic)
    assert f"{dropped} dropped (write backlog full)" in run.recorder_log
    # The bag opens, its three counts agree (metadata.yaml's total too).
    counts = run.counts
    assert counts.read == counts.metadata == counts.statistics and counts.metadata_total == sum(counts.read.values())
    # WARN on /diagnostics while dropping.
    statuses = [s for m in decoded_messages(run.judge_bag, ["/diagnostics"]) for s in m.status
                if s.name == "slow_recorder"]
    warned = [s for s in statuses if int(s.level if isinstance(s.level, int) else s.level[0]) == 1]
    assert warned and all(int({kv.key: kv.value for kv in s.values}["dropped_write_backlog"]) > 0 for s in warned)
    # The control loop kept stepping while the recorder's disk was slow.
    window = control_steps(run.judge_bag, run.slow_window_ns)
    t0_ns, t1_ns = run.slow_window_ns
    print(f"ground station over the slow window: {len(window)} steps")
    assert window and (window[-1] - window[0]) >= 0.5 * (t1_ns - t0_ns), (len(window), run.slow_window_ns)
