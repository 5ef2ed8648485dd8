"""The vehicle's cores when ROS time jumps (a looping player under use_sim_time)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from netuav_vehicle.input_buffer import InputBuffer
from netuav_vehicle.profiles import get_profile
from netuav_vehicle.quadrotor import QuadrotorWorld
from netuav_vehicle.sequence_check import Offer
from netuav_vehicle.vehicle_core import VehicleCore
from netuav_vehicle.wind import WindConfig, WindModel

T = 0.1
PLAN = np.full((20, 2), 0.5)


def test_backward_jump_drops_the_held_plan_and_takes_the_next() -> None:
    buf = InputBuffer(T)
    assert buf.offer(100.0, PLAN, seq=1)
    assert not buf.offer(50.0, PLAN, seq=2)  # without the jump: older than the held one, refused
    assert buf.on_clock_jump(-60.0) is True
    assert not buf.has_sequence
    assert buf.select(40.0).failsafe  # nothing held: hold position until the next plan
    assert buf.offer(40.05, PLAN, seq=3)  # the first plan on the new timeline is taken
    out = buf.select(40.1)
    assert not out.failsafe and out.input == (0.5, 0.5)


def test_forward_jump_is_a_gap() -> None:
    buf = InputBuffer(T)
    assert buf.offer(100.0, PLAN, seq=1)
    assert buf.on_clock_jump(30.0) is False
    assert buf.has_sequence
    out = buf.select(130.0)
    assert out.failsafe and out.reason == "exhausted"  # the plan ran out as after any gap


@pytest.fixture
def world() -> Iterator[QuadrotorWorld]:
    with QuadrotorWorld(physics_hz=240) as w:
        yield w


def test_vehicle_core_with_gusts_ticks_on_after_a_backward_jump(world: QuadrotorWorld) -> None:
    """The wind's gust process refuses time going back; the jump moves its time, so ticks stay finite."""
    wind = WindModel(WindConfig(mean_xy=(0.5, 0.0), gust_std=0.3, gust_time_constant=2.0), [1, 1])
    core = VehicleCore(1, world.add_vehicle(get_profile("crazyflie_agile"), (0.0, 0.0, 1.0)), T, 0.05, 1.0,
                       wind=wind)
    core.receive_sequence(100.0, PLAN)
    for k in range(5):
        core.control_tick(100.0 + k * T)
    with pytest.raises(ValueError, match="go back"):
        core.control_tick(40.0)  # what a jump did before it was handled
    assert "dropped" in core.on_clock_jump(-60.5)  # the clock at 100.45 s set to 39.95 s
    for k in range(5):
        report = core.control_tick(40.0 + k * T)
        assert report.failsafe and np.all(np.isfinite(report.setpoint))
    assert core.offer_sequence(40.45, PLAN) is Offer.ACCEPTED
    report = core.control_tick(40.5)
    assert not report.failsafe and report.input == (0.5, 0.5)
    assert core.on_clock_jump(5.0) == "treated as a gap"
