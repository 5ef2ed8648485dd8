"""Start project processes the way the scripts do, and always reap them."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
ROS2_RUN_FALLBACK = REPO / "scripts" / "bin" / "ros2_run"


def ros2_run_command(package: str, executable: str, args: Sequence[str] = ()) -> list[str]:
    """The command line of ``ros2 run``, or of the project's stand-in without the CLI."""
    if shutil.which("ros2"):
        return ["ros2", "run", package, executable, *args]
    return [str(ROS2_RUN_FALLBACK), package, executable, *args]


def ros_env(domain: int, **extra: str) -> dict[str, str]:
    """The environment for a child process on its own domain, localhost only."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    # Always localhost: only a test that builds its own namespaces widens it (via extra).
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


class ProcessGroup:
    """Children started in their own process groups, stopped on exit."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen[str]] = []

    def start(self, cmd: Sequence[str], env: dict[str, str], log: Path | None = None,
              stdout_pipe: bool = False) -> subprocess.Popen[str]:
        """Start ``cmd`` in a new session; output to ``log`` (or a pipe for stdout)."""
        log_file = open(log, "w") if log else None  # noqa: SIM115 - closed with the process
        if stdout_pipe:
            stdout, stderr = subprocess.PIPE, log_file
        else:
            stdout, stderr = (log_file or subprocess.DEVNULL), subprocess.STDOUT
        proc = subprocess.Popen(list(cmd), env=env, stdout=stdout, stderr=stderr, text=True,
                                start_new_session=True)
        self.procs.append(proc)
        return proc

    def stop(self, proc: subprocess.Popen[str], sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Signal one child's process group and wait; escalate to SIGKILL after ``timeout``."""
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(5)
        return proc.returncode

    def stop_all(self) -> None:
        for proc in reversed(self.procs):
            try:
                self.stop(proc)
            except subprocess.TimeoutExpired:  # unkillable (D state): go on with the others
                pass

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()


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
