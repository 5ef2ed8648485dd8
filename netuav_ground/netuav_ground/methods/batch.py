"""``batch``: the LS-SVR of eq. 11 refitted on every pair at each episode's end."""

from __future__ import annotations

from .lssvr_method import LSSVR_PARAMETERS, LSSVRCompensation

__all__ = ["BatchLSSVRCompensation"]


class BatchLSSVRCompensation(LSSVRCompensation):
    """``batch``: the LS-SVR refitted on every pair at each episode's end (``estimator.c``, ...)."""

    mode = "batch"
    PARAMETERS = LSSVR_PARAMETERS
