"""Tests of the body/world rotations against rotations worked by hand."""

from __future__ import annotations

import math

import pytest

from netuav_vehicle.frames import clamp, euler_from_quaternion, rotation_from_quaternion


def test_identity_quaternion_is_the_identity_matrix() -> None:
    assert rotation_from_quaternion(0.0, 0.0, 0.0, 1.0) == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def test_quarter_turn_in_yaw_takes_body_x_to_world_y() -> None:
    """q = (0, 0, sin 45deg, cos 45deg): R = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]."""
    h = math.sqrt(0.5)
    r = rotation_from_quaternion(0.0, 0.0, h, h)
    assert r == pytest.approx((0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0), abs=1e-15)


def test_roll_about_x_tilts_body_z_towards_minus_y() -> None:
    """Roll phi: body z in the world is (0, -sin phi, cos phi)."""
    phi = 0.3
    r = rotation_from_quaternion(math.sin(phi / 2), 0.0, 0.0, math.cos(phi / 2))
    assert (r[2], r[5], r[8]) == pytest.approx((0.0, -math.sin(phi), math.cos(phi)), abs=1e-15)


@pytest.mark.parametrize(("axis", "angle"), [(0, 0.3), (1, -0.4), (2, 2.5)])
def test_euler_angles_of_single_axis_rotations(axis: int, angle: float) -> None:
    q = [0.0, 0.0, 0.0, math.cos(angle / 2)]
    q[axis] = math.sin(angle / 2)
    expected = [0.0, 0.0, 0.0]
    expected[axis] = angle
    assert euler_from_quaternion(*q) == pytest.approx(tuple(expected), abs=1e-12)


def test_clamp_is_symmetric() -> None:
    assert clamp(5.0, 2.0) == 2.0
    assert clamp(-5.0, 2.0) == -2.0
    assert clamp(1.5, 2.0) == 1.5
    assert clamp(1.0, 0.0) == 0.0
