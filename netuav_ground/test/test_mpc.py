"""Tests of the joint MPC (eq. 5) against independently built oracles."""

import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from netuav_ground.mpc import JointMPC, MPCConfig
from netuav_ground.planning_model import PlanningModel

TIGHT = dict(eps_abs=1e-7, eps_rel=1e-7, max_iter=20000)


def _held(plan, horizon):
    """Inputs u(k..k+Np-1) with the last planned input held (test's own loop)."""
    nu = plan.shape[0]
    return np.array([plan[min(t, nu - 1)] for t in range(horizon)])


def _rollout(x0, plan, horizon, v):
    xs, x = [], np.array(x0, dtype=float)
    for u in _held(plan, horizon):
        x = x + v * u
        xs.append(x.copy())
    return np.array(xs)


def _cost(x0, ref, u_prev, plan, q, r, v):
    """Eq. 5 cost written out with loops."""
    horizon = ref.shape[0]
    xs = _rollout(x0, plan, horizon, v)
    j = 0.0
    for i in range(horizon):
        for n in range(x0.shape[0]):
            j += q * np.sum((xs[i, n] - ref[i, n]) ** 2)
    prev = u_prev
    for k in range(plan.shape[0]):
        j += r * np.sum((plan[k] - prev) ** 2)
        prev = plan[k]
    return j


def _closed_form(x0, ref, u_prev, nu, q, r, v):
    """Unconstrained minimiser from normal equations built with loops.

    Decision ordering (test's own): z[(j * N + n) * 2 + a] = u_{n,a}(k+j).
    """
    horizon, n_uav = ref.shape[0], x0.shape[0]
    nz = nu * n_uav * 2
    rows_g, rhs_g, rows_d, rhs_d = [], [], [], []
    for i in range(horizon):  # x(k+i+1) = x0 + v sum_{t<=i} u(min(t, nu-1))
        for n in range(n_uav):
            for a in range(2):
                row = np.zeros(nz)
                for t in range(i + 1):
                    row[(min(t, nu - 1) * n_uav + n) * 2 + a] += v
                rows_g.append(row)
                rhs_g.append(ref[i, n, a] - x0[n, a])
    for jj in range(nu):
        for n in range(n_uav):
            for a in range(2):
                row = np.zeros(nz)
                row[(jj * n_uav + n) * 2 + a] = 1.0
                if jj > 0:
                    row[((jj - 1) * n_uav + n) * 2 + a] = -1.0
                rows_d.append(row)
                rhs_d.append(u_prev[n, a] if jj == 0 else 0.0)
    g, d = np.array(rows_g), np.array(rows_d)
    lhs = q * g.T @ g + r * d.T @ d
    rhs = q * g.T @ np.array(rhs_g) + r * d.T @ np.array(rhs_d)
    return np.linalg.solve(lhs, rhs).reshape(nu, n_uav, 2)


@pytest.mark.parametrize(
    "n_uav, horizon, nu", [(1, 3, 3), (1, 5, 2), (2, 4, 4), (2, 5, 1), (2, 5, 3)]
)
def test_unconstrained_matches_closed_form(n_uav, horizon, nu):
    rng = np.random.default_rng(horizon * 10 + nu)
    model = PlanningModel(v=0.3)
    cfg = MPCConfig(
        n_uav=n_uav,
        horizon=horizon,
        control_horizon=nu,
        q_weight=2.0,
        r_weight=0.5,
        state_bound=1e3,
        input_bound=1e3,
        model=model,
        **TIGHT,
    )
    x0 = rng.uniform(-1, 1, (n_uav, 2))
    ref = rng.uniform(-2, 2, (horizon, n_uav, 2))
    u_prev = rng.uniform(-1, 1, (n_uav, 2))
    mpc = JointMPC(cfg)
    plan = mpc.solve(x0, ref, u_prev)
    assert plan.shape == (nu, n_uav, 2)
    assert mpc.status == "solved" and not mpc.used_fallback
    expected = _closed_form(x0, ref, u_prev, nu, 2.0, 0.5, 0.3)
    np.testing.assert_allclose(plan, expected, atol=1e-3)


def test_constraints_hold_along_prediction():
    rng = np.random.default_rng(1)
    cfg = MPCConfig(
        n_uav=3,
        horizon=20,
        control_horizon=8,
        state_bound=2.0,
        increment_bound=0.1,
        model=PlanningModel(v=0.2),
    )
    mpc = JointMPC(cfg)
    x0 = np.array([[1.9, -1.8], [0.0, 0.0], [-1.5, 1.99]])
    u_prev = rng.uniform(-1, 1, (3, 2))
    ref = np.tile(np.array([[15.0, -15.0], [-15.0, 0.0], [-15.0, 15.0]]), (20, 1, 1))
    for _ in range(5):
        plan = mpc.solve(x0, ref, u_prev)
        assert mpc.status in ("solved", "solved inaccurate")
        assert np.all(np.abs(plan) <= 1.0 + 1e-9)
        assert np.all(np.abs(_rollout(x0, plan, 20, 0.2)) <= 2.0 + 1e-3)
        steps = np.diff(np.concatenate([u_prev[None], plan]), axis=0)
        assert np.all(np.abs(steps) <= 0.1 + 1e-3)
        x0, u_prev = np.clip(x0 + 0.2 * plan[0], -2, 2), plan[0]


def test_brute_force_single_input():
    # Nu = 1, N = 1: the plan is one 2-D input; grid search the feasible box.
    q, r, v, horizon = 400.0, 10.0, 0.05, 5
    cfg = MPCConfig(
        n_uav=1,
        horizon=horizon,
        control_horizon=1,
        q_weight=q,
        r_weight=r,
        state_bound=1.0,
        model=PlanningModel(v=v),
        **TIGHT,
    )
    x0, u_prev = np.array([[0.9, -0.2]]), np.array([[0.3, 0.1]])
    ref = np.tile(np.array([[3.0, -3.0]]), (horizon, 1, 1))
    plan = JointMPC(cfg).solve(x0, ref, u_prev)
    grid = np.linspace(-1.0, 1.0, 2001)
    best = np.inf
    for a, b in itertools.product(grid[::20], grid[::20]):
        cand = np.array([[[a, b]]])
        if np.all(np.abs(_rollout(x0, cand, horizon, v)) <= 1.0):
            best = min(best, _cost(x0, ref, u_prev, cand, q, r, v))
    # refine around the coarse optimum with the fine grid, per axis (cost is separable)
    costs = []
    for a in grid:
        cand = np.array([[[a, plan[0, 0, 1]]]])
        if np.all(np.abs(_rollout(x0, cand, horizon, v)) <= 1.0):
            costs.append(_cost(x0, ref, u_prev, cand, q, r, v))
    best = min(best, min(costs))
    got = _cost(x0, ref, u_prev, plan, q, r, v)
    assert got == pytest.approx(best, rel=1e-4)
    assert plan[0, 0, 0] == pytest.approx(0.4, abs=1e-4)  # state bound active: 0.9 + 5 v u <= 1
    assert plan[0, 0, 1] == pytest.approx(-1.0, abs=1e-6)  # input bound active


def test_shapes_and_nan_raise_before_solver():
    mpc = JointMPC(MPCConfig(n_uav=2, horizon=4, control_horizon=2))
    good = (np.zeros((2, 2)), np.zeros((4, 2, 2)), np.zeros((2, 2)))
    for idx, bad in [(0, np.zeros((3, 2))), (1, np.zeros((3, 2, 2))), (2, np.zeros(2))]:
        args = list(good)
        args[idx] = bad
        with pytest.raises(ValueError, match="shape"):
            mpc.solve(*args)
    for idx in range(3):
        args = [a.copy() for a in good]
        args[idx].flat[0] = np.nan
        with pytest.raises(ValueError, match="finite"):
            mpc.solve(*args)
    assert mpc.status == "not solved"


@pytest.mark.parametrize(
    "kwargs, msg",
    [
        ({"horizon": 0}, "horizon must be"),
        ({"horizon": 5, "control_horizon": 6}, r"control_horizon must be .*\[1, horizon"),
        ({"control_horizon": 0}, "control_horizon"),
        ({"q_weight": -1.0}, "q_weight"),
        ({"input_bound": float("nan")}, "input_bound"),
        ({"increment_bound": 0.0}, "increment_bound"),
        ({"n_uav": 0}, "n_uav"),
    ],
)
def test_config_validation(kwargs, msg):
    with pytest.raises(ValueError, match=msg):
        MPCConfig(**kwargs)


def test_fallback_without_previous_plan_holds_clipped_u_prev():
    cfg = MPCConfig(
        n_uav=2,
        horizon=10,
        control_horizon=4,
        max_iter=1,
        check_termination=1,
        eps_abs=1e-10,
        eps_rel=1e-10,
    )
    mpc = JointMPC(cfg)
    u_prev = np.array([[0.5, 3.0], [-2.0, 0.1]])
    plan = mpc.solve(np.zeros((2, 2)), np.full((10, 2, 2), 5.0), u_prev)
    assert mpc.used_fallback and mpc.status not in ("solved", "solved inaccurate")
    np.testing.assert_array_equal(plan, np.tile(np.clip(u_prev, -1, 1), (4, 1, 1)))


def test_fallback_shifts_previous_plan_on_nan_solution(monkeypatch):
    mpc = JointMPC(MPCConfig(n_uav=2, horizon=10, control_horizon=5))
    x0, ref, u_prev = np.zeros((2, 2)), np.full((10, 2, 2), 1.0), np.zeros((2, 2))
    first = mpc.solve(x0, ref, u_prev)
    assert not mpc.used_fallback
    fake = SimpleNamespace(
        x=np.full(20, np.nan),
        y=np.full(mpc._l.size, np.nan),
        info=SimpleNamespace(status="solved", iter=3),
    )
    monkeypatch.setattr(mpc._prob, "solve", lambda raise_error=False: fake)
    second = mpc.solve(x0, ref, first[0])
    assert mpc.used_fallback and np.isfinite(second).all()
    np.testing.assert_array_equal(second, np.concatenate([first[1:], first[-1:]]))
    third = mpc.solve(x0, ref, second[0])
    np.testing.assert_array_equal(third, np.concatenate([second[1:], second[-1:]]))
    monkeypatch.undo()
    fourth = mpc.solve(x0, ref, third[0])  # recovers once the solver works again
    assert not mpc.used_fallback and np.isfinite(fourth).all()


def test_state_outside_bounds_does_not_explode():
    x0 = np.array([[50.0, -50.0], [0.0, 10.5]])
    mpc = JointMPC(MPCConfig(n_uav=2))
    plan = mpc.solve(x0, np.zeros((20, 2, 2)), np.ones((2, 2)))
    assert np.isfinite(plan).all() and np.all(np.abs(plan) <= 1.0)
    assert not mpc.used_fallback  # x0 is projected onto the box, so the QP stays feasible
    assert mpc.solve_time_s > 0.0 and mpc.iterations > 0
    # With an increment bound, leaving the box edge at full speed is infeasible:
    # the failure policy must still give a finite, bounded plan.
    mpc = JointMPC(MPCConfig(n_uav=2, increment_bound=0.2))
    plan = mpc.solve(x0, np.zeros((20, 2, 2)), np.ones((2, 2)))
    assert np.isfinite(plan).all() and np.all(np.abs(plan) <= 1.0)


def test_warm_start_needs_fewer_iterations():
    cfg = MPCConfig(n_uav=2, check_termination=1)
    x0 = np.array([[0.0, 0.0], [1.0, -1.0]])
    ref = np.tile(np.array([2.0, -2.0]), (20, 2, 1))
    mpc = JointMPC(cfg)
    mpc.solve(x0, ref, np.zeros((2, 2)))
    cold_iters = mpc.iterations
    plan = mpc.solve(x0, ref, np.zeros((2, 2)))  # same data, warm
    assert mpc.iterations < cold_iters
    # closed loop: warm step k+1 vs a fresh solver on the identical problem
    warm_total = cold_total = 0
    u_prev = plan[0]
    for _ in range(20):
        x0 = x0 + 0.05 * u_prev
        plan = mpc.solve(x0, ref, u_prev)
        warm_total += mpc.iterations
        fresh = JointMPC(cfg)
        fresh.solve(x0, ref, u_prev)
        cold_total += fresh.iterations
        u_prev = plan[0]
    assert warm_total < cold_total


def test_sigint_during_a_solve_reaches_the_process_handler():
    """OSQP takes a SIGINT that arrives while it solves; the MPC raises it again (a node's stop is not lost).

    The problem cannot converge (tolerance 1e-15), so the solve is still
    running when the signal is sent 0.3 s in; the handler installed here, not
    OSQP's, must have run once by the time ``solve`` returns.
    """
    import os
    import signal
    import threading

    mpc = JointMPC(MPCConfig(n_uav=50, eps_abs=1e-15, eps_rel=1e-15, max_iter=20_000, check_termination=1))
    received: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, _frame: received.append(signum))
    try:
        sender = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
        sender.start()
        rng = np.random.default_rng(3)
        plan = mpc.solve(rng.normal(size=(50, 2)), rng.normal(size=(20, 50, 2)), np.zeros((50, 2)))
        sender.join()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert mpc.status == "interrupted"
    assert received == [signal.SIGINT]
    assert mpc.used_fallback and np.all(np.isfinite(plan))
