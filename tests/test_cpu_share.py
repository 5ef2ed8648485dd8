"""The suite's reader-writer locks (support/cpu_share.py), with real processes: an exclusive holder is alone."""

from __future__ import annotations

import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
from support.cpu_share import sharing

HOLD = """
import sys, time
sys.path.insert(0, {support!r})
from support.cpu_share import cpu_share, module_share
with {locks}:
    print(f"in {{time.monotonic():.3f}}", flush=True)
    time.sleep({hold})
    print(f"out {{time.monotonic():.3f}}", flush=True)
"""
QUIET_MODULE = "module_share(exclusive=True, quiet=True)"  # what conftest holds for the flood module


def _holder(exclusive: bool, hold: float, env: dict[str, str], room: str = "machine",
            locks: str | None = None) -> subprocess.Popen:
    locks = locks or f"cpu_share(exclusive={exclusive}, room={room!r})"
    code = HOLD.format(support=str(Path(__file__).parent), locks=locks, hold=hold)
    return subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True)


def _window(proc: subprocess.Popen) -> tuple[float, float]:
    out, _ = proc.communicate(timeout=30)
    times = dict(line.split() for line in out.split("\n") if line)
    return float(times["in"]), float(times["out"])


def _env() -> dict[str, str]:
    return {**os.environ, "PYTEST_XDIST_TESTRUNUID": f"test-{uuid.uuid4().hex}", "PYTEST_XDIST_WORKER_COUNT": "2"}


def test_shared_holders_overlap_and_an_exclusive_one_is_alone():
    env = _env()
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


def test_a_background_holder_runs_beside_an_exclusive_one_and_a_quiet_one_waits_for_it():
    """conftest's order: exclusive = machine alone; background = background room shared; quiet = both rooms alone."""
    env = _env()
    x = _holder(True, 1.0, env)  # an exclusive module
    time.sleep(0.3)
    g = _holder(False, 1.0, env, room="background")  # a background test: enters while x is inside
    time.sleep(0.3)
    q = _holder(True, 0.3, env, locks=QUIET_MODULE)  # a quiet module
    wx, wg, wq = (_window(p) for p in (x, g, q))
    assert wg[0] < wx[1]  # the background holder ran beside the exclusive one
    assert wq[0] >= max(wx[1], wg[1])  # the quiet one waited for both


def test_a_quiet_holder_waiting_for_the_background_leaves_the_machine_shared():
    """While a quiet module waits for a background test to end, the others still run: it takes background first."""
    env = _env()
    g = _holder(False, 1.5, env, room="background")  # a long background test
    time.sleep(0.3)
    q = _holder(True, 0.3, env, locks=QUIET_MODULE)
    time.sleep(0.3)
    s = _holder(False, 0.3, env)  # an ordinary test, asking while q waits for g
    wg, wq, ws = (_window(p) for p in (g, q, s))
    assert ws[1] < wg[1]  # s ran (and left) while g still held the background room
    assert wq[0] >= wg[1]  # q waited for g


def _can_lock(mode: int, room: str = "machine") -> bool:
    """Whether a new holder could take ``room`` in ``mode`` right now (a fresh open file: flock is per open file)."""
    import fcntl

    from support.cpu_share import _lock_files

    with open(_lock_files(room)[1], "a") as handle:
        try:
            fcntl.flock(handle, mode | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        fcntl.flock(handle, fcntl.LOCK_UN)
        return True


@pytest.mark.exclusive
def test_a_test_marked_exclusive_in_a_shared_module_holds_the_machine_alone():
    """conftest's wiring for a test-level mark (this module is not exclusive): not even a shared holder may enter."""
    import fcntl

    if not sharing():
        pytest.skip("one pytest worker: the suite takes no lock")
    assert not _can_lock(fcntl.LOCK_SH)


def test_an_unmarked_test_shares_the_machine():
    import fcntl

    if not sharing():
        pytest.skip("one pytest worker: the suite takes no lock")
    assert not _can_lock(fcntl.LOCK_EX)  # this test holds it, shared
    assert _can_lock(fcntl.LOCK_SH)
