"""Shared helpers of the benchmark harness: statistics, machine description, processes, DDS domains."""

from __future__ import annotations

import fcntl
import io
import json
import math
import os
import platform
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, redirect_stdout
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
ROS2_RUN = REPO / "scripts" / "bin" / "ros2_run"
BENCH_DIR = Path(__file__).resolve().parent

# The benchmark's own DDS domains (the brief reserves 160..175 for it); locks
# are shared with tests/support/domains.py, so a test never takes one in use.
_LOCK_DIR = Path(os.environ.get("NETUAV_DOMAIN_LOCK_DIR", "/tmp/netuav-domain-locks"))
DOMAIN_RANGE = (160, 175)


def figure(samples: Sequence[float] | np.ndarray, unit: str, **extra: Any) -> dict[str, Any]:
    """A measured figure: median and p99 of ``samples`` (one per step or per repeated run)."""
    a = np.asarray([s for s in samples if s is not None and math.isfinite(s)], dtype=float)
    if a.size == 0:
        return null_figure("no finite samples", unit=unit, **extra)
    out: dict[str, Any] = {
        "median": float(np.median(a)),
        "p99": float(np.percentile(a, 99)),
        "min": float(a.min()),
        "max": float(a.max()),
        "n": int(a.size),
        "unit": unit,
    }
    out.update(extra)
    return out


def null_figure(reason: str, **extra: Any) -> dict[str, Any]:
    """A figure that was not measured, with the reason."""
    out: dict[str, Any] = {"median": None, "p99": None, "n": 0, "reason": reason}
    out.update(extra)
    return out


def timed(fn, *args: Any) -> float:
    t = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t


def machine_info() -> dict[str, Any]:
    """CPU, cores, load, Python, numpy BLAS, osqp/scipy/cvxpy versions."""
    import osqp
    import scipy

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    info: dict[str, Any] = {
        "cpu_model": cpu,
        "cores_logical": os.cpu_count(),
        "cores_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "load_average_at_start": list(os.getloadavg()),
        "platform": platform.platform(),
        "python": sys.version.split()[0] + " " + platform.python_implementation(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "osqp": getattr(osqp, "__version__", "unknown"),
        "rmw": os.environ.get("RMW_IMPLEMENTATION", ""),
    }
    try:
        import cvxpy

        info["cvxpy"] = cvxpy.__version__
    except ImportError:
        info["cvxpy"] = None
    info["blas"] = numpy_blas()
    return info


def numpy_blas() -> str:
    """The BLAS numpy uses: threadpoolctl if present, else numpy.show_config."""
    try:
        from threadpoolctl import threadpool_info

        libs = [f"{d.get('internal_api')} {d.get('version')} ({d.get('threading_layer')}, "
                f"{d.get('num_threads')} threads)" for d in threadpool_info() if d.get("user_api") == "blas"]
        if libs:
            return "; ".join(libs)
    except Exception:  # noqa: BLE001 - optional
        pass
    try:
        cfg = np.show_config(mode="dicts")
        blas = cfg.get("Build Dependencies", {}).get("blas", {})
        return f"{blas.get('name', '?')} {blas.get('version', '')} (numpy.show_config)".strip()
    except TypeError:  # older numpy: text only
        buf = io.StringIO()
        with redirect_stdout(buf):
            np.show_config()
        return buf.getvalue().strip().splitlines()[0] if buf.getvalue() else "unknown"


@contextmanager
def claim_domain() -> Iterator[int]:
    """A ROS_DOMAIN_ID in DOMAIN_RANGE no other holder uses (lock file per id)."""
    _LOCK_DIR.mkdir(parents=True, exist_ok=True)
    lo, hi = DOMAIN_RANGE
    span = hi - lo + 1
    start = os.getpid() % span
    for off in range(span):
        domain = lo + (start + off) % span
        handle = open(_LOCK_DIR / f"{domain}.lock", "w")  # noqa: SIM115
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        try:
            yield domain
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    raise RuntimeError(f"no free ROS domain id in {lo}..{hi}")


def ros_env(domain: int, **extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


def ros2_run_command(package: str, executable: str, args: Sequence[str] = ()) -> list[str]:
    if shutil.which("ros2"):
        return ["ros2", "run", package, executable, *args]
    return [str(ROS2_RUN), package, executable, *args]


class Processes:
    """Children in their own process groups; stopped (SIGINT, then SIGKILL) on exit."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, cmd: Sequence[str], env: dict[str, str], log: Path | None = None,
              stdout_pipe: bool = False) -> subprocess.Popen:
        if stdout_pipe:
            out: Any = subprocess.PIPE
        else:
            out = open(log, "w") if log else subprocess.DEVNULL  # noqa: SIM115
        proc = subprocess.Popen(list(cmd), env=env, stdout=out,
                                stderr=subprocess.STDOUT if not stdout_pipe else (open(log, "w") if log else None),
                                text=True, start_new_session=True)
        self.procs.append(proc)
        return proc

    def stop(self, proc: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 10.0) -> int | None:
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
            self.stop(proc)

    def __enter__(self) -> Processes:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()


def python_command(script: str, *args: str) -> list[str]:
    return [sys.executable, str(BENCH_DIR / script), *args]


def read_json_lines(text: str) -> list[dict[str, Any]]:
    out = []
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("{"):
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                pass
    return out
