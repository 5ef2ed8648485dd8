"""``oracle``: the true current planner state, the bound of what any estimator can do."""

from __future__ import annotations

import numpy as np

from ..estimator_api import Estimator, Observation

__all__ = ["OracleCompensation"]


class OracleCompensation(Estimator):
    """``oracle``: ``x_hat`` = the true current planner state (the owner hands it: ``needs_truth``)."""

    needs_truth = True

    def estimate(self, obs: Observation) -> np.ndarray:
        if obs.truth is None:
            raise ValueError("oracle compensation needs the UAVs' true planner states at every step")
        return np.array(obs.truth, dtype=float)
