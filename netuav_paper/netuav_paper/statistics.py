"""Statistics over seeds for the reproduction: means, t intervals, gap closed.

Every experiment is run once per seed; the modes compared within one seed
see the same delay realisations (common random numbers), so differences and
ratios are formed per seed first and summarised over seeds afterwards.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats

__all__ = ["mean_std", "mean_ci", "gap_closed", "GAP_DENOMINATOR_FLOOR_M"]

#: Below this linear-minus-oracle difference (m) the gap closed of a seed is
#: undefined (NaN): there is no gap to close, and the ratio would be noise.
GAP_DENOMINATOR_FLOOR_M = 1e-3


def mean_std(values: Sequence[float]) -> dict[str, float | int]:
    """``{"mean", "std", "n"}`` over seeds; std is the sample std (ddof=1), 0 for n = 1."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        raise ValueError("mean_std of no values")
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0, "n": int(v.size)}


def mean_ci(values: Sequence[float], level: float = 0.95) -> dict[str, object]:
    """:func:`mean_std` plus ``ci95``: the Student-t interval of the mean over the finite values.

    NaN values (an undefined per-seed quantity) are left out and counted in
    ``n_undefined``; with fewer than two finite values the interval is the
    mean itself repeated (no spread can be estimated).
    """
    v = np.asarray(values, dtype=float)
    finite = v[np.isfinite(v)]
    if finite.size == 0:
        return {"mean": math.nan, "std": math.nan, "n": 0, "ci95": [math.nan, math.nan],
                "n_undefined": int(v.size)}
    out: dict[str, object] = dict(mean_std(finite))
    mean, std, n = float(finite.mean()), float(out["std"]), int(finite.size)  # type: ignore[arg-type]
    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * std / math.sqrt(n) if n > 1 else 0.0
    out["ci95"] = [mean - half, mean + half]
    if finite.size < v.size:
        out["n_undefined"] = int(v.size - finite.size)
    return out


def gap_closed(e_linear: float, e_mode: float, e_oracle: float) -> float:
    """``(e_linear - e_mode) / (e_linear - e_oracle)`` of one seed: 0 is linear, 1 the oracle bound.

    NaN when the linear compensation is within :data:`GAP_DENOMINATOR_FLOOR_M`
    of the oracle (nothing to close).
    """
    gap = e_linear - e_oracle
    if not gap > GAP_DENOMINATOR_FLOOR_M:
        return math.nan
    return (e_linear - e_mode) / gap
