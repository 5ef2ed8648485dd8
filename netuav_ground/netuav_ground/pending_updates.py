"""Symmetric rank-2 updates of a large matrix, held back and applied in one blocked pass.

At its budget the online LS-SVR changes its (budget+1)^2 inverse by two rank-2
terms per sample, and each pass over a matrix of that size is bound by memory
traffic, not arithmetic. :class:`PendingRank2` keeps the terms ``u v' + v u'``
as vectors instead, answers products and columns of the matrix with them
(``O(n k)``), and applies ``k`` of them with one ``dsyr2k`` pass
(:func:`~netuav_ground.blas_block.syr2k_upper`) when it is full or a caller
needs the stored matrix itself.
"""

from __future__ import annotations

import numpy as np

from .blas_block import syr2k_upper

__all__ = ["PendingRank2", "PENDING_CAPACITY"]

#: Terms held before one blocked update: dsyr2k with 16 columns passes over the matrix once where 16 dsyr2
#: would pass 16 times, while the vectors (2 x 16 x (budget + 1) doubles) stay in cache.
PENDING_CAPACITY = 16


class PendingRank2:
    """The true matrix is the stored block plus ``sum_j u_j v_j' + v_j u_j'`` of the terms held here."""

    def __init__(self, size: int, capacity: int = PENDING_CAPACITY) -> None:
        self._u = np.zeros((capacity, size))
        self._v = np.zeros((capacity, size))
        self.count = 0

    def clear(self) -> None:
        """Forget the held terms (the caller rebuilt the stored matrix from scratch)."""
        self.count = 0

    def add(self, u: np.ndarray, v: np.ndarray, a_f: np.ndarray, n: int) -> None:
        """Hold ``u v' + v u'`` (vectors of length <= size, zero beyond); flush first into ``a_f[:n, :n]`` if full."""
        if self.count == self._u.shape[0]:
            self.flush(a_f, n)
        j = self.count
        self._u[j, : u.shape[0]] = u
        self._u[j, u.shape[0]:] = 0.0
        self._v[j, : v.shape[0]] = v
        self._v[j, v.shape[0]:] = 0.0
        self.count = j + 1

    def add_product(self, x: np.ndarray, out: np.ndarray, n: int) -> None:
        """``out[:n] += (held terms) @ x``, restricted to the leading ``n`` entries."""
        if self.count:
            u, v = self._u[: self.count, :n], self._v[: self.count, :n]
            out[:n] += u.T @ (v @ x[:n]) + v.T @ (u @ x[:n])

    def column(self, k: int, n: int) -> np.ndarray:
        """Column ``k`` of the held terms, its leading ``n`` entries."""
        u, v = self._u[: self.count, :n], self._v[: self.count, :n]
        return u.T @ v[:, k] + v.T @ u[:, k]

    def flush(self, a_f: np.ndarray, n: int) -> None:
        """Apply every held term to the upper triangle of the Fortran-ordered ``a_f[:n, :n]``; hold none."""
        if self.count:
            syr2k_upper(a_f, n, self._u, self._v, self.count)
            self.count = 0
