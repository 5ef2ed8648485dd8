"""Rotations between the body frame (FLU) and the world frame (ENU): pure arithmetic.

Attitude is roll/pitch/yaw of the ZYX (yaw-pitch-roll) convention, ``R = Rz Ry Rx``;
quaternions are ``(x, y, z, w)`` as pybullet gives them. Plain floats and ``math``
only: these run at every physics step.
"""

from __future__ import annotations

import math

__all__ = ["Rotation", "clamp", "euler_from_quaternion", "rotation_from_quaternion"]

#: A body->world rotation matrix, row-major: ``(r00, r01, r02, r10, r11, r12, r20, r21, r22)``.
#: Column 2 ``(r02, r12, r22)`` is the body z axis in the world.
Rotation = tuple[float, float, float, float, float, float, float, float, float]


def clamp(value: float, limit: float) -> float:
    """``value`` limited to ``[-limit, limit]`` (``limit >= 0``)."""
    return limit if value > limit else (-limit if value < -limit else value)


def rotation_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> Rotation:
    """Body->world rotation matrix of a unit quaternion (x, y, z, w)."""
    xx = qx * qx
    yy = qy * qy
    zz = qz * qz
    xy = qx * qy
    xz = qx * qz
    yz = qy * qz
    wxq = qw * qx
    wyq = qw * qy
    wzq = qw * qz
    return (
        1.0 - 2.0 * (yy + zz),
        2.0 * (xy - wzq),
        2.0 * (xz + wyq),
        2.0 * (xy + wzq),
        1.0 - 2.0 * (xx + zz),
        2.0 * (yz - wxq),
        2.0 * (xz - wyq),
        2.0 * (yz + wxq),
        1.0 - 2.0 * (xx + yy),
    )


def euler_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw (ZYX) from a unit quaternion (x, y, z, w)."""
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = 2.0 * (qw * qy - qz * qx)
    pitch = math.asin(clamp(s, 1.0))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw
