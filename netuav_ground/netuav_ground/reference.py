"""Reference trajectories r(k) for the joint MPC: step, waypoints, or a file.

Every reference gives the same planar target to every UAV (the paper's
collaborative tracking task: all UAVs track one reference at the same time).
Times are seconds since the start of the run.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Reference", "StepReference", "WaypointReference", "reference_from_spec", "load_waypoint_file"]


class Reference:
    """A planar reference r(t) shared by all UAVs."""

    def at(self, t: float) -> np.ndarray:
        """Reference position (2,) at time ``t`` seconds, m."""
        raise NotImplementedError

    def horizon(self, t: float, steps: int, period: float, n_uav: int) -> np.ndarray:
        """r(k+1) .. r(k+steps) for every UAV, shape (steps, n_uav, 2)."""
        points = np.array([self.at(t + (i + 1) * period) for i in range(steps)])
        return np.repeat(points[:, None, :], n_uav, axis=1)

    def describe(self) -> dict:
        """JSON-able description for reports."""
        raise NotImplementedError


def _finite_point(name: str, value: Sequence[float]) -> tuple[float, float]:
    if len(value) != 2 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in value):
        raise ValueError(f"{name} must be two finite numbers [x, y] in m, got {value!r}")
    return float(value[0]), float(value[1])


@dataclass(frozen=True)
class StepReference(Reference):
    """A constant target from t = 0 on (the paper's step to (2, -2))."""

    target: tuple[float, float] = (2.0, -2.0)

    def __post_init__(self) -> None:
        _finite_point("reference.target", self.target)

    def at(self, t: float) -> np.ndarray:
        return np.array(self.target, dtype=float)

    def horizon(self, t: float, steps: int, period: float, n_uav: int) -> np.ndarray:
        return np.broadcast_to(np.array(self.target, dtype=float), (steps, n_uav, 2)).copy()

    def describe(self) -> dict:
        return {"type": "step", "target": list(self.target)}


@dataclass(frozen=True)
class WaypointReference(Reference):
    """Piecewise-constant waypoints: waypoint i holds from times[i] on."""

    times: tuple[float, ...]
    points: tuple[tuple[float, float], ...]
    _time_array: np.ndarray = field(init=False, repr=False, compare=False)
    _point_array: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.times or len(self.times) != len(self.points):
            raise ValueError("reference.waypoints needs as many times as points, at least one")
        if any(not math.isfinite(t) for t in self.times) or list(self.times) != sorted(self.times):
            raise ValueError(f"reference.times must be finite and non-decreasing, got {list(self.times)}")
        for i, p in enumerate(self.points):
            _finite_point(f"reference.points[{i}]", p)
        # Arrays for the per-tick lookups (the MPC asks for a horizon every control step).
        object.__setattr__(self, "_time_array", np.asarray(self.times, dtype=float))
        object.__setattr__(self, "_point_array", np.asarray(self.points, dtype=float).reshape(-1, 2))

    def at(self, t: float) -> np.ndarray:
        index = int(np.searchsorted(self._time_array, t, side="right")) - 1
        return self._point_array[max(index, 0)].copy()

    def horizon(self, t: float, steps: int, period: float, n_uav: int) -> np.ndarray:
        times = t + np.arange(1, steps + 1) * period  # the same floats as t + (i + 1) * period
        index = np.maximum(np.searchsorted(self._time_array, times, side="right") - 1, 0)
        return np.repeat(self._point_array[index][:, None, :], n_uav, axis=1)

    def describe(self) -> dict:
        return {"type": "waypoints", "times": list(self.times), "points": [list(p) for p in self.points]}


def load_waypoint_file(path: str | Path) -> WaypointReference:
    """Read waypoints from a CSV file with the header ``time_s,x,y``."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"reference.file: no such file {path}")
    times: list[float] = []
    points: list[tuple[float, float]] = []
    with path.open(newline="") as handle:
        rows = [r for r in csv.reader(handle) if r and not r[0].lstrip().startswith("#")]
    if not rows or [c.strip() for c in rows[0]] != ["time_s", "x", "y"]:
        raise ValueError(f"reference.file {path}: the first row must be the header time_s,x,y")
    for line, row in enumerate(rows[1:], start=2):
        try:
            t, x, y = (float(c) for c in row)
        except ValueError as exc:
            raise ValueError(f"reference.file {path}, row {line}: three numbers expected, got {row}") from exc
        times.append(t)
        points.append((x, y))
    return WaypointReference(tuple(times), tuple(points))


def reference_from_spec(kind: str, target: Sequence[float] = (2.0, -2.0),
                        times: Sequence[float] = (), points: Sequence[float] = (),
                        file: str = "") -> Reference:
    """Build a reference from flat parameters (as ROS parameters carry them).

    Parameters
    ----------
    kind : str
        ``"step"``, ``"waypoints"`` or ``"file"``.
    target : sequence of float
        [x, y] of the step, m.
    times : sequence of float
        Waypoint start times, s.
    points : sequence of float
        Waypoints flattened as [x0, y0, x1, y1, ...], m.
    file : str
        CSV file with the header ``time_s,x,y`` (kind ``"file"``).
    """
    if kind == "step":
        return StepReference(_finite_point("reference.target", list(target)))
    if kind == "waypoints":
        if len(points) != 2 * len(times):
            raise ValueError(
                f"reference.points must hold 2 numbers per waypoint time ({len(times)} times), got {len(points)}")
        pairs = tuple((float(points[2 * i]), float(points[2 * i + 1])) for i in range(len(times)))
        return WaypointReference(tuple(float(t) for t in times), pairs)
    if kind == "file":
        return load_waypoint_file(file)
    raise ValueError(f"reference.type must be one of step, waypoints, file; got {kind!r}")
