"""Who may run beside whom when the suite runs on several pytest-xdist workers.

Most system tests wait on real time (a graph run at 10 Hz) and use a fraction
of a core, so several of them can run at once. Others check timing that a
neighbour would disturb (floods, release lateness, the shutdown loop under
load): a module marked ``exclusive`` holds the room alone, and so does a test
marked ``exclusive`` in a module that is not; every other test holds it
shared. The CPU-bound modules that check no timing (the benchmarks'
harness, the reproduction, the sweeps) are marked ``background``: they take
no part of the room and start their work through :func:`background`, at the
lowest CPU priority, so they take only the CPU the tests beside them leave,
an exclusive one's included. When they held the room alone, the other worker
was idle for 3 of the system tests' 9 minutes; when they held it shared, an
exclusive module still left the other worker idle while it ran. A module
marked ``quiet`` as well as ``exclusive`` (the flood, which counts the ground
station's deadlines: 2 of 101 missed with a background module beside it, in
one suite) also waits until no background test runs, through a second room
of the same kind that only background tests share.

The room is a reader-writer lock on a file (``flock``), with a turnstile so a
waiting exclusive holder is not starved by a stream of shared ones. The files
belong to one run of the suite (xdist's ``PYTEST_XDIST_TESTRUNUID``): two
suites in two worktrees do not wait for each other. Without xdist the lock
is not taken at all.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, nullcontext
from pathlib import Path

__all__ = ["background", "cpu_share", "module_share", "sharing"]

BACKGROUND_NICE = 19


def background(cmd: Sequence[str]) -> list[str]:
    """``cmd`` at nice 19 (``nice`` execs it: same PID, children inherit the priority)."""
    return ["nice", "-n", str(BACKGROUND_NICE), *cmd]


def sharing() -> bool:
    """Whether this process is one of several xdist workers of a run."""
    return bool(os.environ.get("PYTEST_XDIST_TESTRUNUID")) and int(os.environ.get("PYTEST_XDIST_WORKER_COUNT",
                                                                                  "1")) > 1


def _lock_files(room: str) -> tuple[Path, Path]:
    base = Path(tempfile.gettempdir()) / f"netuav-cpu-share-{os.environ['PYTEST_XDIST_TESTRUNUID']}-{room}"
    return base.with_suffix(".turnstile"), base.with_suffix(".room")


@contextmanager
def cpu_share(exclusive: bool, room: str = "machine") -> Iterator[None]:
    """Hold ``room`` alone (``exclusive``) or with its other shared holders, for the block.

    Rooms: ``machine`` (every test but the background ones) and ``background`` (the background tests
    share it; a quiet module holds it alone, and takes it before ``machine``).
    """
    if not sharing():
        yield
        return
    turnstile_path, room_path = _lock_files(room)
    with open(turnstile_path, "a") as turnstile, open(room_path, "a") as room:
        fcntl.flock(turnstile, fcntl.LOCK_EX)
        try:
            fcntl.flock(room, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        finally:
            fcntl.flock(turnstile, fcntl.LOCK_UN)
        try:
            yield
        finally:
            fcntl.flock(room, fcntl.LOCK_UN)


@contextmanager
def module_share(exclusive: bool, quiet: bool) -> Iterator[None]:
    """What a module marked ``exclusive`` and/or ``quiet`` holds for its whole run (conftest's ``_module_alone``).

    A quiet one takes the background room before the machine: waiting for a background test to end
    (the reproduction takes a minute) while it held the machine left every other worker idle.
    """
    with cpu_share(exclusive=True, room="background") if quiet else nullcontext(), \
            cpu_share(exclusive=True) if exclusive else nullcontext():
        yield
