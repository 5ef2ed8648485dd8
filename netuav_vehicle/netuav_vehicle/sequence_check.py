"""Arrival checks of a received ControlSequence, ROS-free (used by the vehicle node).

:func:`check_sequence` returns ``None`` for an acceptable sequence, or a
``(reason, message)`` pair; ``reason`` is one of :data:`REJECT_REASONS` and is
what the node counts rejections by. ``duplicate`` and ``reordered`` are
decided after the check, by the buffer (a stamp equal to / older than the
held sequence's): the :class:`Offer` that
:meth:`netuav_vehicle.vehicle_core.VehicleCore.offer_sequence` returns.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence

__all__ = ["REJECT_REASONS", "Offer", "check_sequence"]


class Offer(enum.StrEnum):
    """What the input buffer did with a sequence that passed :func:`check_sequence`.

    A string enum: ``DUPLICATE`` and ``REORDERED`` are also reject reasons, counted
    and published (``rejected.<reason>`` on ``/diagnostics``) by their values.
    """

    ACCEPTED = "accepted"  # now the held sequence
    DUPLICATE = "duplicate"  # same stamp as the held one
    REORDERED = "reordered"  # older than the held one


REJECT_REASONS = (
    "wrong_uav_id",
    "wrong_control_period",
    "empty",
    "length_mismatch",
    "wrong_length",
    "non_finite",
    "out_of_range",
    "bad_stamp",
    "future_stamp",
    "stale_stamp",
    Offer.DUPLICATE.value,
    Offer.REORDERED.value,
    "invalid",
)


def check_sequence(
    *,
    uav_id: int,
    control_period: float,
    inputs_x: Sequence[float],
    inputs_y: Sequence[float],
    stamp_s: float,
    now_s: float,
    own_uav_id: int,
    own_period: float,
    expected_length: int | None = None,
    period_tolerance: float = 1e-6,
    input_bound: float = 1.0 + 1e-9,
    max_future_s: float = 1.0,
    max_age_s: float = 60.0,
    reference_x: Sequence[float] = (),
    reference_y: Sequence[float] = (),
) -> tuple[str, str] | None:
    """Validate one received sequence against this vehicle.

    Parameters
    ----------
    uav_id, control_period, inputs_x, inputs_y, stamp_s
        The message's fields (stamp in seconds).
    now_s : float
        Receiver's clock [s].
    own_uav_id, own_period : int, float
        This vehicle's id and control period.
    expected_length : int or None
        Required length (None or 0: any nonzero length).
    period_tolerance : float
        Allowed ``|control_period - own_period|`` [s].
    input_bound : float
        Largest allowed ``|u|`` per element and axis.
    max_future_s, max_age_s : float
        How far the stamp may lie ahead of / behind ``now_s`` [s].
    reference_x, reference_y : sequences of float
        The message's reference; must be finite (not used by the vehicle, but
        NaN in it marks a corrupt sender).

    Returns
    -------
    None or (str, str)
        ``None`` if acceptable, else ``(reason, human-readable message)``.
    """
    if not math.isfinite(float(now_s)):
        return "bad_stamp", f"receiver clock {now_s!r} is not finite"
    if int(uav_id) != int(own_uav_id):
        return "wrong_uav_id", f"uav_id {uav_id} is not this vehicle's id {own_uav_id}"
    period = float(control_period)
    if not (math.isfinite(period) and abs(period - own_period) <= period_tolerance):
        return "wrong_control_period", f"control_period {period!r} differs from own {own_period!r}"
    nx, ny = len(inputs_x), len(inputs_y)
    if nx == 0 or ny == 0:
        return "empty", f"inputs_x/inputs_y must not be empty (lengths {nx}, {ny})"
    if nx != ny:
        return "length_mismatch", f"inputs_x has {nx} elements but inputs_y {ny}"
    if expected_length and nx != expected_length:
        return "wrong_length", f"sequence has {nx} elements, expected_length is {expected_length}"
    biggest = 0.0
    for values in (inputs_x, inputs_y):
        for v in values:
            f = float(v)
            if not math.isfinite(f):
                return "non_finite", "inputs contain NaN or inf"
            biggest = max(biggest, abs(f))
    for values in (reference_x, reference_y):
        for v in values:
            if not math.isfinite(float(v)):
                return "non_finite", "reference contains NaN or inf"
    if biggest > input_bound:
        return "out_of_range", f"|u| = {biggest!r} exceeds the bound 1"
    stamp = float(stamp_s)
    if not math.isfinite(stamp):
        return "bad_stamp", f"stamp {stamp!r} is not finite"
    if stamp - now_s > max_future_s:
        return "future_stamp", f"stamp lies {stamp - now_s:.3f} s in the future (max {max_future_s} s)"
    if now_s - stamp > max_age_s:
        return "stale_stamp", f"stamp is {now_s - stamp:.3f} s old (max {max_age_s} s)"
    return None
