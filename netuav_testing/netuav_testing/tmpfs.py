"""A small tmpfs a test mounts (a disk that really fills up) and always unmounts; for the tests of every package."""

from __future__ import annotations

import os
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest


@contextmanager
def small_tmpfs(where: Path, size: str) -> Iterator[Path]:
    """Mount a tmpfs of ``size`` (e.g. ``256k``) on ``where``; skips the test unless root."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    where.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size},mode=0755", "tmpfs", str(where)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"this machine does not allow mounting a tmpfs: {done.stderr.strip()}")
    try:
        yield where
    finally:
        for _ in range(20):  # a child that still holds a file open keeps it busy for a moment
            if subprocess.run(["umount", str(where)], capture_output=True).returncode == 0:
                break
            subprocess.run(["sleep", "0.5"])
        else:
            subprocess.run(["umount", "-l", str(where)], check=False)
