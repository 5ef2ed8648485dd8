"""small_tmpfs: a disk of the size asked for that really fills up, gone after the block."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from netuav_testing.tmpfs import small_tmpfs


def _mounted(where: Path) -> bool:
    return any(line.split()[1] == str(where) for line in Path("/proc/mounts").read_text().splitlines())


def test_a_small_tmpfs_fills_up_and_is_unmounted(tmp_path: Path):
    """Root only (skips otherwise, or where mounting is not allowed): 64 KiB of 128k fit, 256 KiB more do not."""
    where = tmp_path / "disk"
    with small_tmpfs(where, "128k") as disk:
        assert _mounted(disk)
        (disk / "fits").write_bytes(b"x" * 65536)
        with pytest.raises(OSError) as caught, (disk / "too_much").open("wb") as f:
            f.write(b"x" * 262144)
            f.flush()
            os.fsync(f.fileno())
        assert caught.value.errno == errno.ENOSPC
    assert not _mounted(where)
