"""Arrival checks of received control sequences."""

from __future__ import annotations

import math

import pytest

from netuav_vehicle.sequence_check import REJECT_REASONS, check_sequence

BASE = dict(uav_id=1, control_period=0.1, inputs_x=[1.0, 0.5], inputs_y=[0.0, -1.0], stamp_s=100.0,
            now_s=100.2, own_uav_id=1, own_period=0.1)


def test_valid_sequence_passes():
    assert check_sequence(**BASE) is None
    assert check_sequence(**{**BASE, "inputs_x": [1.0 + 1e-12, 0.0]}) is None
    assert check_sequence(**{**BASE, "control_period": 0.1 + 5e-7}) is None
    assert check_sequence(**BASE, expected_length=2) is None


@pytest.mark.parametrize("change,reason", [
    ({"uav_id": 2}, "wrong_uav_id"),
    ({"control_period": 0.2}, "wrong_control_period"),
    ({"control_period": math.nan}, "wrong_control_period"),
    ({"inputs_x": [], "inputs_y": []}, "empty"),
    ({"inputs_y": [0.0]}, "length_mismatch"),
    ({"inputs_x": [math.nan, 0.0]}, "non_finite"),
    ({"inputs_y": [0.0, math.inf]}, "non_finite"),
    ({"inputs_x": [1.01, 0.0]}, "out_of_range"),
    ({"inputs_y": [0.0, -1.5]}, "out_of_range"),
    ({"stamp_s": 101.5}, "future_stamp"),
    ({"stamp_s": 30.0}, "stale_stamp"),
    ({"stamp_s": math.nan}, "bad_stamp"),
])
def test_invalid_sequences_are_rejected(change, reason):
    result = check_sequence(**{**BASE, **change})
    assert result is not None and result[0] == reason
    assert reason in REJECT_REASONS


def test_expected_length_enforced():
    result = check_sequence(**BASE, expected_length=3)
    assert result is not None and result[0] == "wrong_length"
