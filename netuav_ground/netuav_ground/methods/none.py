"""``none``: ``x_hat = y``, the delayed observation as it is."""

from __future__ import annotations

import numpy as np

from ..estimator_api import Estimator, Observation

__all__ = ["NoCompensation"]


class NoCompensation(Estimator):
    """``none``: ``x_hat = y``."""

    def estimate(self, obs: Observation) -> np.ndarray:
        return np.array(obs.y, dtype=float)
