"""A disk that is slow for real: a loop-mounted ext4 (``-o sync``) throttled by a cgroup v1 blkio limit.

Why this way: the kernel then blocks the writing process's own ``write()``
at the set byte rate, which is what a stalled disk does to a recorder.  A
plain (buffered) mount would hide the throttle behind the page cache (blkio
v1 throttles only I/O a task submits itself; ``sync`` makes every write
submit its I/O from the writer), a FIFO in place of the bag file does not
work with the MCAP writer (it opens the file exclusively and calls
``tell()``), and a FUSE filesystem needs libfuse, which is not a pinned
requirement.  Needs root, ``losetup``/``mkfs.ext4``/``mount`` and the cgroup
v1 blkio controller; the test is skipped (with the reason) without them.

:func:`slow_disk_run` is the run on it that tests/test_exhaustion_slow_disk.py judges for behaviour
and bench/exhaustion_bench.py for memory and timing (``exhaustion.slow_disk.*``).
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

from support.bags import BagCounts, bag_counts, decoded_messages
from support.processes import REPO, ros2_run_command, wait_until
from support.procstat import rss_kib

BLKIO = Path("/sys/fs/cgroup/blkio")


@dataclass
class SlowDisk:
    mount: Path
    device: str  # "major:minor" of the loop device
    cgroup: Path

    def throttle(self, bytes_per_s: int) -> None:
        """Limit writes of the processes in :meth:`add` to ``bytes_per_s`` (0: no limit)."""
        (self.cgroup / "blkio.throttle.write_bps_device").write_text(f"{self.device} {bytes_per_s}\n")

    def add(self, pid: int) -> None:
        """Move process ``pid`` (all its threads) into the throttled cgroup."""
        (self.cgroup / "cgroup.procs").write_text(f"{pid}\n")

    def written_bytes(self) -> int:
        """Bytes the cgroup's processes wrote to the device (the kernel's count)."""
        for line in (self.cgroup / "blkio.throttle.io_service_bytes").read_text().splitlines():
            parts = line.split()
            if len(parts) == 3 and parts[0] == self.device and parts[1] == "Write":
                return int(parts[2])
        return 0


def _run(*cmd: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(list(cmd), capture_output=True, text=True)


@contextmanager
def slow_disk(where: Path, size_mib: int = 64) -> Iterator[SlowDisk]:
    """Mount a ``size_mib`` ext4 image on ``where`` (sync); its throttle cgroup; always undone."""
    if os.geteuid() != 0:
        pytest.skip("a throttled disk needs root (loop mount, cgroup)")
    missing = [t for t in ("losetup", "mkfs.ext4", "mount", "umount") if shutil.which(t) is None]
    if missing:
        pytest.skip(f"a throttled disk needs {', '.join(missing)}")
    if not (BLKIO / "cgroup.procs").is_file():
        pytest.skip("a throttled disk needs the cgroup v1 blkio controller at /sys/fs/cgroup/blkio")
    image = where.with_suffix(".img")
    with open(image, "wb") as fh:
        fh.truncate(size_mib << 20)
    made = _run("mkfs.ext4", "-q", "-F", str(image))
    if made.returncode != 0:
        pytest.skip(f"mkfs.ext4 failed: {made.stderr.strip()}")
    loop = _run("losetup", "--find", "--show", str(image))
    if loop.returncode != 0:
        pytest.skip(f"no loop device: {loop.stderr.strip()}")
    dev = loop.stdout.strip()
    cgroup = BLKIO / f"netuav_slow_disk_{os.getpid()}"
    mounted = False
    try:
        where.mkdir(parents=True, exist_ok=True)
        done = _run("mount", "-o", "sync", dev, str(where))
        if done.returncode != 0:
            pytest.skip(f"cannot mount {dev}: {done.stderr.strip()}")
        mounted = True
        cgroup.mkdir(exist_ok=True)
        majmin = (Path("/sys/block") / Path(dev).name / "dev").read_text().strip()
        yield SlowDisk(where, majmin, cgroup)
    finally:
        if cgroup.is_dir():
            for pid in (cgroup / "cgroup.procs").read_text().split():  # back to the root group
                try:
                    (BLKIO / "cgroup.procs").write_text(f"{pid}\n")
                except OSError:
                    pass  # exited meanwhile
            try:
                cgroup.rmdir()
            except OSError:
                pass
        if mounted:
            for _ in range(20):  # a child that still holds a file open keeps it busy for a moment
                if _run("umount", str(where)).returncode == 0:
                    break
                subprocess.run(["sleep", "0.5"])
            else:
                _run("umount", "-l", str(where))
        _run("losetup", "-d", dev)
        image.unlink(missing_ok=True)


STEP = REPO / "netuav_sim" / "config" / "step.yaml"
PUBLISHER = Path(__file__).parent / "publisher.py"
DISK_BPS = 100 * 1024  # the throttled disk, bytes/s
RATE, PUBLISH_S, PAYLOAD = 250.0, 14.0, 4000  # the test topic: Hz, s, bytes of frame_id
QUEUE_BYTES, QUEUE_MESSAGES = 1 << 20, 5000  # the recorder's backlog bounds
TOPIC = "/slow/data"


@dataclass
class SlowDiskRun:
    """What a recorder on the slow disk left, and what was measured around it."""

    judge_bag: Path
    recorder_log: str
    counts: BagCounts
    seqs: list[int]  # the recorded TOPIC messages' sequence numbers
    info: dict[str, Any]  # metadata.yaml's rosbag2_bagfile_information
    sent: int  # TOPIC messages the publisher sent
    slow_window_ns: tuple[int, int]
    written_bytes_per_s: float  # the kernel's count of the recorder's writes over the window
    rss_base_kib: int
    rss_peak_kib: int


def slow_disk_run(tmp_path: Path, env: dict[str, str], processes: Any) -> SlowDiskRun:
    """The 2-UAV graph and a recorder on a disk throttled to ``DISK_BPS``, fed ~10x that on ``TOPIC``.

    ``processes`` is a :class:`netuav_sim.launcher.ProcessGroup` (the tests' fixture). A second
    recorder on the normal disk is the judge (``/ground/diagnostics``, ``/diagnostics``). The throttle
    is lifted before the stop, so the stop's drain writes what is queued (no drop is the stop's).
    """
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
        assert wait_until(ready(judge_log, "recording /ground/diagnostics "), 60.0, 0.2), judge_log.read_text()

        disk.throttle(DISK_BPS)
        base_kib = rss_kib(rec.pid) or 0
        pub_log = logs / "publisher.log"
        fields = f'{{"stamp.sec": "$seq", "frame_id": "{"x" * PAYLOAD}"}}'
        count = int(RATE * PUBLISH_S)
        pub = processes.start([sys.executable, str(PUBLISHER), TOPIC, "std_msgs/msg/Header", fields, str(RATE),
                               str(count), "--wait-subscriber=30"], env=env, log=pub_log)
        assert wait_until(ready(pub_log, "matched on"), 60.0, 0.05), pub_log.read_text()
        t0_ns, written0 = time.time_ns(), disk.written_bytes()
        peak_kib = base_kib
        while pub.poll() is None and time.time_ns() - t0_ns < (PUBLISH_S + 60) * 1e9:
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
    return SlowDiskRun(judge_bag, text, counts, seqs, info, sent, (t0_ns, t1_ns),
                       (written1 - written0) / ((t1_ns - t0_ns) * 1e-9), base_kib, peak_kib)
