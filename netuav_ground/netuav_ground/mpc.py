"""Joint model predictive control of N UAVs (paper eq. 5) on one OSQP problem.

Formulation
-----------
With ``A = I`` and ``B = v I`` the predicted states are affine in the inputs,
``x(k+i) = x(k) + v * sum_{t=0}^{i-1} u(k+t)``, so the states are eliminated
(condensed form).  Inputs beyond the control horizon are held at ``u(k+Nu-1)``.
The decision vector holds the ``Nu * N * 2`` input increments
``z_j = u(k+j) - u(k+j-1)`` (``u(k-1) = u_prev``), i.e. ``u = u_prev + T z``
with ``T`` lower-triangular ones: the ``R`` term becomes ``r I``, which
conditions the Hessian far better than optimising ``u`` directly and cut the
ADMM iteration counts severalfold in saturated manoeuvres.

The variables are ordered pair-major: ``z[p * Nu + j]`` with
``p = 2 * uav + axis``.  Every (UAV, axis) pair then has the same ``Nu x Nu``
Hessian block and the same constraint block, so ``P`` and ``A`` are
``kron(I, block)``; the problem is still one joint QP, as eq. 5 asks.

Cost (scaled by 1/2 relative to eq. 5, which does not change the minimiser)::

    J/2 = q/2 * sum_{i=1}^{Np} ||x(k+i) - r(k+i)||^2
        + r/2 * sum_{j=1}^{Nu} ||u(k+j-1) - u(k+j-2)||^2,   u(k-1) = u_prev

Constraints: ``|u| <= input_bound`` on all inputs, ``|x(k+i)| <= state_bound``
for the predicted states ``i = 1..Np`` (the current state is data, not a
decision), and optionally ``|Delta u| <= increment_bound``.
"""

from __future__ import annotations

import signal
import time
from dataclasses import dataclass, field

import numpy as np
import osqp
import scipy.sparse as sp

from netuav_common.arrays import finite_array
from netuav_common.validation import int_at_least, nonneg_float, positive_float

from .planning_model import PlanningModel

__all__ = ["MPCConfig", "MPCSolveError", "JointMPC", "condensed_blocks"]

_ACCEPTED_STATUS = ("solved", "solved inaccurate")
#: OSQP's status after a SIGINT during the solve, which its own handler took.
INTERRUPTED_STATUS = "interrupted"


class MPCSolveError(RuntimeError):
    """Raised when the MPC cannot be set up or produce any plan."""


@dataclass(frozen=True)
class MPCConfig:
    """Configuration of :class:`JointMPC`.

    Parameters
    ----------
    n_uav : int
        Number of UAVs ``N`` (>= 1).
    horizon : int
        Prediction horizon ``Np`` (>= 1).
    control_horizon : int
        Control horizon ``Nu`` in ``[1, horizon]``; inputs beyond it are held.
    q_weight : float
        ``Q = q I`` on the tracking error (> 0).
    r_weight : float
        ``R = r I`` on the input increments (>= 0).
    state_bound : float
        ``|x|, |y| <= state_bound`` on predicted states (> 0).
    input_bound : float
        ``|u_x|, |u_y| <= input_bound`` (> 0).
    increment_bound : float or None
        ``|Delta u| <= increment_bound`` if given (> 0), else unconstrained.
    model : PlanningModel
        Planning model (eq. 3).
    eps_abs, eps_rel : float
        OSQP tolerances (> 0).
    max_iter : int
        OSQP iteration limit (>= 1).
    check_termination : int
        OSQP termination-check interval in iterations (>= 1).
    adaptive_rho_interval : int
        Iterations between rho adaptations (>= 1). A fixed interval keeps the
        iteration count deterministic (OSQP's default ties it to wall time);
        a long one leaves warm-started solves, which converge quickly, at the
        tuned ``rho`` (adapting them measured slower).
    rho : float
        Initial ADMM step size (> 0).
    """

    n_uav: int = 2
    horizon: int = 20
    control_horizon: int = 20
    q_weight: float = 2.0
    r_weight: float = 10.0
    state_bound: float = 10.0
    input_bound: float = 1.0
    increment_bound: float | None = None
    model: PlanningModel = field(default_factory=PlanningModel)
    eps_abs: float = 1e-4
    eps_rel: float = 1e-4
    max_iter: int = 4000
    check_termination: int = 5
    adaptive_rho_interval: int = 100
    rho: float = 0.1

    def __post_init__(self) -> None:
        for name in ("n_uav", "horizon", "max_iter", "check_termination", "adaptive_rho_interval"):
            int_at_least(getattr(self, name), name, 1)
        if (
            not isinstance(self.control_horizon, int)
            or isinstance(self.control_horizon, bool)
            or not 1 <= self.control_horizon <= self.horizon
        ):
            raise ValueError(
                f"control_horizon must be an integer in [1, horizon={self.horizon}], "
                f"got {self.control_horizon!r}"
            )
        for name in ("q_weight", "state_bound", "input_bound", "eps_abs", "eps_rel", "rho"):
            positive_float(getattr(self, name), name)
        nonneg_float(self.r_weight, "r_weight")
        if self.increment_bound is not None:
            positive_float(self.increment_bound, "increment_bound")
        if not isinstance(self.model, PlanningModel):
            raise ValueError(f"model must be a PlanningModel, got {type(self.model).__name__}")


def condensed_blocks(horizon: int, control_horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-(UAV, axis) prediction and difference matrices.

    Returns ``S`` (Np x Nu) with ``x(k+i+1) = x(k) + v * (S @ u)[i]`` (held
    inputs accumulate in the last column) and ``D`` (Nu x Nu) with
    ``(D @ u)[j] = u(k+j) - u(k+j-1)`` except the ``u_prev`` term of row 0.
    """
    i = np.arange(horizon)[:, None]
    j = np.arange(control_horizon)[None, :]
    s = (j <= i).astype(float)
    # The last input is applied at steps Nu-1 .. i, i.e. i - Nu + 2 times.
    s[:, -1] = np.maximum(0, np.arange(horizon) - control_horizon + 2)
    d = np.eye(control_horizon) - np.eye(control_horizon, k=-1)
    return s, d


class JointMPC:
    """Joint MPC of ``N`` UAVs (eq. 5) solved as one sparse OSQP problem.

    The QP matrices are built and factorised once in ``__init__``; each
    :meth:`solve` only updates the linear cost and the bounds and warm-starts
    from the previous solution shifted by one step.

    Failure policy
    --------------
    * Malformed inputs (wrong shape, NaN/inf) raise ``ValueError`` before the
      solver is touched.
    * ``x0`` outside the state box is projected onto it before planning: the
      box is a hard constraint, and a state outside it would make the QP
      infeasible (the plan then steers back from the box edge).
    * ``u_prev`` outside the input box is clipped when used in the increment
      constraint, for the same reason (the cost uses the clipped value too).
      With an ``increment_bound``, a state on the box edge moving outward fast
      can still be infeasible; the failure policy below then applies.
    * If OSQP returns a status other than ``solved``/``solved inaccurate`` or
      a non-finite solution, :meth:`solve` returns the previously returned
      plan shifted by one step (last input repeated) and sets
      ``used_fallback = True``; with no previous plan it returns ``u_prev``
      clipped to the input bounds and held over the control horizon.
      The returned plan is never NaN.
    * OSQP handles SIGINT itself while it solves (it stops and reports
      ``interrupted``), so a Ctrl-C or a node's stop signal arriving then
      would be lost; :meth:`solve` raises it again once OSQP has put the
      previous handler back, and the step takes the failure policy.

    Attributes
    ----------
    status : str
        OSQP status string of the last call ("not solved" before any call).
    solve_time_s : float
        Wall time of the whole last :meth:`solve` call, in seconds.
    iterations : int
        OSQP iterations of the last call.
    used_fallback : bool
        Whether the last returned plan came from the failure policy.
    """

    def __init__(self, config: MPCConfig | None = None) -> None:
        cfg = MPCConfig() if config is None else config
        if not isinstance(cfg, MPCConfig):
            raise ValueError(f"config must be an MPCConfig, got {type(cfg).__name__}")
        self.config = cfg
        n_pair = 2 * cfg.n_uav
        np_, nu = cfg.horizon, cfg.control_horizon
        v = cfg.model.v
        s, d = condensed_blocks(np_, nu)
        self._n_pair, self._np, self._nu = n_pair, np_, nu

        # Decision variables are the input increments: u = u_prev 1 + T z with
        # T lower-triangular ones. The R term then is r I, which conditions the
        # Hessian far better than optimising u directly (fewer ADMM iterations).
        t = np.tril(np.ones((nu, nu)))
        c_u = np.ones(nu)
        e0 = np.zeros(nu)
        e0[0] = 1.0
        st = v * (s @ t)  # states: x = x0 1 + v S c_u u_prev + st z
        dt = d @ t
        d_off = d @ c_u - e0  # increments: Delta = dt z + d_off u_prev
        x_up = v * (s @ c_u)
        # Hessian block of J/2 (OSQP minimises 1/2 z'Pz + q'z).
        p_block = cfg.q_weight * (st.T @ st) + cfg.r_weight * (dt.T @ dt)
        # Linear term per pair: ref @ lin_ref + x0 lin_x0 + u_prev lin_up.
        self._lin_ref = -cfg.q_weight * st
        self._lin_x0 = cfg.q_weight * st.sum(axis=0)
        self._lin_up = cfg.q_weight * (st.T @ x_up) + cfg.r_weight * (dt.T @ d_off)
        self._t, self._c_u = t, c_u
        self._t_inv = np.linalg.inv(t)

        eye_pair = sp.identity(n_pair, format="csc")
        blocks = [t, st]
        lo_base = [np.full(nu, -cfg.input_bound), np.full(np_, -cfg.state_bound)]
        off_x0 = [np.zeros(nu), np.ones(np_)]
        off_up = [c_u, x_up]
        if cfg.increment_bound is not None:
            blocks.append(dt)
            lo_base.append(np.full(nu, -cfg.increment_bound))
            off_x0.append(np.zeros(nu))
            off_up.append(d_off)
        a_block = np.vstack(blocks)
        self._lo_base = np.concatenate(lo_base)
        self._off_x0 = np.concatenate(off_x0)
        self._off_up = np.concatenate(off_up)
        p_mat = sp.kron(eye_pair, sp.triu(sp.csc_matrix(p_block)), format="csc")
        a_mat = sp.kron(eye_pair, sp.csc_matrix(a_block), format="csc")

        m_block = a_block.shape[0]
        self._m_block = m_block
        self._l = np.empty(n_pair * m_block)
        self._u = np.empty(n_pair * m_block)
        self._l2 = self._l.reshape(n_pair, m_block)
        self._u2 = self._u.reshape(n_pair, m_block)
        self._l2[:] = self._lo_base
        self._u2[:] = -self._lo_base

        self._prob = osqp.OSQP()
        try:
            self._prob.setup(
                p_mat,
                np.zeros(n_pair * nu),
                a_mat,
                self._l,
                self._u,
                verbose=False,
                polishing=False,
                warm_starting=True,
                adaptive_rho=True,
                adaptive_rho_interval=cfg.adaptive_rho_interval,
                check_termination=cfg.check_termination,
                eps_abs=cfg.eps_abs,
                eps_rel=cfg.eps_rel,
                max_iter=cfg.max_iter,
                rho=cfg.rho,
            )
        except Exception as exc:  # osqp raises its own types; normalise them
            raise MPCSolveError(f"OSQP setup failed: {exc}") from exc
        self._prev_plan: np.ndarray | None = None  # (pair, Nu), last returned plan
        self._reset_duals = False
        self._zero_x = np.zeros(n_pair * nu)
        self._zero_y = np.zeros(n_pair * m_block)
        self.status = "not solved"
        self.solve_time_s = 0.0
        self.iterations = 0
        self.used_fallback = False

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _shift(a: np.ndarray) -> np.ndarray:
        """Shift along the last axis by one step, repeating the last element."""
        out = np.empty_like(a)
        out[:, :-1] = a[:, 1:]
        out[:, -1] = a[:, -1]
        return out

    def _to_plan(self, z2: np.ndarray) -> np.ndarray:
        # (pair, Nu) -> (Nu, N, 2)
        return np.ascontiguousarray(z2.T).reshape(self._nu, self.config.n_uav, 2)

    # --------------------------------------------------------------------- API
    def reset(self) -> None:
        """Forget the previous plan and duals (next solve is a cold start)."""
        self._prev_plan = None
        self._reset_duals = True

    def solve(self, x0: np.ndarray, ref: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Solve eq. 5 for all UAVs jointly.

        Parameters
        ----------
        x0 : array_like, shape (N, 2)
            Current (estimated) states ``x(k)``.
        ref : array_like, shape (Np, N, 2)
            References; ``ref[i]`` is ``r(k+i+1)``.
        u_prev : array_like, shape (N, 2)
            Previously applied inputs ``u(k-1)`` (for the first increment).

        Returns
        -------
        np.ndarray, shape (Nu, N, 2)
            Input plan ``u(k+j-1|k)``, j = 1..Nu. Never contains NaN; see the
            class docstring for the failure policy.

        Raises
        ------
        ValueError
            On wrong shapes or non-finite inputs.
        """
        t_start = time.perf_counter()
        cfg = self.config
        n = cfg.n_uav
        x0a = finite_array("x0", x0, (n, 2))
        refa = finite_array("ref", ref, (self._np, n, 2))
        upa = finite_array("u_prev", u_prev, (n, 2))

        x0f = np.clip(x0a.ravel(), -cfg.state_bound, cfg.state_bound)
        upf = np.clip(upa.ravel(), -cfg.input_bound, cfg.input_bound)

        q2 = refa.reshape(self._np, self._n_pair).T @ self._lin_ref
        q2 += x0f[:, None] * self._lin_x0
        q2 += upf[:, None] * self._lin_up
        offset = x0f[:, None] * self._off_x0
        offset += upf[:, None] * self._off_up
        np.subtract(self._lo_base, offset, out=self._l2)
        np.subtract(-self._lo_base, offset, out=self._u2)
        self._prob.update(q=q2.ravel(), l=self._l, u=self._u)
        if self._prev_plan is not None:
            # Primal: previous plan shifted one step, as increments w.r.t. u_prev.
            # Duals: OSQP keeps the previous ones, which measured better than
            # shifting them; they are zeroed after a failure (may be garbage).
            z_ws = (self._shift(self._prev_plan) - upf[:, None] * self._c_u) @ self._t_inv.T
            y_ws = self._zero_y if self._reset_duals else None
            self._prob.warm_start(x=z_ws.ravel(), y=y_ws)
        elif self._reset_duals:
            self._prob.warm_start(x=self._zero_x, y=self._zero_y)
        self._reset_duals = False

        res = self._prob.solve(raise_error=False)
        self.status = str(res.info.status)
        if self.status == INTERRUPTED_STATUS:
            signal.raise_signal(signal.SIGINT)  # to the handler OSQP has put back (Python's, rclpy's)
        self.iterations = int(res.info.iter)
        z = res.x
        if self.status in _ACCEPTED_STATUS and z is not None and np.isfinite(z).all():
            u2 = upf[:, None] * self._c_u + z.reshape(self._n_pair, self._nu) @ self._t.T
            # ADMM meets the box only to tolerance; the plan must meet it exactly.
            np.clip(u2, -cfg.input_bound, cfg.input_bound, out=u2)
            self._reset_duals = not np.isfinite(res.y).all()
            self.used_fallback = False
        else:
            if self._prev_plan is not None:
                u2 = self._shift(self._prev_plan)
            else:
                u2 = np.repeat(upf[:, None], self._nu, axis=1)
            self._reset_duals = True
            self.used_fallback = True
        self._prev_plan = u2
        plan = self._to_plan(u2)
        self.solve_time_s = time.perf_counter() - t_start
        return plan

    def predicted_states(self, x0: np.ndarray, plan: np.ndarray) -> np.ndarray:
        """Predicted states ``x(k+1..k+Np)`` of a plan under the planning model.

        Parameters
        ----------
        x0 : array_like, shape (N, 2)
        plan : array_like, shape (Nu, N, 2)

        Returns
        -------
        np.ndarray, shape (Np, N, 2)
        """
        n = self.config.n_uav
        x0a = finite_array("x0", x0, (n, 2))
        pa = finite_array("plan", plan, (self._nu, n, 2))
        held = np.concatenate([pa, np.repeat(pa[-1:], self._np - self._nu, axis=0)], axis=0)
        states = np.empty((self._np, n, 2))
        x = x0a
        for i in range(self._np):
            x = self.config.model.step(x, held[i])
            states[i] = x
        return states
