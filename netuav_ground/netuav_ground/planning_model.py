"""Trajectory-generation model of the ground station (paper eq. 2-3).

The planner does not know the UAV dynamics; it uses the simplified planar
model ``x(k+1) = A x(k) + B u(k)`` with ``A = I`` and ``B = v I`` (eq. 3),
where ``x`` is the x-y position and ``u`` the planning input.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from netuav_common.validation import positive_float

__all__ = ["PlanningModel"]


@dataclass(frozen=True)
class PlanningModel:
    """Planar single-integrator planning model (eq. 2-3).

    Parameters
    ----------
    v : float
        Input gain of ``B = v I`` (metres per step per unit input), > 0.
    control_period : float
        Control period in seconds, > 0; ``control_rate = 1 / control_period``
        is the paper's ``f_l``.
    """

    v: float = 0.05
    control_period: float = 0.1

    def __post_init__(self) -> None:
        for name in ("v", "control_period"):
            positive_float(getattr(self, name), name)

    @property
    def A(self) -> np.ndarray:
        """State matrix ``A = I`` (2x2), a fresh array on every access."""
        return np.eye(2)

    @property
    def B(self) -> np.ndarray:
        """Input matrix ``B = v I`` (2x2), a fresh array on every access."""
        return self.v * np.eye(2)

    @property
    def control_rate(self) -> float:
        """Control frequency ``f_l = 1 / control_period`` in Hz."""
        return 1.0 / self.control_period

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Propagate one step: ``A x + B u``.

        Parameters
        ----------
        x, u : array_like, shape (..., 2)
            States and inputs; leading dimensions broadcast.

        Returns
        -------
        np.ndarray, shape (..., 2)
            Next states.
        """
        x_arr = np.asarray(x, dtype=float)
        u_arr = np.asarray(u, dtype=float)
        if x_arr.shape[-1:] != (2,) or u_arr.shape[-1:] != (2,):
            raise ValueError(
                f"x and u must have a last dimension of size 2, got {x_arr.shape} and {u_arr.shape}"
            )
        return x_arr @ self.A.T + u_arr @ self.B.T
