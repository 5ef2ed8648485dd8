"""LS-SVR benchmark: online update (one add + one prune at the budget), predict, batch refit.

Data: 2-D inputs uniform in [-3, 3]^2, two outputs ``sin(x0) cos(x1)`` and
``0.1 x0 x1`` plus noise (the ground station learns a 2-D residual from a
few features).  The online learner at budget B is built from B samples
with ``OnlineLSSVR.from_state`` (one exact refit), then fed fresh samples
one at a time: each ``partial_fit`` of one sample on the full learner is one
fused add + prune (eq. 9-10).  Updates where the new sample itself is the
least important (nothing to do) are timed too, they are part of the
per-sample cost; ``lssvr.update_pruned_ms`` counts only the updates that
replaced a stored sample.  The floor is one numpy ``M @ v`` with a
(3001 x 3001) float64 matrix (the inverse's size at B = 3000), timed in
the same run.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from netuav_ground.lssvr import LSSVR, OnlineLSSVR

from .common import figure

BUDGETS = (500, 1000, 3000, 5000)
BUDGETS_QUICK = (500, 1000, 3000)


def _data(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    x = rng.uniform(-3, 3, size=(n, 2))
    y = np.stack([np.sin(x[:, 0]) * np.cos(x[:, 1]), 0.1 * x[:, 0] * x[:, 1]], axis=1)
    return x, y + 0.05 * rng.standard_normal(y.shape)


def _matvec_floor(reps: int) -> list[float]:
    rng = np.random.default_rng(0)
    m = rng.standard_normal((3001, 3001))
    v = rng.standard_normal(3001)
    m @ v
    out = []
    for _ in range(reps):
        t = time.perf_counter()
        m @ v
        out.append((time.perf_counter() - t) * 1e3)
    return out


def _fill_times(rng: np.random.Generator, budget: int) -> list[float]:
    """Per-sample cost of filling an empty budget-``budget`` learner one sample at a time (eq. 9)."""
    online = OnlineLSSVR(c=10.0, length_scale=1.0, budget=budget)
    xs, ys = _data(rng, budget)
    out = []
    for i in range(budget):
        t = time.perf_counter()
        online.partial_fit(xs[i], ys[i])
        out.append((time.perf_counter() - t) * 1e3)
    return out


def run(quick: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    rng = np.random.default_rng(42)
    n_updates = 20 if quick else 300
    refit_reps = 1 if quick else 3
    budgets = BUDGETS_QUICK if quick else BUDGETS
    floor = _matvec_floor(50 if quick else 300)
    for b in BUDGETS:
        if b not in budgets:
            for name in ("update_ms", "update_pruned_ms", "predict_ms", "batch_refit_ms"):
                out[f"lssvr.{name}.b{b}"] = {"median": None, "p99": None, "n": 0, "unit": "ms",
                                            "reason": "skipped in --quick (filling 5000 samples takes seconds)"}
            continue
        x, y = _data(rng, b)
        refit = []
        batch = LSSVR(c=10.0, length_scale=1.0)
        for _ in range(refit_reps):
            t = time.perf_counter()
            batch.fit(x, y)
            refit.append((time.perf_counter() - t) * 1e3)
        state = {"c": 10.0, "length_scale": 1.0, "budget": b, "refresh_interval": 10000, "residual_tol": 1e-8,
                 "support_X": x, "support_Y": y, "one_d": False}
        online = OnlineLSSVR.from_state(state)
        xs, ys = _data(rng, n_updates + 5)
        for i in range(5):  # first updates switch the inverse to its one-triangle form
            online.partial_fit(xs[i], ys[i])
        upd, pruned = [], []
        for i in range(5, n_updates + 5):
            t = time.perf_counter()
            online.partial_fit(xs[i], ys[i])
            dt = (time.perf_counter() - t) * 1e3
            upd.append(dt)
            if online.last_removed is not None and online.last_removed >= 0:
                pruned.append(dt)
        pred = []
        xq, _ = _data(rng, 200 if not quick else 50)
        for q in xq:
            t = time.perf_counter()
            online.predict(q)
            pred.append((time.perf_counter() - t) * 1e3)
        out[f"lssvr.update_ms.b{b}"] = figure(upd, "ms", refreshes=online.refresh_count - 1)
        out[f"lssvr.update_pruned_ms.b{b}"] = figure(pruned, "ms", fraction=len(pruned) / len(upd))
        out[f"lssvr.predict_ms.b{b}"] = figure(pred, "ms", note="one query point, OnlineLSSVR.predict")
        out[f"lssvr.batch_refit_ms.b{b}"] = figure(refit, "ms", note="LSSVR.fit on B samples, 2 outputs")
        if b == 3000:
            if quick:
                out["lssvr.grow_ms.b3000"] = {"median": None, "p99": None, "n": 0, "unit": "ms",
                                              "reason": "skipped in --quick (filling 3000 samples takes seconds)"}
            else:
                fill = _fill_times(rng, b)
                out["lssvr.grow_ms.b3000"] = figure(fill, "ms", total_s=float(np.sum(fill)) / 1e3,
                                                    note="one partial_fit per sample from 0 to 3000 samples")
            fm = float(np.median(floor))
            out["lssvr.matvec_floor_ms.3001"] = figure(floor, "ms")
            out["lssvr.floor_ratio.b3000"] = {"median": float(np.median(upd)) / fm,
                                              "p99": float(np.percentile(upd, 99)) / float(np.percentile(floor, 99)),
                                              "n": len(upd), "unit": "x",
                                              "note": "update median / matvec median (p99: p99 / p99)"}
            out["lssvr.refit_over_update.b3000"] = {"median": float(np.median(refit) / np.median(upd)),
                                                    "p99": float(np.median(refit) / np.percentile(upd, 99)),
                                                    "n": len(upd), "unit": "x",
                                                    "note": "batch refit median / update median (p99: / update p99)"}
    return out
