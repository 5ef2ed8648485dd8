"""What becomes of a received UAV state: the message check and the core's outcome for what passes it.

:func:`check_observation` is the ROS-free check of one received state message
(id, finiteness, range, stamp); :meth:`~netuav_ground.ground_core.GroundStationCore.offer_observation`
then classifies what survives as an :class:`ObservationOutcome`: ``accepted``,
``duplicate`` (stamp equal to the newest held), ``reordered`` (older than the
newest held: it still feeds the learner, but not the MPC) or ``malformed``.
The ground node counts drops by these names.
"""

from __future__ import annotations

import math
from enum import StrEnum

__all__ = ["ObservationOutcome", "OBSERVATION_REJECT_REASONS", "MAX_POSITION_M", "MAX_FUTURE_S", "MAX_AGE_S",
           "check_observation"]


class ObservationOutcome(StrEnum):
    """What :meth:`~netuav_ground.ground_core.GroundStationCore.offer_observation` did with an observation.

    The values are the names the ground node counts and logs drops by.
    """

    #: Now the UAV's newest observation.
    ACCEPTED = "accepted"
    #: Older than the newest held: used for learning only.
    REORDERED = "reordered"
    #: The stamp of the newest held: ignored.
    DUPLICATE = "duplicate"
    #: Bad index, shape or non-finite values: ignored, counted in ``GroundStationCore.rejected``.
    MALFORMED = "malformed"


#: Why a received state message is dropped (the ground node counts by these).
#: ``reordered`` observations are not counted as rejected: they still train
#: the learner, and random delays reorder packets in normal operation.
OBSERVATION_REJECT_REASONS = ("wrong_uav_id", "non_finite", "out_of_range", "future_stamp", "stale_stamp",
                              ObservationOutcome.MALFORMED.value, ObservationOutcome.DUPLICATE.value)

#: Largest |x|, |y|, |z| of a plausible observation, m.
MAX_POSITION_M = 1e3
#: How far an observation stamp may lie ahead of / behind the receiver's clock, s.
MAX_FUTURE_S = 1.0
MAX_AGE_S = 60.0


def check_observation(
    *,
    uav_id: int,
    expected_uav_id: int,
    stamp_s: float,
    now_s: float,
    position: tuple[float, float, float],
    other_fields: tuple[float, ...] = (),
    max_position_m: float = MAX_POSITION_M,
    max_future_s: float = MAX_FUTURE_S,
    max_age_s: float = MAX_AGE_S,
) -> tuple[str, str] | None:
    """Validate one received UAV state; None if usable, else ``(reason, message)``.

    ``other_fields`` are further numeric fields of the message (attitude,
    velocity, applied input, uplink delay) that must be finite as well: a
    message with any NaN/inf is not trusted.
    """
    if int(uav_id) != int(expected_uav_id):
        return "wrong_uav_id", f"uav_id {uav_id} on the topic of UAV {expected_uav_id}"
    values = [float(v) for v in (*position, stamp_s, *other_fields)]
    if not all(math.isfinite(v) for v in values):
        return "non_finite", f"UAV {expected_uav_id}: a field is NaN or infinite"
    if any(abs(float(v)) > max_position_m for v in position):
        return "out_of_range", f"UAV {expected_uav_id}: position {tuple(position)} beyond {max_position_m:g} m"
    if stamp_s > now_s + max_future_s:
        return "future_stamp", (f"UAV {expected_uav_id}: stamp {stamp_s:.3f} lies {stamp_s - now_s:.3f} s "
                                f"in the future (max {max_future_s:g} s)")
    if stamp_s < now_s - max_age_s:
        return "stale_stamp", (f"UAV {expected_uav_id}: stamp {stamp_s:.3f} is {now_s - stamp_s:.3f} s old "
                               f"(max {max_age_s:g} s)")
    return None
