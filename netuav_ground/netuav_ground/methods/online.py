"""``online``: the budgeted online LS-SVR of eqs. 9-11, pair by pair (the paper) or per episode."""

from __future__ import annotations

from ..estimator_api import EstimatorParameter
from .lssvr_method import LSSVR_PARAMETERS, LSSVRCompensation

__all__ = ["OnlineLSSVRCompensation"]


class OnlineLSSVRCompensation(LSSVRCompensation):
    """``online``: the budgeted online LS-SVR (``estimator.budget``; ``estimator.train_every_step``)."""

    mode = "online"
    PARAMETERS = {
        **LSSVR_PARAMETERS,
        "budget": EstimatorParameter(3000, "samples the online learner keeps", 1),
        "train_every_step": EstimatorParameter(
            True, "learn every matched pair as it arrives (the paper; false: once per episode)"),
    }
