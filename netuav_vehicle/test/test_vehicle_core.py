"""Tests of VehicleCore: buffer selection and the trajectory reference it hands the quadrotor.

Planning model (paper eqs. 2-3): x(k+1) = x(k) + v u(k); with v = 0.05 and
u = (1, 0) the ``mismatched`` setpoint moves 0.05 m per tick, and the
``smoothed`` reference approaches v / T = 0.5 m/s through the agile profile's
jerk-limited smoother (5 m/s^2, 8 m/s^3: a 0.5 m/s step takes 2 sqrt(0.5 / 8)
= 0.5 s and lags 0.5 * 0.5 / 2 = 0.125 m behind the integrator).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from netuav_vehicle.profiles import get_profile
from netuav_vehicle.quadrotor import QuadrotorWorld
from netuav_vehicle.vehicle_core import Measurement, TickReport, VehicleCore
from netuav_vehicle.wind import WindConfig, WindModel

T = 0.1
STEPS_PER_TICK = 24  # 240 Hz physics, 10 Hz control


@pytest.fixture
def world() -> Iterator[QuadrotorWorld]:
    with QuadrotorWorld(physics_hz=240) as w:
        yield w


def _core(world: QuadrotorWorld, start: tuple[float, float, float] = (1.0, -2.0, 1.0),
          **kwargs: Any) -> VehicleCore:
    quad = world.add_vehicle(get_profile("crazyflie_agile"), start)
    return VehicleCore(uav_id=3, quad=quad, control_period=T, v=0.05, altitude=1.0, **kwargs)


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
    """Mismatched: the setpoint is exactly the integrator s(k) = s(0) + v sum u, handed over as a position."""
    core = _core(world, tracking="mismatched")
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
    assert core.quad.position_setpoint == pytest.approx((1.5, -2.0, 1.0))


def test_one_sequence_is_walked_then_setpoint_holds(world: QuadrotorWorld) -> None:
    core = _core(world, (0.0, 0.0, 1.0), tracking="mismatched")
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
    core = _core(world, (0.0, 0.0, 1.0), tracking="mismatched")
    seq = np.array([[0.1 * j, 0.0] for j in range(1, 11)])
    core.receive_sequence(5.0, seq)
    rep = core.control_tick(5.3)  # tau_u = 0.3 s -> 3 periods -> element 4
    assert rep.index == 4 and rep.input == pytest.approx((0.4, 0.0))
    assert rep.uplink_delay_s == pytest.approx(0.3)
    assert rep.setpoint[0] == pytest.approx(0.05 * 0.4)
    rep = core.control_tick(5.75)  # 7.5 periods -> 8 -> element 9
    assert rep.index == 9 and rep.input == pytest.approx((0.9, 0.0))


def test_smoothed_reference_ramps_up_and_the_quad_follows_it(world: QuadrotorWorld) -> None:
    """Constant u = (1, 0): the reference reaches 0.5 m/s with the smoother's lag; the quadrotor tracks it."""
    core = _core(world, tracking="smoothed")
    u = np.tile((1.0, 0.0), (20, 1))
    errors = []
    now = 0.0
    for k in range(40):  # 4 simulated seconds
        core.receive_sequence(now, u, seq=k)
        rep = core.control_tick(now)
        world.step(STEPS_PER_TICK)
        now += T
        m = core.measure(now)
        np.testing.assert_allclose(m.setpoint, rep.setpoint)  # the reference at the end of the period
        if now >= 0.5 - 1e-9:  # arrived: the integrator's ramp, 0.125 m behind
            assert rep.setpoint[0] == pytest.approx(1.0 + 0.5 * now - 0.125, abs=1e-12)
        else:
            assert 1.0 < rep.setpoint[0] < 1.0 + 0.5 * now - 0.125 + 0.5 * (0.5 - now)  # behind the ramp
        assert rep.setpoint[1] == -2.0
        errors.append(float(np.linalg.norm(m.position[:2] - rep.setpoint[:2])))
        assert abs(m.position[2] - 1.0) < 0.05
    assert max(errors) < 0.03  # within a few cm while the reference accelerates
    assert max(errors[-10:]) < 0.002  # and on it once settled
    assert m.velocity[0] == pytest.approx(0.5, abs=0.01)
    # No more sequences: the held one runs out (19 elements left), then failsafe: the
    # reference comes to rest within 0.5 s, 0.125 m past where the ramp stopped, and holds exactly.
    reps = [core.control_tick(now + T * k) for k in range(30)]
    assert [r.failsafe for r in reps] == [False] * 19 + [True] * 11
    stopped = reps[18].setpoint[0]
    assert [r.setpoint[0] for r in reps[24:]] == [pytest.approx(stopped + 0.125, abs=1e-12)] * 6
    assert len({r.setpoint[0] for r in reps[24:]}) == 1


def test_retune_changes_the_gain_from_the_next_tick(world: QuadrotorWorld) -> None:
    core = _core(world, tracking="mismatched")
    core.receive_sequence(0.0, np.tile((1.0, 0.0), (20, 1)))
    core.control_tick(0.0)
    core.retune(0.1)
    assert core.control_tick(0.1).setpoint[0] == pytest.approx(1.0 + 0.05 + 0.1)
    with pytest.raises(ValueError, match="v must be"):
        core.retune(0.0)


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
    with pytest.raises(ValueError, match="tracking must be one of smoothed, mismatched"):
        VehicleCore(0, quad, tracking="feedforward")
    with pytest.raises(ValueError, match="expected_length"):
        VehicleCore(0, quad, expected_length=20).receive_sequence(0.0, np.zeros((5, 2)))


def _tick_lags(core: VehicleCore, world: QuadrotorWorld, u: tuple[float, float], seconds: float) -> np.ndarray:
    """Setpoint minus position (x) right after each control tick, zero-delay constant input."""
    lags = []
    for k in range(int(round(seconds / T))):
        now = T * k
        core.receive_sequence(now, np.tile(u, (20, 1)), seq=k)
        rep = core.control_tick(now)
        lags.append(rep.setpoint[0] - core.measure(now).position[0])
        world.step(STEPS_PER_TICK)
    return np.array(lags)


def test_mismatched_tracks_position_only_and_lags_the_ramp() -> None:
    """Steady lag behind the 0.5 m/s setpoint staircase of the mismatched vehicle (no feed-forward).

    Position loop (agile: kp 4, kd 3.2 on setpoint minus measured velocity, drag
    feed-forward c/m on the setpoint velocity): at a steady ramp the commanded
    acceleration equals the drag c v / m, so the lag is (kd + c/m) v / kp with
    the setpoint velocity 0.  The setpoint is a 10 Hz staircase sampled by the
    60 Hz outer loop: right after a tick it is v (T - T_outer) / 2 further
    ahead than on average.
    """
    with QuadrotorWorld(physics_hz=240) as world:
        core = _core(world, (0.0, 0.0, 1.0), tracking="mismatched")
        lags = _tick_lags(core, world, (1.0, 0.0), 12.0)
    expected = (3.2 + 0.01 / 0.027) * 0.5 / 4.0 + 0.5 * (T - 4.0 / 240.0) / 2.0
    assert lags[-30:].mean() == pytest.approx(expected, abs=0.002)
    assert np.ptp(lags[-30:]) < 0.002  # steady


def _hover_in_wind(wind: WindModel | None, profile: str = "crazyflie_agile",
                   seconds: float = 15.0) -> np.ndarray:
    """Positions (x, y) after each tick of a vehicle holding (0, 0, 1) (no plan: failsafe hold)."""
    with QuadrotorWorld(physics_hz=240) as world:
        quad = world.add_vehicle(get_profile(profile), (0.0, 0.0, 1.0))
        core = VehicleCore(1, quad, T, 0.05, 1.0, wind=wind)
        xy = []
        for k in range(int(round(seconds / T))):
            core.control_tick(T * k)
            world.step(STEPS_PER_TICK)
            xy.append(core.measure(T * (k + 1)).position[:2])
    return np.array(xy)


@pytest.mark.parametrize("profile", ["crazyflie_agile", "crazyflie_sluggish"])
def test_constant_wind_steady_offset(profile: str) -> None:
    """Drag on the airspeed c (w - v) against the P position loop: offset c w / (m kp) along w.

    Agile: 0.01 / (0.027 * 4) = 0.0926 m per m/s; sluggish 0.02 / (0.0324 * 1) = 0.617.
    """
    w = (1.0, -0.5)
    params = get_profile(profile)
    xy = _hover_in_wind(WindModel(WindConfig(mean_xy=w), [0, 1]), profile)
    gain = params.drag_coefficient / (params.mass * params.pos_xy.kp)
    assert gain == pytest.approx({"crazyflie_agile": 0.0926, "crazyflie_sluggish": 0.617}[profile], rel=1e-3)
    np.testing.assert_allclose(xy[-1], (gain * w[0], gain * w[1]), rtol=0.005)
    assert np.abs(xy[-20:] - xy[-1]).max() < 0.002  # holds: no further drift
    assert np.linalg.norm(xy[0]) < 0.5 * np.linalg.norm(xy[-1])  # got there by drifting


def test_still_air_wind_model_changes_nothing() -> None:
    """A zero-wind model gives bitwise the trajectory of a vehicle without one."""
    with_model = _hover_in_wind(WindModel(WindConfig(), [0, 1]), seconds=3.0)
    without = _hover_in_wind(None, seconds=3.0)
    assert np.array_equal(with_model, without)


def test_gusts_move_the_vehicle_reproducibly() -> None:
    cfg = WindConfig(gust_std=0.5, gust_time_constant=1.0)
    a, b = (_hover_in_wind(WindModel(cfg, [4, 1]), seconds=3.0) for _ in range(2))
    c = _hover_in_wind(WindModel(cfg, [4, 2]), seconds=3.0)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c, atol=1e-4)
    assert np.abs(a).max() > 1e-3


def test_wind_argument_is_checked(world: QuadrotorWorld) -> None:
    quad = world.add_vehicle(get_profile("crazyflie_agile"), (0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="wind"):
        VehicleCore(0, quad, wind=WindConfig())  # type: ignore[arg-type]
    for bad in ((math.nan, 0.0), (0.0, math.inf)):
        with pytest.raises(ValueError, match="wind"):
            quad.set_wind(*bad)
    quad.set_wind(1.0, 2)
    assert quad.wind == (1.0, 2.0)
