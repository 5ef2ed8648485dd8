"""Delays in control periods: the paper's "nearest integer" of f_l * tau.

Both sides of the link use it: the ground station's linear compensation
(eq. 4, round(f_l tau_d) terms) and the vehicle's input buffer (element
round(f_l tau_u) + 1, Sec. II-B).
"""

from __future__ import annotations

import math

__all__ = ["ROUNDING_TOLERANCE", "delay_steps"]

#: In control periods. An exact half period must round up although
#: 0.15 / 0.1 is 1.4999999999999998 in binary; 1e-6 of a period also absorbs
#: the nanosecond jitter of stamps taken from a real clock.
ROUNDING_TOLERANCE = 1e-6


def delay_steps(delay_s: float, control_period: float) -> int:
    """Nearest integer of ``delay_s / control_period``, halves rounded up.

    Parameters
    ----------
    delay_s : float
        Delay, s (finite, >= 0).
    control_period : float
        1 / f_l, s (finite, > 0).

    Returns
    -------
    int
        ``floor(delay_s / control_period + 0.5)``, with a tolerance of
        :data:`ROUNDING_TOLERANCE` periods (not Python's banker's rounding).

    Raises
    ------
    ValueError
        For a negative or non-finite delay or a non-positive period.
    """
    if not math.isfinite(control_period) or control_period <= 0:
        raise ValueError(f"control_period must be a finite number > 0, got {control_period!r}")
    if not math.isfinite(delay_s) or delay_s < 0:
        raise ValueError(f"delay_s must be a finite number >= 0, got {delay_s!r}")
    return int(math.floor(delay_s / control_period + 0.5 + ROUNDING_TOLERANCE))
