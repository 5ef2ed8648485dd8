"""MPC benchmark: JointMPC.solve wall time and OSQP iterations against N, and cvxpy for comparison.

Closed-loop-like sequence: every UAV starts at its own offset and tracks a
circle of radius 2 m (period 20 s, 10 Hz) around it (centres on a 1.5 m
grid); after each solve the
plan's first input is applied to the planning model (x <- x + v u), so each
solve is warm-started from the previous one, as in the ground station.  The
timed call is ``JointMPC.solve`` (input checks, the Python-side vector
updates, the warm start, OSQP and the plan extraction).  The first
``WARMUP`` steps (cold start, first transient) are not timed.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from netuav_ground.mpc import JointMPC, MPCConfig, condensed_blocks

from .common import figure, null_figure

NS = (1, 2, 4, 8, 16, 32, 50)
WARMUP = 5


def _offsets(n: int) -> np.ndarray:
    """UAV i's circle centre: a 1.5 m grid, 8 per row, inside the 10 m state box."""
    i = np.arange(n)
    return np.stack([(i % 8 - 3.5) * 1.5, (i // 8 - 3) * 1.5], axis=1)


def _reference(n: int, k: int, np_: int, period: float = 0.1) -> np.ndarray:
    offsets = _offsets(n)
    t = (k + 1 + np.arange(np_)) * period
    w = 2 * np.pi / 20.0
    circle = 2.0 * np.stack([np.cos(w * t), np.sin(w * t)], axis=1)  # (Np, 2)
    return offsets[None, :, :] + circle[:, None, :]


def _closed_loop(solve, n: int, steps: int, np_: int, v: float) -> tuple[list[float], list[int]]:
    x = _offsets(n)
    u_prev = np.zeros((n, 2))
    times, iters = [], []
    refs = [_reference(n, k, np_) for k in range(steps)]
    for k in range(steps):
        t0 = time.perf_counter()
        plan, it = solve(x, refs[k], u_prev)
        dt = time.perf_counter() - t0
        if k >= WARMUP:
            times.append(dt * 1e3)
            iters.append(it)
        u_prev = plan[0]
        x = x + v * u_prev
    return times, iters


def bench_ours(n: int, steps: int, repeats: int) -> tuple[list[float], list[int]]:
    times: list[float] = []
    iters: list[int] = []
    for _ in range(repeats):
        mpc = JointMPC(MPCConfig(n_uav=n))

        def solve(x, ref, up, mpc=mpc):
            plan = mpc.solve(x, ref, up)
            return plan, mpc.iterations

        t, i = _closed_loop(solve, n, steps, mpc.config.horizon, mpc.config.model.v)
        times += t
        iters += i
    return times, iters


def _cvxpy_solver(n: int, rebuild: bool):
    """The same eq. 5 problem through cvxpy (inputs u as variables, OSQP as solver)."""
    import cvxpy as cp

    cfg = MPCConfig(n_uav=n)
    np_, nu, v = cfg.horizon, cfg.control_horizon, cfg.model.v
    s, d = condensed_blocks(np_, nu)
    pairs = 2 * n
    e0 = np.zeros((nu, 1))
    e0[0] = 1.0
    opts = dict(solver=cp.OSQP, warm_start=True, eps_abs=cfg.eps_abs, eps_rel=cfg.eps_rel,
                max_iter=cfg.max_iter, polish=False)

    def build():
        u = cp.Variable((nu, pairs))
        x0 = cp.Parameter(pairs)
        ref = cp.Parameter((np_, pairs))
        up = cp.Parameter(pairs)
        x = np.ones((np_, 1)) @ cp.reshape(x0, (1, pairs), order="C") + v * (s @ u)
        du = d @ u - e0 @ cp.reshape(up, (1, pairs), order="C")
        cost = 0.5 * cfg.q_weight * cp.sum_squares(x - ref) + 0.5 * cfg.r_weight * cp.sum_squares(du)
        cons = [cp.abs(u) <= cfg.input_bound, cp.abs(x) <= cfg.state_bound]
        return cp.Problem(cp.Minimize(cost), cons), u, x0, ref, up

    state: dict[str, Any] = {}
    if not rebuild:
        state["p"] = build()

    def solve(xs, refs, ups):
        prob, u, x0, ref, up = build() if rebuild else state["p"]
        x0.value = xs.ravel()
        ref.value = refs.reshape(np_, pairs)
        up.value = ups.ravel()
        prob.solve(**opts)
        plan = np.clip(np.asarray(u.value), -cfg.input_bound, cfg.input_bound).reshape(nu, n, 2)
        it = prob.solver_stats.num_iters if prob.solver_stats is not None else 0
        return plan, int(it or 0)

    return solve, cfg


def bench_cvxpy(n: int, steps: int, rebuild: bool) -> tuple[list[float], list[int]]:
    solve, cfg = _cvxpy_solver(n, rebuild)
    return _closed_loop(solve, n, steps, cfg.horizon, cfg.model.v)


def run(quick: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    steps, repeats = (40, 1) if quick else (200, 3)
    ours: dict[int, list[float]] = {}
    for n in NS:
        t, it = bench_ours(n, steps, repeats)
        ours[n] = t
        out[f"mpc.solve_ms.n{n}"] = figure(t, "ms", repeats=repeats, steps_per_repeat=steps - WARMUP)
        out[f"mpc.iterations.n{n}"] = figure(it, "iterations", mean=float(np.mean(it)))
    if 2 in ours and 50 in ours:
        r = np.median(ours[50]) / np.median(ours[2])
        out["mpc.scaling_ratio.n50_over_n2"] = {"median": float(r), "p99": float(r), "n": 1, "unit": "x",
                                                "note": "median(n50) / median(n2)"}
    try:
        import cvxpy  # noqa: F401
    except ImportError as exc:
        out["mpc.cvxpy_ratio"] = null_figure(f"cvxpy not installed: {exc}", unit="x")
        return out
    csteps = 30 if quick else 150
    ct, cit = bench_cvxpy(2, csteps, rebuild=False)
    mine = ours.get(2) or bench_ours(2, steps, 1)[0]
    ratio = float(np.median(ct) / np.median(mine))
    ratio99 = float(np.percentile(ct, 99) / np.percentile(mine, 99))
    out["mpc.cvxpy_ms.n2"] = figure(ct, "ms", how="cvxpy Problem built once with Parameters (x0, ref, u_prev), "
                                    "solved each step with solver=OSQP, warm_start=True, same eps, polish off")
    out["mpc.cvxpy_iterations.n2"] = figure(cit, "iterations")
    out["mpc.cvxpy_ratio"] = {"median": ratio, "p99": ratio99, "n": len(ct), "unit": "x",
                              "note": "cvxpy (Parameters, built once) / JointMPC, 2 UAVs; p99 is p99/p99"}
    rt, _ = bench_cvxpy(2, 10 if quick else 40, rebuild=True)
    out["mpc.cvxpy_rebuild_ratio"] = {"median": float(np.median(rt) / np.median(mine)),
                                      "p99": float(np.percentile(rt, 99) / np.percentile(mine, 99)),
                                      "n": len(rt), "unit": "x",
                                      "note": "cvxpy Problem rebuilt every step / JointMPC, 2 UAVs"}
    return out
