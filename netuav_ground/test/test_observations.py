"""The received-state check and the outcome names the ground node counts by."""

from __future__ import annotations

import math

import pytest

from netuav_ground.observations import OBSERVATION_REJECT_REASONS, ObservationOutcome, check_observation

NOW = 1000.0


def _check(**kw):
    args = dict(uav_id=1, expected_uav_id=1, stamp_s=NOW - 0.5, now_s=NOW, position=(0.0, 0.0, 1.0))
    args.update(kw)
    return check_observation(**args)


@pytest.mark.parametrize("kw,reason", [
    ({}, None),
    ({"uav_id": 7}, "wrong_uav_id"),
    ({"position": (math.nan, 0.0, 1.0)}, "non_finite"),
    ({"position": (0.0, 0.0, math.inf)}, "non_finite"),
    ({"other_fields": (0.0, -math.inf)}, "non_finite"),
    ({"stamp_s": math.nan}, "non_finite"),
    ({"position": (5000.0, 0.0, 1.0)}, "out_of_range"),
    ({"stamp_s": NOW + 2.0}, "future_stamp"),
    ({"stamp_s": NOW + 0.5}, None),
    ({"stamp_s": 0.0}, "stale_stamp"),
])
def test_check_observation(kw, reason):
    problem = _check(**kw)
    assert (problem[0] if problem else None) == reason
    if problem:
        assert problem[0] in OBSERVATION_REJECT_REASONS and problem[1]


def test_outcomes_keep_the_names_the_node_counts_and_logs():
    """The values are published as per-reason count keys and in log lines, so they must not change."""
    assert [o.value for o in ObservationOutcome] == ["accepted", "reordered", "duplicate", "malformed"]
    assert f"{ObservationOutcome.REORDERED}" == str(ObservationOutcome.REORDERED) == "reordered"
    assert ObservationOutcome("duplicate") is ObservationOutcome.DUPLICATE
    assert {ObservationOutcome.MALFORMED.value, ObservationOutcome.DUPLICATE.value} <= set(OBSERVATION_REJECT_REASONS)
    assert ObservationOutcome.REORDERED.value not in OBSERVATION_REJECT_REASONS
