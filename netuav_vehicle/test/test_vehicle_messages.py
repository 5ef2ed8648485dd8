"""The vehicle's messages against hand-worked rotations and the measurement they came from."""

from __future__ import annotations

import math

import numpy as np
import pytest

vm = pytest.importorskip("netuav_vehicle.vehicle_messages")  # needs the built message packages
from netuav_vehicle.vehicle_core import Measurement  # noqa: E402


def test_quaternion_and_body_velocity_of_a_quarter_turn_in_yaw():
    np.testing.assert_allclose(vm.quaternion_from_rpy(0.0, 0.0, math.pi / 2),
                               (0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)), atol=1e-12)
    # Heading +y (yaw 90 deg): a world +x velocity is to the vehicle's right, body -y (FLU).
    np.testing.assert_allclose(vm.body_velocity((0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0)), (0.0, -1.0, 0.0),
                               atol=1e-12)
    assert vm.base_link_frame("/fleet_a/uav3") == "fleet_a/uav3/base_link"
    assert vm.base_link_frame("/") == "base_link"


def test_measurement_messages_share_one_stamp_and_pose():
    m = Measurement(uav_id=2, seq=7, stamp=1.5, position=(1.0, -2.0, 1.0), attitude=(0.0, 0.0, 0.3),
                    velocity=(0.5, 0.0, 0.0), applied_input=(0.1, -0.1), buffer_index=3, failsafe=False,
                    setpoint=np.array((1.25, -2.5, 1.0)))
    state, pose, odom, tf = vm.measurement_messages(1_500_000_000, m, 0.7, "uav2/base_link")
    # The trajectory reference x* travels beside the position: the planner state of planner_state: reference.
    assert (state.reference.x, state.reference.y, state.reference.z) == (1.25, -2.5, 1.0)
    assert (state.position.x, state.position.y) == (1.0, -2.0)
    assert (state.header.stamp.sec, state.header.stamp.nanosec) == (1, 500_000_000)
    assert state.header.frame_id == "world" and state.uav_id == 2 and state.uplink_delay == 0.7
    assert odom.child_frame_id == tf.transforms[0].child_frame_id == "uav2/base_link"
    assert tf.transforms[0].transform.translation.y == pose.pose.position.y == -2.0
    assert odom.twist.twist.linear.x == pytest.approx(0.5 * math.cos(0.3))


def test_transform_batch_sends_one_message_per_round_of_vehicles():
    """Three vehicles: one TFMessage once each has a transform; a frame that comes again first flushes early."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from netuav_vehicle.vehicle_messages import TransformBatch

    sent: list[list[str]] = []
    batch = TransformBatch(3, lambda m: sent.append([t.child_frame_id for t in m.transforms]))

    def tf(frame: str) -> TFMessage:
        return TFMessage(transforms=[TransformStamped(child_frame_id=frame)])

    for frame in ("uav1/base_link", "uav2/base_link", "uav3/base_link"):
        batch.add(tf(frame))
    assert sent == [["uav1/base_link", "uav2/base_link", "uav3/base_link"]]
    batch.add(tf("uav2/base_link"))
    batch.add(tf("uav2/base_link"))  # uav2 ticked again before uav1 and uav3: what is held goes first
    assert sent[1:] == [["uav2/base_link"]]
    batch.flush()
    assert sent[2:] == [["uav2/base_link"]]
    batch.flush()  # nothing held: nothing sent
    assert len(sent) == 3
