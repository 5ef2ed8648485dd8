"""Least-squares support vector regression, batch and online (paper Sec. IV).

Kernel: the Gaussian RBF of :func:`netuav_ground.kernel.rbf_kernel` (eq. 8).

System (eq. 6-7)
----------------
``A_l [b; alpha] = [0; y]`` with ``A_l = [[0, 1'], [1, K + I/c]]``.  Several
output columns share the kernel matrix and are solved together.

Online version (Sec. IV-A)
--------------------------
:class:`OnlineLSSVR` keeps at most ``budget`` samples: below the budget a new
sample is added incrementally (eq. 9); at the budget it is added and the
sample with the smallest ``||alpha_i||`` is removed decrementally (eq. 10).
The maintained inverse and its updates are
:class:`~netuav_ground.bordered_inverse.BorderedInverse`; this module holds
the learners' API: validation, batching, prediction and checkpoint state.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from netuav_common.validation import int_at_least, positive_float

from .bordered_inverse import BorderedInverse
from .kernel import rbf_kernel

__all__ = ["LSSVR", "OnlineLSSVR"]


def _as_features(name: str, x: Any, dim: int | None = None, single_ok: bool = True) -> np.ndarray:
    """Validate a (n, M) feature array; a 1-D array is one sample if ``single_ok``."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 1 and single_ok:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[0] == 0 or (dim is not None and arr.shape[1] != dim):
        want = f"(n, {dim})" if dim is not None else "(n, M) with n >= 1"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must contain only finite values")
    return arr


def _as_targets(name: str, y: Any, n: int, k: int | None = None) -> tuple[np.ndarray, bool]:
    arr = np.asarray(y, dtype=float)
    one_d = arr.ndim == 1
    if one_d:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] != n or (k is not None and arr.shape[1] != k):
        want = f"({n},) or ({n}, K)" if k is None else f"({n}, {k})"
        raise ValueError(f"{name} must have shape {want}, got {np.shape(y)}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must contain only finite values")
    return arr, one_d


def _solve_bordered(h: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``[[0, 1'], [1, H]] [b; alpha] = [0; Y]`` for SPD ``H``.

    Eliminates the bias through the Schur complement ``-1' H^{-1} 1`` so that
    only a Cholesky factorisation of ``H`` is needed.  Returns (alpha, bias).
    """
    chol = scipy.linalg.cho_factor(h, lower=False, check_finite=False)
    rhs = np.column_stack([np.ones(h.shape[0]), y])
    sol = scipy.linalg.cho_solve(chol, rhs, check_finite=False)
    u, v = sol[:, 0], sol[:, 1:]
    bias = v.sum(axis=0) / u.sum()  # from 1' alpha = 0
    return v - u[:, None] * bias, bias


class LSSVR:
    """Batch LS-SVR with bias (eq. 6-8).

    Parameters
    ----------
    c : float
        Regularisation weight ``c > 0`` (the ``1/c`` ridge on the kernel).
    length_scale : float
        RBF length scale > 0.

    Attributes
    ----------
    alpha : np.ndarray, shape (l, K)
    bias : np.ndarray, shape (K,)
    support_X : np.ndarray, shape (l, M)
    support_Y : np.ndarray, shape (l, K)
    """

    def __init__(self, c: float, length_scale: float) -> None:
        positive_float(c, "c")
        positive_float(length_scale, "length_scale")
        self.c = float(c)
        self.length_scale = float(length_scale)
        self.alpha = np.zeros((0, 1))
        self.bias = np.zeros(1)
        self.support_X = np.zeros((0, 0))
        self.support_Y = np.zeros((0, 1))
        self._one_d = True

    @property
    def n_samples(self) -> int:
        """Number of training samples of the current fit."""
        return int(self.support_X.shape[0])

    def fit(self, X: np.ndarray, Y: np.ndarray) -> LSSVR:
        """Fit on all samples at once, one solve shared by all K outputs.

        Parameters
        ----------
        X : array_like, shape (l, M)
        Y : array_like, shape (l,) or (l, K)

        Returns
        -------
        LSSVR
            ``self``.
        """
        xa = _as_features("X", X, single_ok=False)
        ya, one_d = _as_targets("Y", Y, xa.shape[0])
        h = rbf_kernel(xa, xa, self.length_scale)
        h[np.diag_indices_from(h)] += 1.0 / self.c
        self.alpha, self.bias = _solve_bordered(h, ya)
        self.support_X, self.support_Y, self._one_d = xa.copy(), ya.copy(), one_d
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Evaluate eq. 8.

        Parameters
        ----------
        X : array_like, shape (m, M) or (M,)

        Returns
        -------
        np.ndarray, shape (m,) or (m, K)
            Zero (the unfitted model) if no sample was fitted yet.
        """
        return _predict(self, X)


def _predict(model: LSSVR | OnlineLSSVR, X: Any) -> np.ndarray:
    """Shared eq. 8 evaluation of a fitted (or empty) model."""
    n = model.n_samples
    if n == 0:
        xa = np.atleast_2d(np.asarray(X, dtype=float))
        if not np.isfinite(xa).all():
            raise ValueError("X must contain only finite values")
        out = np.zeros((xa.shape[0], model.bias.shape[0]))
    else:
        xa = _as_features("X", X, model.support_X.shape[1])
        out = rbf_kernel(xa, model.support_X, model.length_scale) @ model.alpha
        out += model.bias
    return out[:, 0] if model._one_d else out


class OnlineLSSVR:
    """Online LS-SVR with a fixed sample budget (Sec. IV-A, eq. 9-10).

    Parameters
    ----------
    c : float
        Regularisation weight > 0.
    length_scale : float
        RBF length scale > 0.
    budget : int
        Maximum number of retained samples (>= 2).
    refresh_interval : int
        Number of updates after which the inverse is recomputed exactly from
        the retained samples (>= 1).
    residual_tol : float
        Tolerance on the residual of the inserted sample's equation
        (relative to ``1 + |y|``); exceeding it triggers an exact refresh.

    Attributes
    ----------
    support_X : np.ndarray, shape (n, M)
        Retained samples (a view; do not modify).
    support_Y : np.ndarray, shape (n, K)
    alpha : np.ndarray, shape (n, K)
    bias : np.ndarray, shape (K,)
    n_samples : int
    budget : int
    last_removed : int or None
        Slot (row of ``support_X``) whose sample was replaced by the last
        update at the budget, ``-1`` if the new sample was discarded, ``None``
        if the last update did not prune.
    """

    def __init__(
        self,
        c: float,
        length_scale: float,
        budget: int,
        refresh_interval: int = 10000,
        residual_tol: float = 1e-8,
    ) -> None:
        for name, value in (("c", c), ("length_scale", length_scale), ("residual_tol", residual_tol)):
            positive_float(value, name)
        int_at_least(budget, "budget", 2)
        int_at_least(refresh_interval, "refresh_interval", 1)
        self._dim: int | None = None
        self._k = 1
        self._one_d = True
        self._solver = BorderedInverse(float(c), float(length_scale), budget, refresh_interval, float(residual_tol))

    # ------------------------------------------------------------ properties
    @property
    def c(self) -> float:
        """Regularisation weight."""
        return self._solver.c

    @property
    def length_scale(self) -> float:
        """RBF length scale."""
        return self._solver.length_scale

    @property
    def budget(self) -> int:
        """Maximum number of retained samples."""
        return self._solver.budget

    @property
    def refresh_interval(self) -> int:
        """Updates between two exact refits."""
        return self._solver.refresh_interval

    @property
    def residual_tol(self) -> float:
        """Tolerance of the drift check on the inserted sample's equation."""
        return self._solver.residual_tol

    @property
    def refresh_count(self) -> int:
        """Exact refits so far."""
        return self._solver.refresh_count

    @property
    def last_removed(self) -> int | None:
        """Slot replaced by the last update at the budget (-1: new sample discarded; None: no pruning)."""
        return self._solver.last_removed

    @property
    def n_samples(self) -> int:
        """Number of retained samples."""
        return self._solver.n_samples

    @property
    def support_X(self) -> np.ndarray:
        """Retained inputs, shape (n, M)."""
        return self._solver.support_X

    @property
    def support_Y(self) -> np.ndarray:
        """Retained targets, shape (n, K)."""
        return self._solver.support_Y

    @property
    def alpha(self) -> np.ndarray:
        """Dual coefficients, shape (n, K)."""
        return self._solver.alpha

    @property
    def bias(self) -> np.ndarray:
        """Bias, shape (K,)."""
        return self._solver.bias

    def inverse(self) -> np.ndarray:
        """Copy of the maintained ``A_l^{-1}``, shape (n+1, n+1), symmetric."""
        return self._solver.inverse()

    # ---------------------------------------------------------------- public
    def predict(self, X: np.ndarray) -> np.ndarray:
        """Evaluate eq. 8 with the current support set.

        Parameters
        ----------
        X : array_like, shape (m, M) or (M,)

        Returns
        -------
        np.ndarray, shape (m,) or (m, K)
        """
        if self.n_samples == 0:
            return _predict(self, X)
        xa = _as_features("X", X, self._dim)
        out = self._solver.kernel_rows(xa) @ self.alpha
        out += self.bias
        return out[:, 0] if self._one_d else out

    def partial_fit(self, X: np.ndarray, Y: np.ndarray) -> OnlineLSSVR:
        """Add one or many samples, pruning past the budget.

        Samples are processed in order; the result equals adding them one by
        one (up to rounding), also when the batch crosses the budget.

        Parameters
        ----------
        X : array_like, shape (m, M) or (M,)
        Y : array_like, shape (m,) or (m, K); a scalar/(K,) for a single row

        Returns
        -------
        OnlineLSSVR
            ``self``.
        """
        xa = _as_features("X", X, self._dim)
        y_in = np.asarray(Y, dtype=float)
        if np.ndim(X) == 1:
            # A single sample: a scalar target, or a (K,) row of targets.
            y_in = y_in.reshape(1) if y_in.ndim == 0 else y_in.reshape(1, -1)
        solver = self._solver
        n = solver.n_samples
        ya, one_d = _as_targets("Y", y_in, xa.shape[0], None if n == 0 else self._k)
        if n == 0:
            self._init_storage(xa.shape[1], ya.shape[1], one_d)
        m = xa.shape[0]
        start = 0
        free = self.budget - n
        if free > 0:
            grow = min(free, m)
            if n == 0:
                solver.reset(xa[:grow], ya[:grow])
            else:
                solver.grow(xa[:grow], ya[:grow])
            start = grow
        for i in range(start, m):
            solver.replace(xa[i], ya[i])
        return self

    def refresh(self) -> None:
        """Recompute the inverse and alpha exactly from the retained samples."""
        if self.n_samples:
            self._solver.refresh()

    def get_state(self) -> dict[str, Any]:
        """Plain-array state for checkpointing (e.g. ``np.savez(**state)``).

        The inverse is not stored; :meth:`from_state` recomputes it exactly.
        """
        return {
            "c": self.c,
            "length_scale": self.length_scale,
            "budget": self.budget,
            "refresh_interval": self.refresh_interval,
            "residual_tol": self.residual_tol,
            "support_X": self.support_X.copy(),
            "support_Y": self.support_Y.copy(),
            "one_d": self._one_d,
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> OnlineLSSVR:
        """Rebuild a learner from :meth:`get_state` output (arrays may be 0-d)."""
        obj = cls(
            c=float(state["c"]),
            length_scale=float(state["length_scale"]),
            budget=int(state["budget"]),
            refresh_interval=int(state["refresh_interval"]),
            residual_tol=float(state["residual_tol"]),
        )
        x = np.asarray(state["support_X"], dtype=float)
        y = np.asarray(state["support_Y"], dtype=float)
        if x.shape[0] > obj.budget:
            raise ValueError(f"support_X holds {x.shape[0]} samples, more than budget={obj.budget}")
        if x.shape[0]:
            xa = _as_features("support_X", x)
            ya, _ = _as_targets("support_Y", y, xa.shape[0])
            obj._init_storage(xa.shape[1], ya.shape[1], bool(state["one_d"]))
            obj._solver.reset(xa, ya)
        return obj

    # -------------------------------------------------------------- internals
    def _init_storage(self, dim: int, k: int, one_d: bool) -> None:
        self._dim, self._k, self._one_d = dim, k, one_d
        self._solver.init_storage(dim, k)
