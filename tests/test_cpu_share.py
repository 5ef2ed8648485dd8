"""The suite's reader-writer lock (support/cpu_share.py), with real processes: an exclusive holder is alone."""

from __future__ import annotations

import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

HOLD = """
import sys, time
sys.path.insert(0, {support!r})
from support.cpu_share import cpu_share
with cpu_share(exclusive={exclusive}):
    print(f"in {{time.monotonic():.3f}}", flush=True)
    time.sleep({hold})
    print(f"out {{time.monotonic():.3f}}", flush=True)
"""


def _holder(exclusive: bool, hold: float, env: dict[str, str]) -> subprocess.Popen:
    code = HOLD.format(support=str(Path(__file__).parent), exclusive=exclusive, hold=hold)
    return subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True)


def _window(proc: subprocess.Popen) -> tuple[float, float]:
    out, _ = proc.communicate(timeout=30)
    times = dict(line.split() for line in out.split("\n") if line)
    return float(times["in"]), float(times["out"])


def test_shared_holders_overlap_and_an_exclusive_one_is_alone():
    env = {**os.environ, "PYTEST_XDIST_TESTRUNUID": f"test-{uuid.uuid4().hex}", "PYTEST_XDIST_WORKER_COUNT": "2"}
    a = _holder(False, 1.0, env)
    time.sleep(0.3)
    b = _holder(False, 1.0, env)  # shared: enters while a is inside
    time.sleep(0.3)
    x = _holder(True, 0.5, env)  # exclusive: waits for a and b
    time.sleep(0.1)
    c = _holder(False, 0.5, env)  # shared, but after x asked: waits for x (no starvation)
    wa, wb, wx, wc = (_window(p) for p in (a, b, x, c))
    assert wb[0] < wa[1]  # a and b overlapped
    assert wx[0] >= max(wa[1], wb[1])  # x entered once both had left
    assert wc[0] >= wx[1]  # c, though shared, came after x
