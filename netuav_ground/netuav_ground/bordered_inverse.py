"""The online LS-SVR's support set and the inverse of its bordered system, kept up to date (Sec. IV-A).

:class:`BorderedInverse` holds the retained samples, ``A_l^{-1}`` of
``A_l = [[0, 1'], [1, K + I/c]]`` (eq. 6-7) and the solution ``[b; alpha]``
in preallocated buffers of the budget's size.  Below the budget, new samples
are appended with the block-inverse update (eq. 9).  At the budget, each new
sample is first added conceptually (eq. 9, via one matrix-vector product),
the sample with the smallest ``||alpha_i||`` among all ``budget + 1`` samples
-- the new one included -- is chosen, and it is removed with the decremental
update (eq. 10).  Add and remove are fused: the new sample takes the removed
sample's slot, which is a symmetric rank-2 update of the stored inverse done
in place with BLAS.  If the new sample itself has the smallest ``||alpha||``,
add-then-remove leaves the model unchanged, so nothing is done.  The rank-2
terms are held back and applied 16 at a time in one pass
(:mod:`netuav_ground.pending_updates`): each pass over the inverse costs
memory traffic.  ``alpha`` is updated with the same algebra in O(budget)
time; a residual check on the inserted row at every update and an exact refit
every ``refresh_interval`` updates bound numerical drift.

The learner on top (validation, batching, checkpoints) is
:class:`~netuav_ground.lssvr.OnlineLSSVR`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from scipy.linalg import blas

from .blas_block import symv_upper
from .kernel import rbf_kernel
from .pending_updates import PendingRank2

__all__ = ["BorderedInverse"]


class BorderedInverse:
    """Retained samples, ``A_l^{-1}`` and ``[b; alpha]`` of an online LS-SVR of fixed budget.

    Takes already-validated arguments (see :class:`~netuav_ground.lssvr.OnlineLSSVR`).

    Attributes
    ----------
    refresh_count : int
        Exact refits so far.
    last_removed : int or None
        Slot (row of ``support_X``) whose sample was replaced by the last
        update at the budget, ``-1`` if the new sample was discarded, ``None``
        if the last update did not prune.
    """

    def __init__(self, c: float, length_scale: float, budget: int, refresh_interval: int,
                 residual_tol: float) -> None:
        self.c = c
        self.length_scale = length_scale
        self.budget = budget
        self.refresh_interval = refresh_interval
        self.residual_tol = residual_tol
        self._n = 0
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

    def init_storage(self, dim: int, k: int) -> None:
        """Allocate the sample and solution buffers for ``dim`` inputs and ``k`` outputs."""
        self._x = np.zeros((self.budget, dim))
        self._y = np.zeros((self.budget, k))
        self._alpha = np.zeros((self.budget + 1, k))

    def reset(self, xa: np.ndarray, ya: np.ndarray) -> None:
        """Retain exactly the samples ``xa``, ``ya`` (at most the budget) and fit them exactly."""
        self._set_samples(xa, ya)
        self.refresh()

    def kernel_rows(self, xa: np.ndarray) -> np.ndarray:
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

    def refresh(self) -> None:
        """Exact inverse via Cholesky of ``H = K + I/c`` and the bias Schur complement (n >= 1)."""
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
            self.refresh()

    def _grow_one_in_place(self, x_new: np.ndarray, y_new: np.ndarray) -> bool:
        """Append one sample with BLAS on the active block (eq. 9); False if the pivot is unsafe.

        Like :meth:`replace` this reads only the buffer's C-lower triangle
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
        a[1:n1] = self.kernel_rows(x_new[None, :])[0]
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
            self.refresh()
        return True

    def grow(self, xa: np.ndarray, ya: np.ndarray) -> None:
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
        cross[1:] = self.kernel_rows(xa).T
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
        # Cheap drift check on the appended rows of A alpha = y, as in replace.
        res = cross.T @ self._alpha[:n1] + cnew @ self._alpha[n1 : n1 + m] - ya
        drifted = np.max(np.abs(res)) > self.residual_tol * (1.0 + np.max(np.abs(ya)))
        if drifted or self._since_refresh >= self.refresh_interval:
            self.refresh()

    def _set_samples_at(self, start: int, xa: np.ndarray, ya: np.ndarray) -> None:
        stop = start + xa.shape[0]
        self._x[start:stop] = xa
        self._y[start:stop] = ya
        self._sqn[start:stop] = (xa * xa).sum(axis=1)

    def replace(self, x_new: np.ndarray, y_new: np.ndarray) -> None:
        """Add one sample at the budget and prune the smallest ``||alpha||`` (fused)."""
        n = self._n
        m = self._minv  # full (budget+1)^2 buffer; only its C-lower triangle is trusted
        mf = m.T  # Fortran-contiguous view for BLAS, no copy
        a = np.empty(n + 1)
        a[0] = 1.0
        a[1:] = self.kernel_rows(x_new[None, :])[0]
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
            self.refresh()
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
        self.refresh()
