"""Shared helpers of the benchmark harness: statistics, machine description, processes, DDS domains."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Sequence
from contextlib import redirect_stdout
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
BENCH_DIR = Path(__file__).resolve().parent

# Processes and DDS domains are handled as in the tests, by the same code.
sys.path.insert(0, str(REPO / "tests"))
from support.domains import claim_domain as _claim_domain  # noqa: E402
from support.processes import ProcessGroup as Processes  # noqa: E402,F401 - re-exported
from support.processes import ros2_run_command, ros_env  # noqa: E402,F401 - re-exported

# The benchmark claims its DDS domains from 160..175 with the tests' lock files,
# so a benchmark and a test run never hold the same domain at once.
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


def highest_lossless_rate(phases: Sequence[dict[str, Any]]) -> float:
    """Highest offered rate of a ramp with nothing lost at it and every lower rate.

    Each phase has ``offered``, ``achieved`` (rates, msg/s) and ``lost``; where
    the generator fell short of the offer, what it achieved counts instead.
    """
    ok = 0.0
    for ph in phases:
        if ph["lost"] != 0:
            break
        ok = ph["offered"] if ph["achieved"] >= 0.95 * ph["offered"] else ph["achieved"]
    return ok


def timed(fn, *args: Any) -> float:
    t = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t


def source_commit() -> str:
    """``git describe --always --dirty`` of the checkout the bench runs from ('unknown' outside git)."""
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=Path(__file__).resolve().parent,
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"


def machine_info() -> dict[str, Any]:
    """When and on what: date (UTC), commit, CPU, cores, load, Python, numpy BLAS, osqp/scipy/cvxpy versions."""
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
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "commit": source_commit(),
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


def claim_domain() -> contextlib.AbstractContextManager[int]:
    """A ROS_DOMAIN_ID in DOMAIN_RANGE of the benchmark's own (lock files shared with the tests)."""
    return _claim_domain(*DOMAIN_RANGE)


def python_command(script: str, *args: str) -> list[str]:
    return [sys.executable, str(BENCH_DIR / script), *args]


def read_json_lines(text: str) -> list[dict[str, Any]]:
    """The JSON objects of the lines of ``text`` that hold one (other lines are skipped)."""
    out = []
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("{"):
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                pass
    return out
