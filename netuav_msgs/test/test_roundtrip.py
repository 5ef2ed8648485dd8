"""Construct, serialize and deserialize every netuav_msgs message."""

from __future__ import annotations

import math

import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message

from netuav_msgs.msg import ControlSequence, DelayRecord, GroundDiagnostics, UavState


def _roundtrip(msg):
    data = serialize_message(msg)
    assert isinstance(data, bytes) and len(data) > 0
    return deserialize_message(data, type(msg))


def test_uav_state_roundtrip():
    msg = UavState()
    msg.header.stamp = Time(sec=12, nanosec=345)
    msg.header.frame_id = "world"
    msg.uav_id = 2
    msg.seq = 2**40 + 7
    msg.position.x, msg.position.y, msg.position.z = 1.5, -2.25, 1.0
    msg.attitude.x, msg.attitude.z = 0.01, -math.pi / 2
    msg.velocity.y = 0.3
    msg.applied_input = [0.5, -1.0]
    msg.buffer_index = 8
    msg.uplink_delay = 0.74
    msg.failsafe = True
    out = _roundtrip(msg)
    assert out.header.stamp.sec == 12 and out.header.stamp.nanosec == 345
    assert out.header.frame_id == "world"
    assert (out.uav_id, out.seq, out.buffer_index, out.failsafe) == (2, 2**40 + 7, 8, True)
    assert (out.position.x, out.position.y, out.position.z) == (1.5, -2.25, 1.0)
    assert out.attitude.z == -math.pi / 2 and out.velocity.y == 0.3
    assert list(out.applied_input) == [0.5, -1.0]
    assert out.uplink_delay == 0.74


def test_control_sequence_roundtrip():
    msg = ControlSequence()
    msg.header.stamp = Time(sec=3, nanosec=100_000_000)
    msg.uav_id = 1
    msg.seq = 99
    msg.control_period = 0.1
    msg.inputs_x = [0.1 * j for j in range(20)]
    msg.inputs_y = [-0.05 * j for j in range(20)]
    msg.reference_x = [2.0] * 20
    msg.reference_y = [-2.0] * 20
    out = _roundtrip(msg)
    assert out.control_period == 0.1 and out.seq == 99 and out.uav_id == 1
    assert list(out.inputs_x) == pytest.approx([0.1 * j for j in range(20)], abs=0)
    assert list(out.inputs_y) == [-0.05 * j for j in range(20)]
    assert list(out.reference_x) == [2.0] * 20 and list(out.reference_y) == [-2.0] * 20


def test_delay_record_roundtrip():
    msg = DelayRecord()
    msg.topic = "/ground/uav1/control"
    msg.output_topic = "/uav1/control"
    msg.uav_id = 1
    msg.seq = 5
    msg.direction = DelayRecord.DIRECTION_UPLINK
    msg.sent = Time(sec=10, nanosec=0)
    msg.sampled_delay = 0.7
    msg.scheduled_release = Time(sec=10, nanosec=700_000_000)
    msg.actual_release = Time(sec=10, nanosec=700_100_000)
    msg.dropped = False
    msg.reason = ""
    msg.size = 212
    out = _roundtrip(msg)
    assert DelayRecord.DIRECTION_DOWNLINK == 1 and out.direction == DelayRecord.DIRECTION_UPLINK
    assert out.topic == "/ground/uav1/control" and out.output_topic == "/uav1/control"
    assert out.scheduled_release.nanosec == 700_000_000 and out.actual_release.nanosec == 700_100_000
    assert (out.seq, out.size, out.dropped, out.sampled_delay) == (5, 212, False, 0.7)


def test_ground_diagnostics_roundtrip():
    msg = GroundDiagnostics()
    msg.step = 41
    msg.mpc_status = "solved"
    msg.solve_time_ms = 0.42
    msg.mpc_iterations = 25
    msg.compensation_mode = "online"
    msg.learner_samples = 3000
    msg.learner_last_update = Time(sec=4, nanosec=0)
    msg.learner_update_time_ms = 3.5
    msg.uav_ids = [1, 2]
    msg.estimate_x = [0.5, 0.6]
    msg.estimate_y = [-0.5, -0.4]
    msg.observation_age = [2.4, 2.6]
    msg.active = [True, False]
    msg.rejected_messages = 3
    out = _roundtrip(msg)
    assert (out.step, out.mpc_status, out.mpc_iterations) == (41, "solved", 25)
    assert out.compensation_mode == "online" and out.learner_samples == 3000
    assert list(out.uav_ids) == [1, 2] and list(out.active) == [True, False]
    assert list(out.estimate_x) == [0.5, 0.6] and list(out.estimate_y) == [-0.5, -0.4]
    assert list(out.observation_age) == [2.4, 2.6] and out.rejected_messages == 3

