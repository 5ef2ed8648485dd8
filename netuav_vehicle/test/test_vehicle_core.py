"""Tests of VehicleCore: buffer selection + planning-model setpoint.

Planning model (paper eqs. 2-3): x(k+1) = x(k) + v u(k); with v = 0.05 and
u = (1, 0) the setpoint moves 0.05 m per tick.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from netuav_vehicle.profiles import get_profile
from netuav_vehicle.quadrotor import QuadrotorWorld
from netuav_vehicle.vehicle_core import Measurement, TickReport, VehicleCore

T = 0.1
STEPS_PER_TICK = 24  # 240 Hz physics, 10 Hz control


@pytest.fixture
def world() -> Iterator[QuadrotorWorld]:
    with QuadrotorWorld(physics_hz=240) as w:
        yield w


def _core(world: QuadrotorWorld, start: tuple[float, float, float] = (1.0, -2.0, 1.0)) -> VehicleCore:
    quad = world.add_vehicle(get_profile("crazyflie_agile"), start)
    return VehicleCore(uav_id=3, quad=quad, control_period=T, v=0.05, altitude=1.0)


def test_no_sequence_fails_safe_and_holds(world: QuadrotorWorld) -> None:
    core = _core(world)
    for k in range(5):
        rep = core.control_tick(0.1 * k)
        assert isinstance(rep, TickReport)
        assert rep.failsafe and rep.index == 0 and rep.input == (0.0, 0.0)
        np.testing.assert_allclose(rep.setpoint, (1.0, -2.0, 1.0))
        world.step(STEPS_PER_TICK)
    assert core.quad.position_setpoint == (1.0, -2.0, 1.0)
    assert np.linalg.norm(core.quad.state().position - (1.0, -2.0, 1.0)) < 1e-3


def test_constant_input_zero_delay_advances_v_per_tick(world: QuadrotorWorld) -> None:
    core = _core(world)
    u = np.tile((1.0, 0.0), (20, 1))
    xs = []
    for k in range(10):
        now = 0.1 * k
        assert core.receive_sequence(now, u, seq=k)  # fresh sequence, zero delay
        rep = core.control_tick(now)
        assert rep.index == 1 and not rep.failsafe and rep.input == (1.0, 0.0)
        xs.append(rep.setpoint[0])
    # 1.0 + 0.05 k for k = 1..10, by hand.
    np.testing.assert_allclose(xs, [1.05, 1.10, 1.15, 1.20, 1.25, 1.30, 1.35, 1.40, 1.45, 1.50])
    assert core.setpoint[1] == -2.0 and core.setpoint[2] == 1.0
    # Feed-forward: 0.05 m per 0.1 s = 0.5 m/s along x.
    assert core.quad.position_setpoint == pytest.approx((1.5, -2.0, 1.0))


def test_one_sequence_is_walked_then_setpoint_holds(world: QuadrotorWorld) -> None:
    core = _core(world, (0.0, 0.0, 1.0))
    # u_j = (0.1 j, -0.2 j), j = 1..4, sent once at t = 2.0.
    seq = np.array([[0.1, -0.2], [0.2, -0.4], [0.3, -0.6], [0.4, -0.8]])
    core.receive_sequence(2.0, seq)
    reps = [core.control_tick(2.0 + 0.1 * k) for k in range(7)]
    assert [r.index for r in reps] == [1, 2, 3, 4, 0, 0, 0]
    assert [r.failsafe for r in reps] == [False] * 4 + [True] * 3
    # x = 0.05 (0.1 + 0.2 + 0.3 + 0.4) = 0.05, y = 0.05 (-2.0) = -0.1.
    for r in reps[3:]:
        np.testing.assert_allclose(r.setpoint, (0.05, -0.1, 1.0), atol=1e-12)


def test_delayed_stamp_applies_the_matching_element(world: QuadrotorWorld) -> None:
    core = _core(world, (0.0, 0.0, 1.0))
    seq = np.array([[0.1 * j, 0.0] for j in range(1, 11)])
    core.receive_sequence(5.0, seq)
    rep = core.control_tick(5.3)  # tau_u = 0.3 s -> 3 periods -> element 4
    assert rep.index == 4 and rep.input == pytest.approx((0.4, 0.0))
    assert rep.uplink_delay_s == pytest.approx(0.3)
    assert rep.setpoint[0] == pytest.approx(0.05 * 0.4)
    rep = core.control_tick(5.75)  # 7.5 periods -> 8 -> element 9
    assert rep.index == 9 and rep.input == pytest.approx((0.9, 0.0))


def test_quad_follows_the_setpoint_ramp(world: QuadrotorWorld) -> None:
    core = _core(world, (0.0, 0.0, 1.0))
    u = np.tile((1.0, -0.5), (20, 1))  # 0.5 m/s east, 0.25 m/s south
    errors = []
    now = 0.0
    for k in range(40):  # 4 simulated seconds
        core.receive_sequence(now, u, seq=k)
        rep = core.control_tick(now)
        world.step(STEPS_PER_TICK)
        now += T
        m = core.measure(now)
        if k >= 10:  # after the first second of transient
            errors.append(float(np.linalg.norm(m.position[:2] - rep.setpoint[:2])))
        assert abs(m.position[2] - 1.0) < 0.05
        assert np.all(np.abs(m.attitude[:2]) < 0.3)
    # The setpoint jumps 0.056 m per tick; the vehicle stays within that step.
    assert max(errors) < 0.06
    assert core.setpoint[:2] == pytest.approx((2.0, -1.0))
    assert core.measure(now).position[:2] == pytest.approx((2.0, -1.0), abs=0.07)


def test_measure_reports_state_and_latest_tick(world: QuadrotorWorld) -> None:
    core = _core(world)
    m0 = core.measure(0.0)
    assert isinstance(m0, Measurement)
    assert m0.uav_id == 3 and m0.seq == 0 and m0.failsafe and m0.buffer_index == 0
    assert m0.position.shape == (3,) and m0.attitude.shape == (3,) and m0.velocity.shape == (3,)
    np.testing.assert_allclose(m0.position, (1.0, -2.0, 1.0), atol=1e-9)
    core.receive_sequence(0.0, np.array([[0.2, 0.4], [0.0, 0.0]]))
    core.control_tick(0.1)
    m1 = core.measure(0.1)
    assert m1.seq == 1 and m1.stamp == 0.1
    assert m1.buffer_index == 2 and not m1.failsafe and m1.applied_input == (0.0, 0.0)
    with pytest.raises(ValueError, match="now_s"):
        core.measure(math.nan)


def test_rejects_bad_sequences_and_arguments(world: QuadrotorWorld) -> None:
    core = _core(world)
    with pytest.raises(ValueError):
        core.receive_sequence(0.0, np.array([[math.nan, 0.0]]))
    with pytest.raises(ValueError):
        core.receive_sequence(0.0, np.zeros((3, 1)))
    with pytest.raises(ValueError, match="now_s"):
        core.control_tick(math.inf)
    assert core.buffer.rejected_invalid_count == 2
    quad = core.quad
    for kwargs in ({"v": 0.0}, {"v": math.nan}, {"altitude": -1.0}, {"control_period": 0.0}):
        with pytest.raises(ValueError):
            VehicleCore(0, quad, **kwargs)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="uav_id"):
        VehicleCore(-1, quad)
    with pytest.raises(ValueError, match="expected_length"):
        VehicleCore(0, quad, expected_length=20).receive_sequence(0.0, np.zeros((5, 2)))
