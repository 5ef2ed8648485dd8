"""Bad input at the vehicle core and sequence check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netuav_vehicle.profiles import get_profile
from netuav_vehicle.quadrotor import QuadrotorWorld
from netuav_vehicle.sequence_check import REJECT_REASONS, Offer, check_sequence
from netuav_vehicle.vehicle_core import VehicleCore


def _check(**kw):
    args = dict(uav_id=1, control_period=0.1, inputs_x=[0.5] * 4, inputs_y=[0.0] * 4, stamp_s=99.8, now_s=100.0,
                own_uav_id=1, own_period=0.1, expected_length=4)
    args.update(kw)
    return check_sequence(**args)


@pytest.mark.parametrize("kw,reason", [
    ({}, None),
    ({"reference_x": [1.0, math.nan]}, "non_finite"),
    ({"reference_y": [math.inf]}, "non_finite"),
    ({"now_s": math.nan}, "bad_stamp"),
    ({"stamp_s": math.nan}, "bad_stamp"),
    ({"stamp_s": 0.0}, "stale_stamp"),
    ({"stamp_s": 200.0}, "future_stamp"),
])
def test_check_sequence_extra_cases(kw, reason):
    problem = _check(**kw)
    assert (problem[0] if problem else None) == reason
    assert reason is None or reason in REJECT_REASONS


def test_reasons_include_buffer_outcomes():
    assert {"duplicate", "reordered", "invalid"} <= set(REJECT_REASONS)
    assert {Offer.DUPLICATE, Offer.REORDERED} <= set(REJECT_REASONS)
    # Plain strings: counters keyed by them print as 'reordered', not as the enum member.
    assert all(type(reason) is str for reason in REJECT_REASONS)


def test_offer_sequence_classifies_and_vehicle_does_not_move():
    with QuadrotorWorld(physics_hz=240) as world:
        quad = world.add_vehicle(get_profile("crazyflie_agile"), (0.0, 0.0, 1.0))
        core = VehicleCore(1, quad, 0.1, 0.05, 1.0, expected_length=3)
        zeros = np.zeros((3, 2))
        assert core.offer_sequence(10.0, zeros, 0) is Offer.ACCEPTED
        assert core.offer_sequence(10.0, np.ones((3, 2)), 1) is Offer.DUPLICATE
        assert core.offer_sequence(9.0, np.ones((3, 2)), 2) is Offer.REORDERED
        with pytest.raises(ValueError):
            core.offer_sequence(11.0, np.full((3, 2), np.nan), 3)
        with pytest.raises(ValueError):
            core.offer_sequence(11.0, np.ones((5, 2)), 4)
        assert core.buffer.latest_seq == 0 and core.buffer.accepted_count == 1
        for k in range(5):
            report = core.control_tick(10.0 + 0.1 * k)
            assert report.input == (0.0, 0.0)
            world.step(24)
        np.testing.assert_allclose(core.setpoint, (0.0, 0.0, 1.0))
        assert np.isfinite(quad.state().position).all()
