"""The figures' metrics of a series: settling time and overshoot (Fig. 1), recovery after a switch (Fig. 4)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .config import PAPER_LEVEL_M

__all__ = ["settling_time", "overshoot", "recovery_iterations", "back_under_level"]


def settling_time(times: np.ndarray, distance: np.ndarray, tolerance: float) -> float:
    """First time after which ``distance`` stays within ``tolerance``.

    Parameters
    ----------
    times : np.ndarray, shape (K,)
    distance : np.ndarray, shape (K,)
    tolerance : float

    Returns
    -------
    float
        ``times[0]`` if always within, NaN if the last sample is outside
        (it never settles within the series).
    """
    t = np.asarray(times, dtype=float)
    d = np.asarray(distance, dtype=float)
    if t.shape != d.shape or t.ndim != 1 or t.size == 0:
        raise ValueError(f"times and distance must be 1-D of one length, got {t.shape} and {d.shape}")
    outside = np.flatnonzero(~(d <= tolerance))
    if outside.size == 0:
        return float(t[0])
    last = int(outside[-1])
    return math.nan if last == t.size - 1 else float(t[last + 1])


def overshoot(xy: np.ndarray, start: Sequence[float], target: Sequence[float]) -> float:
    """Largest projection past ``target`` along the step direction, over ticks and UAVs.

    Parameters
    ----------
    xy : np.ndarray, shape (K, N, 2) or (K, 2)
    start, target : sequence of 2 floats

    Returns
    -------
    float
        >= 0, m.
    """
    s, g = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
    direction = g - s
    norm = float(np.linalg.norm(direction))
    if norm == 0.0:
        raise ValueError("start and target coincide: the step direction is undefined")
    proj = (np.asarray(xy, dtype=float) - g) @ (direction / norm)
    return max(0.0, float(np.max(proj)))


def recovery_iterations(errors: Sequence[float], switch_index: int, window: int = 3,
                        level: float | None = None) -> tuple[int, bool, float]:
    """Post-switch iterations above the pre-switch level before the first one back under it.

    Parameters
    ----------
    errors : sequence of float
        Training error per iteration.
    switch_index : int
        Index of the first iteration after the switch.
    window : int
        Pre-switch iterations whose maximum is the level.
    level : float, optional
        Use this level instead (e.g. the steady training error of a learner
        trained only at the new delay).

    Returns
    -------
    (int, bool, float)
        The count, whether it got back (else the count is censored at the
        number of post-switch iterations), and the level.
    """
    e = np.asarray(errors, dtype=float)
    if not 1 <= window <= switch_index < e.size:
        raise ValueError(f"need 1 <= window <= switch_index < len(errors), got {window}, {switch_index}, {e.size}")
    if level is None:
        level = float(np.max(e[switch_index - window: switch_index]))
    for j, value in enumerate(e[switch_index:]):
        if value <= level:
            return j, True, level
    return int(e.size - switch_index), False, level


def back_under_level(errors: Sequence[float], switch_index: int, level: float = PAPER_LEVEL_M) -> tuple[int, bool]:
    """First post-switch iteration (0-based) from which every training error stays under ``level``.

    Returns
    -------
    (int, bool)
        The iteration and whether it got there; censored at the number of
        post-switch iterations (and False) if the last iteration is not under.
    """
    post = np.asarray(errors, dtype=float)[switch_index:]
    if post.size == 0:
        raise ValueError("no post-switch iterations")
    above = np.flatnonzero(~(post < level))
    if above.size == 0:
        return 0, True
    last = int(above[-1])
    return (int(post.size), False) if last == post.size - 1 else (last + 1, True)
