"""``model_predictor``, a baseline beyond the paper: the planning model rolled over the observation's age.

:class:`ModelPredictor` rolls the planning model
  ``x(k+1) = A x + B u`` (eq. 3, the MPC's integrator model) forward from the
  delayed observation over its age, with the elements of the plans the
  station sent that the vehicle applied (uplink delay estimated from the
  input the vehicle reports applying) and, before any, that input.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from netuav_common.timing import delay_steps

from ..estimator_api import Estimator, EstimatorContext, EstimatorParameter, Observation

__all__ = ["ModelPredictor", "ModelPredictorConfig"]


@dataclass(frozen=True)
class ModelPredictorConfig:
    """See :class:`ModelPredictor` (defaults: ``ModelPredictor.PARAMETERS``)."""

    uplink_delay_s: float
    estimate_uplink_delay: bool
    use_applied_input: bool


#: Plan ages (s) the predictor's uplink estimate is the median of.
UPLINK_WINDOW = 50


class ModelPredictor(Estimator):
    """``model_predictor``: the planning model rolled over the observation's age with what the vehicle applied.

    A vehicle applies, at each tick ``tau``, element ``round((tau - t_j) / T)``
    of the newest plan it holds (sent at ``t_j``, arrived after the uplink
    delay ``d``) and moves its setpoint by ``B u`` (eq. 3). The predictor
    replays that over the ticks ``stamp, stamp + T, ... < now`` with the plans
    the station sent (``Observation.plans``): the plan in effect at ``tau`` is
    the newest with ``t_j + d <= tau``; the last tick is scaled by its fraction
    of the period. Before any sent plan is in effect it uses the input the
    vehicle reported applying at the stamp (``estimator.use_applied_input``,
    else zero).

    ``d``: the median age, over the last :data:`UPLINK_WINDOW` observations,
    of the plan whose element equals the input the vehicle reported applying
    at its stamp (``estimator.estimate_uplink_delay``); until one matched, or
    without estimation, ``estimator.uplink_delay`` (s). With ``d = 0`` and
    stamps on the station's ticks this is eq. 4 (each plan's first element).
    """

    PARAMETERS = {
        "uplink_delay": EstimatorParameter(0.0, "uplink delay assumed until one is estimated (or always), s", 0.0),
        "estimate_uplink_delay": EstimatorParameter(True, "estimate the uplink delay from the applied inputs"),
        "use_applied_input": EstimatorParameter(True, "before any sent plan is in effect, replay the input the "
                                                      "vehicle reported applying (false: zero)"),
    }

    def __init__(self, config: ModelPredictorConfig, context: EstimatorContext) -> None:
        super().__init__(config, context)
        self.model = context.model
        self._plan_ages: deque[float] = deque(maxlen=UPLINK_WINDOW)
        self._learned_stamp = -math.inf  # an observation is used once, however many steps it serves

    @classmethod
    def validate_parameters(cls, params: Mapping[str, Any]) -> ModelPredictorConfig:
        p = super().validate_parameters(params)
        return ModelPredictorConfig(p["uplink_delay"], p["estimate_uplink_delay"], p["use_applied_input"])

    @property
    def uplink_delay_s(self) -> float:
        """The uplink delay the predictor assumes now, s."""
        if self.config.estimate_uplink_delay and self._plan_ages:
            return float(np.median(self._plan_ages))
        return float(self.config.uplink_delay_s)

    @staticmethod
    def _plans(obs: Observation) -> np.ndarray:
        return np.asarray(obs.inputs)[:, None, :] if obs.plans is None else np.asarray(obs.plans)

    def _learn_delay(self, obs: Observation, plans: np.ndarray, times: np.ndarray) -> None:
        """The age at the stamp of the newest sent plan whose element then equals the applied input."""
        applied = obs.extra[2:4]
        if not np.any(applied) or obs.stamp_s == self._learned_stamp:  # hold / failsafe: zero matches any idle plan
            return
        self._learned_stamp = obs.stamp_s
        for j in np.flatnonzero(times <= obs.stamp_s + 1e-9):  # newest first
            m = delay_steps(max(0.0, obs.stamp_s - times[j]), obs.control_period)
            if m < plans.shape[1] and np.array_equal(plans[j, m], applied):
                self._plan_ages.append(float(obs.stamp_s - times[j]))
                return

    def applied_inputs(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """The inputs replayed over ``[stamp, now]`` and each one's duration, s (oldest first)."""
        plans, times = self._plans(obs), np.asarray(obs.input_times_s, dtype=float)
        if self.config.estimate_uplink_delay:
            self._learn_delay(obs, plans, times)
        d, period = self.uplink_delay_s, obs.control_period
        fill = obs.extra[2:4] if self.config.use_applied_input else np.zeros(2)
        n = math.ceil(obs.age_s / period - 1e-9)
        inputs, durations = np.zeros((n, 2)), np.zeros(n)
        for i in range(n):
            tau = obs.stamp_s + i * period
            durations[i] = min(period, obs.age_s - i * period)
            in_effect = np.flatnonzero(times + d <= tau + 1e-9)
            if in_effect.size == 0:
                inputs[i] = fill
                continue
            j = int(in_effect[0])  # newest first: the newest plan that had arrived
            m = delay_steps(max(0.0, tau - times[j]), period)
            inputs[i] = plans[j, m] if m < plans.shape[1] else 0.0  # past its end the vehicle holds
        return inputs, durations

    def estimate(self, obs: Observation) -> np.ndarray:
        x = np.array(obs.y, dtype=float)
        for u, dt in zip(*self.applied_inputs(obs), strict=True):
            x = self.model.step(x, u * (dt / obs.control_period))
        return x
