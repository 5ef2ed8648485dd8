"""The node's stderr on a full disk: /dev/full answers every write with ENOSPC, as a full filesystem does."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
LAST_LINE = "import sys; print('[node] stopping: 12 messages', file=sys.stderr, flush=True)"
TOLERANT = "from netuav_common.log_stream import tolerate_stderr_loss; tolerate_stderr_loss(); "


def _run(code: str, stderr, unbuffered: bool = True) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if unbuffered:
        env["PYTHONUNBUFFERED"] = "1"  # as the tests and the graph start nodes
    return subprocess.run([sys.executable, "-c", code], stderr=stderr, stdout=subprocess.PIPE, text=True,
                          cwd=PACKAGE_ROOT, timeout=60, env=env)


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full")
def test_a_full_disk_does_not_change_the_exit_code():
    with open("/dev/full", "w") as full:
        # The failure this guards against, for real: unbuffered, the print raises (exit 1); buffered,
        # the flush at exit fails (exit 120). Either way a node that did its job would exit failing.
        assert _run(LAST_LINE, full).returncode == 1
        assert _run(LAST_LINE, full, unbuffered=False).returncode == 120
        assert _run(TOLERANT + LAST_LINE, full).returncode == 0
        assert _run(TOLERANT + LAST_LINE, full, unbuffered=False).returncode == 0
        counted = _run(TOLERANT + LAST_LINE + "; print(sys.stderr.lost_writes)", full)
    assert counted.returncode == 0 and int(counted.stdout) >= 1  # print writes the line and its newline apart


def test_what_the_disk_takes_is_written_whole_and_unbuffered():
    text = "é" + "x" * 100_000
    done = _run(TOLERANT + f"import os, sys; sys.stderr.write({text!r}); os._exit(3)", subprocess.PIPE)
    assert done.returncode == 3 and done.stderr == text  # os._exit flushes nothing: the write was not buffered
    crash = _run(TOLERANT + "raise RuntimeError('boom')", subprocess.PIPE)
    assert crash.returncode == 1 and "RuntimeError: boom" in crash.stderr  # a traceback still reaches the log
