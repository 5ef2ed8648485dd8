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
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest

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
