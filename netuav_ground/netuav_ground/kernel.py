"""The LS-SVR's Gaussian RBF kernel (paper eq. 8), shared by the batch and the online learner.

``k(a, b) = exp(-||a - b||^2 / (2 * length_scale^2))``.  The paper writes
``k = exp(c1 * ||xi - xj|| / c2)``; we read its norm as the squared Euclidean
distance, so ``c1 = -1`` and ``c2 = 2 * length_scale^2``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["rbf_kernel"]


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
