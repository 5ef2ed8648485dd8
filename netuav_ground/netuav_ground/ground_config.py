"""What the ground station's algorithm is configured with: :class:`GroundConfig`, validated once on construction.

The method's own ``estimator.<key>`` parameters are validated here by the
method (:func:`~netuav_ground.estimators.validate_estimator_parameters`);
:class:`~netuav_ground.ground_core.GroundStationCore` builds every UAV's
estimator from the result.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from netuav_common.validation import positive_float

from .estimators import BUILTIN_ESTIMATORS, validate_estimator_parameters
from .mpc import MPCConfig
from .reference import Reference

__all__ = ["GroundConfig", "COMPENSATION_MODES", "PLANNER_STATES"]

#: What the planner feeds back: each UAV's trajectory reference x* (what the
#: planning model describes) or its measured position.
PLANNER_STATES = ("reference", "position")

#: The shipped compensation methods; plugins add to them
#: (:func:`~netuav_ground.estimators.installed_estimators`).
COMPENSATION_MODES = BUILTIN_ESTIMATORS


@dataclass(frozen=True, kw_only=True)
class GroundConfig:
    """Everything the ground station's algorithm needs.

    Parameters
    ----------
    mpc : MPCConfig
        Joint MPC configuration (its ``n_uav`` is the fleet size).
    compensation : str
        An installed compensation method
        (:func:`~netuav_ground.estimators.installed_estimators`); ``oracle``
        uses the true current state (the bound of what any compensation can
        do), which the caller hands to :meth:`GroundStationCore.step`.
    estimator_params : mapping
        The method's own parameters (``estimator.<key>`` without the
        prefix: the LS-SVR's ``c``, ``budget``, ... are ``batch``'s and
        ``online``'s), validated by the method once, here, into
        :attr:`estimator_config`.
    stale_timeout_s : float
        Observations older than this hold a UAV out of the MPC, s (less
        the station's own lateness since that UAV's last observation).
    reference : Reference
        The reference every UAV tracks.
    planner_state : str
        One of :data:`PLANNER_STATES`: what the caller hands over as each
        observation (and the oracle's truth).
    initial_positions : tuple of (x, y)
        Each UAV's known start state, m: the observation until its first one
        arrives. Default: every UAV at (0, 0).
    initial_state_known : bool
        The UAVs are at ``initial_positions`` when the station starts (take-off:
        the vehicles hold their start until a first plan arrives). False for a
        station joining a flight in progress (a restart): it waits for every
        UAV's first observation instead.
    """

    mpc: MPCConfig
    compensation: str
    stale_timeout_s: float
    reference: Reference
    estimator_params: Mapping[str, Any] = field(default_factory=dict)
    planner_state: str = "reference"
    initial_positions: tuple[tuple[float, float], ...] = ()
    initial_state_known: bool = True
    #: The method's validated config (from ``estimator_params``), what every UAV's estimator is built with.
    estimator_config: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # The one validation of the method's parameters; the estimators take its result.
        object.__setattr__(self, "estimator_config",
                           validate_estimator_parameters(self.compensation, self.estimator_params))
        if self.planner_state not in PLANNER_STATES:
            raise ValueError(f"planner_state must be one of {', '.join(PLANNER_STATES)}; got {self.planner_state!r}")
        start = np.asarray(self.initial_positions, dtype=float).reshape(-1, 2) if self.initial_positions else \
            np.zeros((self.n_uav, 2))
        if start.shape != (self.n_uav, 2) or not np.all(np.isfinite(start)):
            raise ValueError(f"initial_positions must give a finite (x, y) for each of the {self.n_uav} UAVs, "
                             f"got {self.initial_positions!r}")
        positive_float(self.stale_timeout_s, "stale_timeout")

    @property
    def n_uav(self) -> int:
        return self.mpc.n_uav

    @property
    def start_state(self) -> np.ndarray:
        """Each UAV's known start state (N, 2), m."""
        if not self.initial_positions:
            return np.zeros((self.n_uav, 2))
        return np.asarray(self.initial_positions, dtype=float).reshape(self.n_uav, 2)

    @property
    def control_period(self) -> float:
        return self.mpc.model.control_period
