"""Tests of the cascaded controller's loops against hand-worked cases.

Each case picks gains that isolate one term (pure P, pure D, one integral step) so the
expected output is the term's textbook formula evaluated by hand, kp * error and so on.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from netuav_vehicle.controllers import (
    AttitudeController,
    CascadedController,
    PositionController,
    Setpoint,
    collective_thrust,
    limit_acceleration,
    shortest_angle,
    tilt_for_acceleration,
)
from netuav_vehicle.frames import Rotation
from netuav_vehicle.profiles import GRAVITY, PIDGains, QuadrotorParams, get_profile

AGILE = get_profile("crazyflie_agile")
LEVEL: Rotation = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
DT = 1.0 / 60


def _yawed(yaw: float) -> Rotation:
    c, s = math.cos(yaw), math.sin(yaw)
    return (c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)


def _rolled(phi: float) -> Rotation:
    c, s = math.cos(phi), math.sin(phi)
    return (1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)


def _params(**gains: PIDGains) -> QuadrotorParams:
    """The agile profile without drag, with the given gains."""
    return dataclasses.replace(AGILE, drag_coefficient=0.0, **gains)  # type: ignore[arg-type]


# ------------------------------------------------------------------ position loop
def test_hover_at_the_setpoint_asks_for_g_and_level() -> None:
    ctrl = PositionController(AGILE, DT)
    ctrl.update(Setpoint(1.0, 2.0, 3.0), 1.0, 2.0, 3.0, 0.0, 0.0, 0.0)
    s = ctrl.state
    assert (s.ax, s.ay, s.az, s.roll_d, s.pitch_d) == (0.0, 0.0, GRAVITY, 0.0, 0.0)


def test_pure_p_term_is_kp_times_the_error() -> None:
    params = _params(pos_xy=PIDGains(kp=2.0), pos_z=PIDGains(kp=3.0))
    ctrl = PositionController(params, DT)
    ctrl.update(Setpoint(0.5, -0.25, 1.1), 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    s = ctrl.state
    assert (s.ax, s.ay) == pytest.approx((2.0 * 0.5, 2.0 * -0.25))
    assert s.az == pytest.approx(3.0 * 0.1 + GRAVITY)


def test_d_term_damps_the_velocity_error() -> None:
    params = _params(pos_xy=PIDGains(kp=0.0, kd=1.5), pos_z=PIDGains(kp=0.0, kd=2.0))
    ctrl = PositionController(params, DT)
    ctrl.update(Setpoint(0.0, 0.0, 1.0, vx=0.4), 0.0, 0.0, 1.0, 0.0, 0.2, -0.1)
    s = ctrl.state
    assert (s.ax, s.ay, s.az) == pytest.approx((1.5 * 0.4, -1.5 * 0.2, 2.0 * 0.1 + GRAVITY))


def test_one_integral_step_adds_ki_error_dt_and_the_clamp_holds_i_limit() -> None:
    params = _params(pos_xy=PIDGains(kp=0.0), pos_z=PIDGains(kp=0.0, ki=2.0, i_limit=0.5))
    ctrl = PositionController(params, DT)
    sp = Setpoint(0.0, 0.0, 1.2)
    ctrl.update(sp, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    assert ctrl.state.az == pytest.approx(2.0 * 0.2 * DT + GRAVITY)
    for _ in range(1000):
        ctrl.update(sp, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    assert ctrl.state.iz == pytest.approx(0.5 / 2.0)
    assert ctrl.state.az == pytest.approx(0.5 + GRAVITY)


def test_drag_feed_forward_cancels_the_drag_at_the_setpoint_velocity() -> None:
    """On the setpoint, moving with it: the only output is c / m * v (and g)."""
    ctrl = CascadedController(AGILE, (0.0, 0.0, 1.0), 1.0 / 240, 4)
    ctrl.hold(0.0, 0.0, 1.0, 0.5, 0.0, 0.0)
    ctrl.position.update(ctrl.setpoint, 0.0, 0.0, 1.0, 0.5, 0.0, 0.0)
    assert ctrl.position.state.ax == pytest.approx(AGILE.drag_coefficient / AGILE.mass * 0.5)


def test_trajectory_setpoint_moves_on_by_its_kinematics() -> None:
    """At tau after it was set, p + v tau + a tau^2 / 2 + j tau^3 / 6, with a + j tau fed forward."""
    kp = 2.0
    params = _params(pos_xy=PIDGains(kp=kp), pos_z=PIDGains(kp=0.0))
    ctrl = PositionController(params, DT)
    p, v, a, j, tau = 1.0, 0.3, 0.2, 0.6, 0.5
    sp = Setpoint(p, 0.0, 1.0, vx=v, ax=a, jx=j, moving=True, since_set=tau)
    ctrl.update(sp, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    target = p + v * tau + a * tau**2 / 2 + j * tau**3 / 6
    assert ctrl.state.ax == pytest.approx(kp * target + (a + j * tau))


def test_saturated_horizontal_acceleration_equals_the_tilt_limit() -> None:
    ax, ay, az = limit_acceleration(30.0, 40.0, GRAVITY, math.tan(0.5))
    limit = GRAVITY * math.tan(0.5)
    assert math.hypot(ax, ay) == pytest.approx(limit)
    assert (ax / ay) == pytest.approx(30.0 / 40.0)  # direction kept
    assert az == GRAVITY


def test_acceleration_under_the_tilt_limit_passes_unchanged() -> None:
    assert limit_acceleration(1.0, -1.0, GRAVITY, math.tan(0.5)) == (1.0, -1.0, GRAVITY)


def test_commanded_descent_never_pulls_down() -> None:
    ax, ay, az = limit_acceleration(0.0, 0.0, -5.0, math.tan(0.5))
    assert (ax, ay, az) == (0.0, 0.0, 0.1 * GRAVITY)


def test_position_loop_saturates_a_far_setpoint_at_max_tilt() -> None:
    ctrl = PositionController(AGILE, DT)
    ctrl.update(Setpoint(100.0, 0.0, 1.0), 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    assert ctrl.state.pitch_d == pytest.approx(AGILE.max_tilt)
    assert ctrl.state.roll_d == 0.0


def test_tilt_for_acceleration_at_heading_zero_and_ninety() -> None:
    a = GRAVITY * math.tan(0.2)
    assert tilt_for_acceleration(a, 0.0, GRAVITY, 0.0) == pytest.approx((0.0, 0.2))
    # +y acceleration: pitch forward when facing north, roll right (negative) when facing east.
    assert tilt_for_acceleration(0.0, a, GRAVITY, 0.5 * math.pi) == pytest.approx((0.0, 0.2), abs=1e-15)
    roll, pitch = tilt_for_acceleration(0.0, a, GRAVITY, 0.0)
    assert pitch == 0.0
    assert roll == pytest.approx(-0.2)


# ------------------------------------------------------------------ thrust and attitude
def test_hover_thrust_equals_m_g_for_a_level_vehicle() -> None:
    assert collective_thrust(AGILE.mass, 0.0, 0.0, GRAVITY, LEVEL) == AGILE.mass * GRAVITY


def test_thrust_is_the_projection_on_body_z_and_never_negative() -> None:
    phi = 0.3
    assert collective_thrust(0.03, 0.0, 0.0, GRAVITY, _rolled(phi)) == pytest.approx(0.03 * GRAVITY * math.cos(phi))
    assert collective_thrust(0.03, 0.0, 0.0, -1.0, LEVEL) == 0.0


def test_attitude_pure_p_torque_is_inertia_kp_error() -> None:
    params = _params(att_rp=PIDGains(kp=100.0), att_yaw=PIDGains(kp=10.0))
    ctrl = AttitudeController(params, 1.0 / 240)
    tx, ty, tz = ctrl.update(LEVEL, 0.0, 0.0, 0.0, 0.1, -0.05, 0.2)
    assert (tx, ty, tz) == pytest.approx((AGILE.ixx * 100.0 * 0.1, AGILE.iyy * 100.0 * -0.05, AGILE.izz * 10.0 * 0.2))


def test_attitude_damping_acts_on_body_rates() -> None:
    """Yawed 90 deg, a world x rate is a body -y rate: pitch torque +iyy kd w."""
    params = _params(att_rp=PIDGains(kp=0.0, kd=20.0), att_yaw=PIDGains(kp=0.0, kd=5.0))
    ctrl = AttitudeController(params, 1.0 / 240)
    tx, ty, tz = ctrl.update(_yawed(0.5 * math.pi), 1.0, 0.0, 0.5, 0.0, 0.0, 0.5 * math.pi)
    assert (tx, ty, tz) == pytest.approx((0.0, AGILE.iyy * 20.0 * 1.0, -AGILE.izz * 5.0 * 0.5), abs=1e-15)


def test_yaw_error_goes_the_short_way_round() -> None:
    assert shortest_angle(6.0) == pytest.approx(6.0 - 2.0 * math.pi)
    assert shortest_angle(-6.0) == pytest.approx(2.0 * math.pi - 6.0)
    assert shortest_angle(1.0) == 1.0
    params = _params(att_yaw=PIDGains(kp=10.0))
    ctrl = AttitudeController(params, 1.0 / 240)
    _, _, tz = ctrl.update(_yawed(-3.0), 0.0, 0.0, 0.0, 0.0, 0.0, 3.0)
    assert tz == pytest.approx(AGILE.izz * 10.0 * (6.0 - 2.0 * math.pi))


# ------------------------------------------------------------------ the cascade
def test_level_vehicle_at_the_setpoint_commands_hover_speed() -> None:
    ctrl = CascadedController(AGILE, (0.0, 0.0, 1.0), 1.0 / 240, 4)
    commands = ctrl.step(LEVEL, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    hover = math.sqrt(AGILE.mass * GRAVITY / (4.0 * AGILE.kf))
    assert commands == pytest.approx((hover,) * 4)


def test_position_loop_runs_on_the_first_step_then_every_divider_steps() -> None:
    params = _params(pos_xy=PIDGains(kp=1.0), pos_z=PIDGains(kp=0.0))
    ctrl = CascadedController(params, (0.0, 0.0, 1.0), 1.0 / 240, 4)
    state = (0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    outputs = []
    for k in range(9):
        ctrl.hold(0.1 * (k + 1), 0.0, 1.0, 0.0, 0.0, 0.0)
        ctrl.step(LEVEL, *state)
        outputs.append(ctrl.position.state.ax)
    # Steps 1, 5, 9 (k = 0, 4, 8) see the setpoint of that step; the others keep the last output.
    assert outputs == pytest.approx([0.1, 0.1, 0.1, 0.1, 0.5, 0.5, 0.5, 0.5, 0.9])


def test_track_advances_the_trajectory_time_by_one_step_per_step() -> None:
    dt = 1.0 / 240
    ctrl = CascadedController(AGILE, (0.0, 0.0, 1.0), dt, 4)
    ctrl.track((0.0, 0.0, 1.0), 0.1, 0.0, 0.0, 0.0, 0.0, 0.0)
    for _ in range(6):
        ctrl.step(LEVEL, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert ctrl.setpoint.since_set == pytest.approx(6 * dt)
    ctrl.hold(0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    assert not ctrl.setpoint.moving


def test_yaw_setpoint_is_wrapped() -> None:
    ctrl = CascadedController(AGILE, (0.0, 0.0, 1.0), 1.0 / 240, 4)
    ctrl.set_yaw(3.0 * math.pi / 2)
    assert ctrl.setpoint.yaw == pytest.approx(-math.pi / 2)
