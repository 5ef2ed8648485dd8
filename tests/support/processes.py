"""Start project processes the way the scripts do, and always reap them."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path

# The launcher's process handling (own sessions, SIGINT then SIGKILL, reverse stop order) is the tests' too.
from netuav_sim.launcher import ProcessGroup, node_command, ros2_run_command

__all__ = ["REPO", "ProcessGroup", "node_command", "ros2_run_command", "ros_env", "run_script", "wait_until"]

REPO = Path(__file__).resolve().parents[2]


def ros_env(domain: int, **extra: str) -> dict[str, str]:
    """The environment for a child process on its own domain, localhost only."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    # Always localhost: only a test that builds its own namespaces widens it (via extra).
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


def run_script(cmd: Sequence[str], env: dict[str, str], timeout: float) -> subprocess.CompletedProcess[str]:
    """Run a project script to completion, capturing its output.

    On a timeout (or an interrupted test run) the script gets SIGINT first, so that its trap stops the
    nodes it started in sessions of their own (SIGKILL would orphan them on a
    domain a later test may claim); SIGKILL only if that does not end it.
    Raises ``subprocess.TimeoutExpired`` after that cleanup.
    """
    proc = subprocess.Popen(list(cmd), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except BaseException as exc:  # a timeout, or the test run interrupted: never orphan the graph
        os.killpg(proc.pid, signal.SIGINT)
        try:
            stdout, stderr = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            stdout, stderr = proc.communicate()
        if isinstance(exc, subprocess.TimeoutExpired):
            raise subprocess.TimeoutExpired(list(cmd), timeout, output=stdout, stderr=stderr) from None
        raise
    return subprocess.CompletedProcess(list(cmd), proc.returncode, stdout, stderr)


def wait_until(predicate, timeout: float, interval: float = 0.05) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` seconds pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return bool(predicate())
