"""Input checks for numpy arrays: shape and finiteness, with errors that name the input."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["finite_array"]


def finite_array(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float array of ``shape`` with only finite entries.

    Raises
    ------
    ValueError
        Naming ``name``, for a wrong shape or a NaN/inf entry.
    """
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must contain only finite values")
    return arr
