"""Least-squares support vector regression, batch and online (paper Sec. IV).

Kernel
------
Gaussian RBF ``k(a, b) = exp(-||a - b||^2 / (2 * length_scale^2))``.  The
paper writes ``k = exp(c1 * ||xi - xj|| / c2)`` (eq. 8); we read its norm as
the squared Euclidean distance, so ``c1 = -1`` and ``c2 = 2 * length_scale^2``.

System (eq. 6-7)
----------------
``A_l [b; alpha] = [0; y]`` with ``A_l = [[0, 1'], [1, K + I/c]]``.  Several
output columns share the kernel matrix and are solved together.

Online version (Sec. IV-A)
--------------------------
:class:`OnlineLSSVR` keeps ``A_l^{-1}`` in a preallocated buffer.  Below the
budget, new samples are appended with the block-inverse update (eq. 9).  At
the budget, each new sample is first added conceptually (eq. 9, via one
matrix-vector product), the sample with the smallest ``||alpha_i||`` among
all ``budget + 1`` samples -- the new one included -- is chosen, and it is
removed with the decremental update (eq. 10).  Add and remove are fused: the
new sample takes the removed sample's slot, which is a symmetric rank-2
update of the stored inverse done in place with BLAS ``dsyr2``.  If the new
sample itself has the smallest ``||alpha||``, add-then-remove leaves the model
unchanged, so nothing is done.  The rank-2 terms are held back and applied
16 at a time in one pass (:mod:`netuav_ground.pending_updates`): each pass over
the inverse costs memory traffic.  ``alpha`` is updated with the same algebra in
O(budget) time; a residual check on the inserted row at every update and an
exact refit every ``refresh_interval`` updates bound numerical drift.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg
from scipy.linalg import blas

from netuav_common.validation import int_at_least, positive_float

from .blas_block import symv_upper
from .pending_updates import PendingRank2

__all__ = ["rbf_kernel", "LSSVR", "OnlineLSSVR"]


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


def rbf_kernel(a: np.ndarray, b: np.ndarray, length_scale: float) -> np.ndarray:
    """Gaussian RBF kernel matrix ``exp(-||a_i - b_j||^2 / (2 length_scale^2))``.

    Parameters
    ----------
    a : np.ndarray, shape (n, M)
    b : np.ndarray, shape (m, M)
    length_scale : float

    Returns
    -------
    np.ndarray, shape (n, m)
    """
    sq = (a * a).sum(axis=1)[:, None] + (b * b).sum(axis=1)[None, :] - 2.0 * (a @ b.T)
    np.maximum(sq, 0.0, out=sq)  # cancellation can make the expansion slightly negative
    sq *= -0.5 / (length_scale * length_scale)
    return np.exp(sq, out=sq)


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
        self.c = float(c)
        self.length_scale = float(length_scale)
        self.budget = budget
        self.refresh_interval = refresh_interval
        self.residual_tol = float(residual_tol)
        self._n = 0
        self._dim: int | None = None
        self._k = 1
        self._one_d = True
        self._since_refresh = 0
        self.refresh_count = 0
        self.last_removed: int | None = None
        # Index 0 of the inverse/alpha is the bias; sample i lives at slot i + 1.
        self._minv = np.zeros((budget + 1, budget + 1))
        self._x = np.zeros((0, 0))
        self._y = np.zeros((0, 1))
        self._sqn = np.zeros(budget)
        self._alpha = np.zeros((budget + 1, 1))
        # Only one triangle is valid while updating at the budget (dsyr2).
        self._full_sym = True
        # The inverse is _minv plus these held rank-2 terms (never held while _full_sym).
        self._pending = PendingRank2(budget + 1)

    # ------------------------------------------------------------ properties
    @property
    def n_samples(self) -> int:
        """Number of retained samples."""
        return self._n

    @property
    def support_X(self) -> np.ndarray:
        """Retained inputs, shape (n, M)."""
        return self._x[: self._n]

    @property
    def support_Y(self) -> np.ndarray:
        """Retained targets, shape (n, K)."""
        return self._y[: self._n]

    @property
    def alpha(self) -> np.ndarray:
        """Dual coefficients, shape (n, K)."""
        return self._alpha[1 : self._n + 1]

    @property
    def bias(self) -> np.ndarray:
        """Bias, shape (K,)."""
        return self._alpha[0]

    def inverse(self) -> np.ndarray:
        """Copy of the maintained ``A_l^{-1}``, shape (n+1, n+1), symmetric."""
        self._pending.flush(self._minv.T, self._n + 1)
        m = self._minv[: self._n + 1, : self._n + 1].copy()
        if not self._full_sym:
            # The valid triangle is the C-order lower one (Fortran upper of M.T).
            m = np.tril(m) + np.tril(m, -1).T
        return m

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
        if self._n == 0:
            return _predict(self, X)
        xa = _as_features("X", X, self._dim)
        out = self._kernel_rows(xa) @ self.alpha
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
        ya, one_d = _as_targets("Y", y_in, xa.shape[0], None if self._n == 0 else self._k)
        if self._n == 0:
            self._init_storage(xa.shape[1], ya.shape[1], one_d)
        m = xa.shape[0]
        start = 0
        free = self.budget - self._n
        if free > 0:
            grow = min(free, m)
            if self._n == 0:
                self._set_samples(xa[:grow], ya[:grow])
                self._refresh()
            else:
                self._grow(xa[:grow], ya[:grow])
            start = grow
        for i in range(start, m):
            self._replace(xa[i], ya[i])
        return self

    def refresh(self) -> None:
        """Recompute the inverse and alpha exactly from the retained samples."""
        if self._n:
            self._refresh()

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
            obj._set_samples(xa, ya)
            obj._refresh()
        return obj

    # -------------------------------------------------------------- internals
    def _init_storage(self, dim: int, k: int, one_d: bool) -> None:
        self._dim, self._k, self._one_d = dim, k, one_d
        self._x = np.zeros((self.budget, dim))
        self._y = np.zeros((self.budget, k))
        self._alpha = np.zeros((self.budget + 1, k))

    def _kernel_rows(self, xa: np.ndarray) -> np.ndarray:
        """``k(xa, support)`` using cached support norms, shape (m, n)."""
        n = self._n
        sq = (xa * xa).sum(axis=1)[:, None] + self._sqn[:n][None, :] - 2.0 * (xa @ self._x[:n].T)
        np.maximum(sq, 0.0, out=sq)
        sq *= -0.5 / (self.length_scale * self.length_scale)
        return np.exp(sq, out=sq)

    def _set_samples(self, xa: np.ndarray, ya: np.ndarray) -> None:
        n = xa.shape[0]
        self._x[:n] = xa
        self._y[:n] = ya
        self._sqn[:n] = (xa * xa).sum(axis=1)
        self._n = n

    def _refresh(self) -> None:
        """Exact inverse via Cholesky of ``H = K + I/c`` and the bias Schur complement."""
        n = self._n
        h = rbf_kernel(self._x[:n], self._x[:n], self.length_scale)
        h[np.diag_indices_from(h)] += 1.0 / self.c
        chol, info = scipy.linalg.lapack.dpotrf(h, lower=0, overwrite_a=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"kernel matrix not positive definite (dpotrf info={info})")
        hinv, info = scipy.linalg.lapack.dpotri(chol, lower=0, overwrite_c=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"kernel matrix inversion failed (dpotri info={info})")
        hinv = np.triu(hinv) + np.triu(hinv, 1).T
        u = hinv.sum(axis=1)  # H^{-1} 1
        s = u.sum()
        m = self._minv
        m[0, 0] = -1.0 / s
        m[0, 1 : n + 1] = u / s
        m[1 : n + 1, 0] = u / s
        m[1 : n + 1, 1 : n + 1] = hinv - np.outer(u, u / s)
        self._full_sym = True
        self._pending.clear()
        ya = self._y[:n]
        self._alpha[: n + 1] = m[: n + 1, 1 : n + 1] @ ya
        self._since_refresh = 0
        self.refresh_count += 1

    def _count_update(self) -> None:
        self._since_refresh += 1
        if self._since_refresh >= self.refresh_interval:
            self._refresh()

    def _grow_one_in_place(self, x_new: np.ndarray, y_new: np.ndarray) -> bool:
        """Append one sample with BLAS on the active block (eq. 9); False if the pivot is unsafe.

        Like :meth:`_replace` this reads only the buffer's C-lower triangle
        (``dsymv`` on the leading (n+1)^2 block of its Fortran view,
        :mod:`netuav_ground.blas_block`) and holds its rank-1 change back
        (:class:`~netuav_ground.pending_updates.PendingRank2`), at a cost of
        O(n^2), with no temporary of the block's size.
        """
        n = self._n
        n1 = n + 1
        m = self._minv
        mf = m.T
        a = np.zeros(m.shape[0])
        a[0] = 1.0
        a[1:n1] = self._kernel_rows(x_new[None, :])[0]
        w = symv_upper(mf, n1, a, np.zeros(m.shape[0]))  # zero beyond the block
        self._pending.add_product(a, w, n1)
        schur = 1.0 + 1.0 / self.c - a @ w  # k(x, x) = 1 for the RBF kernel
        if not schur > 0:
            return False
        alpha = self._alpha
        e = y_new - a[:n1] @ alpha[:n1]
        z = w / math.sqrt(schur)
        self._pending.add(z, 0.5 * z, mf, n1)  # M += z z'
        self._full_sym = False
        border = -w[:n1] / schur
        m[n1, :n1] = border
        m[:n1, n1] = border
        m[n1, n1] = 1.0 / schur
        alpha[:n1] -= np.outer(w[:n1], e / schur)
        alpha[n1] = e / schur
        self._set_samples_at(n, x_new[None, :], y_new[None, :])
        self._n = n1
        self.last_removed = None
        self._since_refresh += 1
        a[n1] = 1.0  # the inserted row's equation, a'alpha + alpha_new / c = y
        res = a[: n1 + 1] @ alpha[: n1 + 1] + alpha[n1] * (1.0 / self.c) - y_new
        if np.max(np.abs(res)) > self.residual_tol * (1.0 + np.max(np.abs(y_new))) \
                or self._since_refresh >= self.refresh_interval:
            self._refresh()
        return True

    def _grow(self, xa: np.ndarray, ya: np.ndarray) -> None:
        """Append samples below the budget: block form of eq. 9 (m new rows)."""
        n, m = self._n, xa.shape[0]
        if m == 1 and self._grow_one_in_place(xa[0], ya[0]):
            return
        n1 = n + 1
        if not self._full_sym:
            self._minv[:n1, :n1] = self.inverse()
            self._full_sym = True
        mv = self._minv[:n1, :n1]
        cross = np.empty((n1, m))
        cross[0] = 1.0
        cross[1:] = self._kernel_rows(xa).T
        cnew = rbf_kernel(xa, xa, self.length_scale)
        cnew[np.diag_indices_from(cnew)] += 1.0 / self.c
        w = mv @ cross  # A_l^{-1} a_l
        schur = cnew - cross.T @ w  # d_l^{-1} in eq. 9 (m x m)
        resid = ya - cross.T @ self._alpha[:n1]  # y_new - f(x_new)
        s_inv_wt = np.linalg.solve(schur, w.T)  # S^{-1} W'
        s_inv_e = np.linalg.solve(schur, resid)
        mv += w @ s_inv_wt
        self._minv[:n1, n1 : n1 + m] = -s_inv_wt.T
        self._minv[n1 : n1 + m, :n1] = -s_inv_wt
        self._minv[n1 : n1 + m, n1 : n1 + m] = np.linalg.inv(schur)
        # Rounding leaves the update slightly asymmetric, and the next grow
        # amplifies that by orders of magnitude per batch: restore symmetry.
        full = self._minv[: n1 + m, : n1 + m]
        full += full.T
        full *= 0.5
        self._alpha[:n1] -= w @ s_inv_e
        self._alpha[n1 : n1 + m] = s_inv_e
        self._set_samples_at(n, xa, ya)
        self._n = n + m
        self.last_removed = None
        self._since_refresh += m
        # Cheap drift check on the appended rows of A alpha = y, as in _replace.
        res = cross.T @ self._alpha[:n1] + cnew @ self._alpha[n1 : n1 + m] - ya
        drifted = np.max(np.abs(res)) > self.residual_tol * (1.0 + np.max(np.abs(ya)))
        if drifted or self._since_refresh >= self.refresh_interval:
            self._refresh()

    def _set_samples_at(self, start: int, xa: np.ndarray, ya: np.ndarray) -> None:
        stop = start + xa.shape[0]
        self._x[start:stop] = xa
        self._y[start:stop] = ya
        self._sqn[start:stop] = (xa * xa).sum(axis=1)

    def _replace(self, x_new: np.ndarray, y_new: np.ndarray) -> None:
        """Add one sample at the budget and prune the smallest ``||alpha||`` (fused)."""
        n = self._n
        m = self._minv  # full (budget+1)^2 buffer; only its C-lower triangle is trusted
        mf = m.T  # Fortran-contiguous view for BLAS, no copy
        a = np.empty(n + 1)
        a[0] = 1.0
        a[1:] = self._kernel_rows(x_new[None, :])[0]
        if self._full_sym:
            w = m @ a
        else:
            w = blas.dsymv(1.0, mf, a, lower=0)
            self._pending.add_product(a, w, n + 1)
        c_new = 1.0 + 1.0 / self.c  # k(x, x) = 1 for the RBF kernel
        d = 1.0 / (c_new - a @ w)
        alpha = self._alpha
        e = y_new - a @ alpha  # residual of the current model at x_new
        # alpha of the augmented (n+1 samples) system, eq. 9.
        alpha_aug = alpha - d * np.outer(w, e)
        alpha_new = d * e
        norms = np.einsum("ij,ij->i", alpha_aug[1:], alpha_aug[1:])
        k_slot = int(np.argmin(norms)) + 1
        if alpha_new @ alpha_new <= norms[k_slot - 1]:
            self.last_removed = -1  # the new sample is the least important
            return
        # Column k of the augmented inverse, and its (new, k) entry.
        g = m[:, k_slot] if self._full_sym else self._sym_column(k_slot) + self._pending.column(k_slot, n + 1)
        g = g + d * w[k_slot] * w
        g_new = -d * w[k_slot]
        mkk = g[k_slot]
        if not (d > 0 and mkk > 0):
            self._replace_exact(k_slot, x_new, y_new)
            return
        # eq. 10 on the augmented inverse, restricted to old indices != k:
        # M + d w w' - g g'/mkk = M + x y' + y x' with the vectors below.
        p = math.sqrt(d) * w
        q = g / math.sqrt(mkk)
        xv = p - q
        yv = 0.5 * (p + q)
        self._pending.add(xv, yv, mf, n + 1)
        self._full_sym = False
        col = -d * w - g * (g_new / mkk)
        col[k_slot] = d - g_new * g_new / mkk
        col -= self._pending.column(k_slot, n + 1)  # stored + held = the new column
        m[k_slot, :] = col
        m[:, k_slot] = col
        # Decremental update of the solution (same algebra as eq. 10).
        ak = alpha_aug[k_slot].copy()
        alpha[:] = alpha_aug - np.outer(g, ak / mkk)
        alpha[k_slot] = alpha_new - g_new * ak / mkk
        self._set_samples_at(k_slot - 1, x_new[None, :], y_new[None, :])
        self.last_removed = k_slot - 1
        # Cheap drift check: equation of the inserted row, a'alpha + alpha_k/c = y.
        a[k_slot] = 1.0
        res = a @ alpha + alpha[k_slot] * (1.0 / self.c) - y_new
        if np.max(np.abs(res)) > self.residual_tol * (1.0 + np.max(np.abs(y_new))):
            self._refresh()
            return
        self._count_update()

    def _sym_column(self, k: int) -> np.ndarray:
        """Column k of the symmetric inverse when only the C-lower triangle is valid."""
        col = np.empty(self._n + 1)
        col[k:] = self._minv[k:, k]
        col[:k] = self._minv[k, :k]
        return col

    def _replace_exact(self, k_slot: int, x_new: np.ndarray, y_new: np.ndarray) -> None:
        """Numerically unsafe pivot: overwrite the slot and refit exactly."""
        self._set_samples_at(k_slot - 1, x_new[None, :], y_new[None, :])
        self.last_removed = k_slot - 1
        self._refresh()
