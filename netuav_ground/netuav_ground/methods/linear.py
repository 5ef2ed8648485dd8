"""``linear``: ``x_hat = y + gamma``, the linear delay compensation of eq. 4."""

from __future__ import annotations

import numpy as np

from ..estimator_api import Estimator, Observation

__all__ = ["LinearCompensation"]


class LinearCompensation(Estimator):
    """``linear``: ``x_hat = y + gamma`` (eq. 4)."""

    def estimate(self, obs: Observation) -> np.ndarray:
        return obs.y + obs.gamma
