"""``velocity_extrapolation``: ``x_hat = y + gain * v * age``.

The delayed observation carries the UAV's velocity ``v`` at its stamp; the
estimate moves the observed position along it for the observation's age.
One parameter, ``estimator.gain`` (a number in [0, 2], default 1).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from netuav_ground.estimator_api import Estimator, Observation, check_parameters


class VelocityExtrapolation(Estimator):
    """Constant-velocity extrapolation of the delayed observation."""

    @classmethod
    def validate_parameters(cls, params: Mapping[str, Any]) -> float:
        gain = check_parameters(params, {"gain": 1.0})["gain"]
        if isinstance(gain, bool) or not isinstance(gain, (int, float)) or not (math.isfinite(gain)
                                                                                 and 0.0 <= gain <= 2.0):
            raise ValueError(f"estimator.gain must be a number in [0, 2], got {gain!r}")
        return float(gain)

    def estimate(self, obs: Observation) -> np.ndarray:
        return obs.y + self.config * obs.extra[:2] * obs.age_s
