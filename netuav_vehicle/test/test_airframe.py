"""Tests of the mixer, motor lag and drag against hand-worked cases and closed forms.

The X geometry by hand: rotors at body (x, y) = (+d, -d), (-d, -d), (-d, +d), (+d, +d),
``d = arm_length / sqrt(2)``, reaction-torque signs -, +, -, +; a rotor at w rpm pushes
kf w^2. The motor is a first-order lag: under a held command c, w(t) = c + (w(0) - c) e^(-t/tau).
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from netuav_vehicle.airframe import Airframe, Mixer, Motors, drag_force
from netuav_vehicle.profiles import GRAVITY, get_profile

AGILE = get_profile("crazyflie_agile")
LEVEL = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
YAW_90 = (0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)  # body x along world y
D = AGILE.arm_length / math.sqrt(2.0)
K_YAW = AGILE.km / AGILE.kf
HOVER_RPM = math.sqrt(AGILE.mass * GRAVITY / (4.0 * AGILE.kf))


def test_mixer_shares_pure_thrust_equally() -> None:
    assert Mixer(AGILE).rotor_thrusts(0.4, 0.0, 0.0, 0.0) == pytest.approx((0.1, 0.1, 0.1, 0.1))


def test_mixer_rolls_with_the_left_rotors() -> None:
    """A roll torque tx comes from rotors 2, 3 (y = +d) pushing tx / (4 d) more, 0, 1 as much less."""
    f = Mixer(AGILE).rotor_thrusts(0.4, 1e-3, 0.0, 0.0)
    extra = 1e-3 / (4.0 * D)
    assert f == pytest.approx((0.1 - extra, 0.1 - extra, 0.1 + extra, 0.1 + extra))


@pytest.mark.parametrize("command", [(0.3, 1e-3, -2e-3, 5e-5), (0.26, -4e-4, 1e-4, -1e-5)])
def test_mixer_inverse_maps_back_the_commanded_thrust_and_torques(command: tuple[float, ...]) -> None:
    """Summing the rotor forces and their moments about the centre by hand gives the command back."""
    f0, f1, f2, f3 = Mixer(AGILE).rotor_thrusts(*command)
    by_hand = (
        f0 + f1 + f2 + f3,
        D * (f2 + f3) - D * (f0 + f1),  # moment about x: y times force
        D * (f1 + f2) - D * (f0 + f3),  # moment about y: -x times force
        K_YAW * (f1 + f3 - f0 - f2),
    )
    assert by_hand == pytest.approx(command, rel=1e-12, abs=1e-15)
    assert Mixer(AGILE).wrench(f0, f1, f2, f3) == pytest.approx(command, rel=1e-12, abs=1e-15)


def test_wrench_of_one_front_right_rotor() -> None:
    """One newton at (+d, -d), reaction sign -: thrust 1, torque (-d, -d, -km/kf)."""
    assert Mixer(AGILE).wrench(1.0, 0.0, 0.0, 0.0) == pytest.approx((1.0, -D, -D, -K_YAW))


def test_speed_command_of_the_weight_is_the_hover_speed() -> None:
    assert Mixer(AGILE).speed_commands(AGILE.mass * GRAVITY, 0.0, 0.0, 0.0) == pytest.approx((HOVER_RPM,) * 4)


def test_speed_commands_saturate_at_zero_and_max_rpm() -> None:
    mixer = Mixer(AGILE)
    assert mixer.speed_commands(100.0, 0.0, 0.0, 0.0) == (AGILE.max_rpm,) * 4
    assert mixer.speed_commands(-1.0, 0.0, 0.0, 0.0) == (0.0,) * 4
    # A roll torque larger than the thrust can carry: rotors 0, 1 would need negative thrust.
    w = mixer.speed_commands(0.1, 1.0, 0.0, 0.0)
    assert w[0] == w[1] == 0.0
    assert w[2] == w[3] == AGILE.max_rpm


def test_motors_start_at_hover_speed() -> None:
    assert Motors(AGILE, 1.0 / 240).speeds == pytest.approx((HOVER_RPM,) * 4)


def test_first_order_lag_after_one_step_equals_the_closed_form() -> None:
    dt = 1.0 / 240
    motors = Motors(AGILE, dt)
    commands = (0.0, 10000.0, 15000.0, AGILE.max_rpm)
    decay = math.exp(-dt / AGILE.motor_time_constant)
    expected = tuple(c + (HOVER_RPM - c) * decay for c in commands)
    assert motors.step(commands) == pytest.approx(expected, rel=1e-12)
    assert motors.speeds == pytest.approx(expected, rel=1e-12)


def test_first_order_lag_after_one_time_constant_closes_63_percent() -> None:
    tau = AGILE.motor_time_constant
    dt = tau / 50
    motors = Motors(AGILE, dt)
    for _ in range(50):
        speeds = motors.step((0.0, 0.0, 0.0, 0.0))
    assert speeds == pytest.approx((HOVER_RPM * math.exp(-1.0),) * 4, rel=1e-9)


def test_drag_opposes_the_airspeed() -> None:
    assert drag_force(0.01, 1.0, 2.0, 3.0, 0.5, 0.0) == pytest.approx((-0.005, -0.02, -0.03))
    assert drag_force(0.01, 2.0, -1.0, 0.0, 2.0, -1.0) == (0.0, 0.0, 0.0)  # moving with the wind


def test_level_hover_wrench_carries_the_weight() -> None:
    force, torque = Airframe(AGILE).wrench(LEVEL, (HOVER_RPM,) * 4, 0.0, 0.0, 0.0)
    assert force == pytest.approx((0.0, 0.0, AGILE.mass * GRAVITY))
    assert torque == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)


def test_still_rotors_leave_the_drag_of_the_wind() -> None:
    airframe = Airframe(AGILE)
    airframe.wind = (3.0, -1.0)
    force, torque = airframe.wrench(LEVEL, (0.0,) * 4, 0.0, 0.0, 0.5)
    cd = AGILE.drag_coefficient
    assert force == pytest.approx((3.0 * cd, -1.0 * cd, -0.5 * cd))
    assert torque == (0.0, 0.0, 0.0)


def test_body_roll_torque_of_a_yawed_vehicle_points_along_world_y() -> None:
    """Rotors 2, 3 faster than 0, 1: body torque (2 d kf (b^2 - a^2), 0, 0); yawed 90 deg it is world +y."""
    a, b = 15000.0, 16000.0
    no_drag = dataclasses.replace(AGILE, drag_coefficient=0.0)
    force, torque = Airframe(no_drag).wrench(YAW_90, (a, a, b, b), 0.0, 0.0, 0.0)
    roll = 2.0 * D * AGILE.kf * (b * b - a * a)
    assert torque == pytest.approx((0.0, roll, 0.0), abs=1e-15)
    assert force == pytest.approx((0.0, 0.0, 2.0 * AGILE.kf * (a * a + b * b)))
