"""The writer: bags mcap's own reader and mcap_ros2 decode, its errors, rclpy's bytes."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory
from sample_bags import POSE, STRING, T0, add_topics, encoder, write_sample_bag

from netuav_bag import msg_definitions as md
from netuav_bag.rosbag2 import (
    Rosbag2McapReader,
    Rosbag2McapWriter,
    offered_qos_yaml,
)


def test_written_bag_read_by_mcap_reader(tmp_path: Path) -> None:
    bag = tmp_path / "run1"
    write_sample_bag(bag)
    mcap_path = bag / "run1_0.mcap"
    assert mcap_path.is_file()

    with open(mcap_path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 80
        assert summary.statistics.message_start_time == T0
        assert summary.statistics.message_end_time == T0 + 98 * 1000
        assert summary.chunk_indexes and all(ci.message_index_offsets for ci in summary.chunk_indexes)
        assert {s.name: s.encoding for s in summary.schemas.values()} == {STRING: "ros2msg", POSE: "ros2msg"}
        by_topic = {c.topic: c for c in summary.channels.values()}
        assert set(by_topic) == {"/chatter", "/uav1/pose"}
        for ch in by_topic.values():
            assert ch.message_encoding == "cdr"
            assert set(ch.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            assert isinstance(yaml.safe_load(ch.metadata["offered_qos_profiles"]), list)
        assert by_topic["/uav1/pose"].metadata["topic_type_hash"] == md.type_hash(POSE)
        counts = summary.statistics.channel_message_counts
        assert counts[by_topic["/chatter"].id] == 50 and counts[by_topic["/uav1/pose"].id] == 30
        schema = summary.schemas[by_topic["/uav1/pose"].schema_id]
        assert schema.data.decode() == md.message_definition(POSE)

        strings, poses, seqs = [], [], []
        last = -1
        for _schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            assert message.log_time >= last
            last = message.log_time
            if channel.topic == "/chatter":
                strings.append(decoded.data)
                assert message.publish_time == message.log_time - 7
                seqs.append(message.sequence)
            else:
                poses.append(decoded)
                assert message.publish_time == message.log_time
        assert strings == [f"msg {i}" for i in range(50)]
        assert seqs == list(range(50))
        assert [p.header.stamp.sec for p in poses] == list(range(30))
        assert poses[7].header.frame_id == "uav1" and poses[7].pose.position.y == -3.5

        meta = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        assert len(meta) == 1
        serialized = yaml.safe_load(meta[0].metadata["serialized_metadata"])
        assert serialized["version"] == 9 and serialized["message_count"] == 80

    # whole-file structural + CRC check with the streaming reader
    with open(mcap_path, "rb") as fh:
        n = sum(1 for _ in NonSeekingReader(fh, validate_crcs=True).iter_messages())
    assert n == 80


def test_out_of_order_log_times(tmp_path: Path) -> None:
    enc = encoder(STRING)
    bag = tmp_path / "ooo"
    with Rosbag2McapWriter(bag, chunk_size=200) as w:
        add_topics(w)
        times = [50, 10, 40, 20, 30, 0, 60, 5]
        for t in times:
            w.write("/chatter", enc({"data": str(t)}), T0 + t)
    assert [m[2] - T0 for m in Rosbag2McapReader(bag).messages()] == sorted(times)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["starting_time"]["nanoseconds_since_epoch"] == T0
    assert info["duration"]["nanoseconds"] == 60


def test_writer_errors_and_idempotence(tmp_path: Path) -> None:
    bag = tmp_path / "b"
    bag.mkdir()
    (bag / "junk").write_text("x")
    with pytest.raises(FileExistsError):
        Rosbag2McapWriter(bag)

    bag2 = tmp_path / "empty_ok"
    bag2.mkdir()
    w = Rosbag2McapWriter(bag2)
    cid = w.add_topic("/chatter", STRING, md.message_definition(STRING), md.type_hash(STRING), offered_qos_yaml())
    assert (
        w.add_topic("/chatter", STRING, md.message_definition(STRING), md.type_hash(STRING), offered_qos_yaml()) == cid
    )
    with pytest.raises(ValueError):
        w.add_topic("/chatter", POSE, md.message_definition(POSE), md.type_hash(POSE), offered_qos_yaml())
    with pytest.raises(KeyError):
        w.write("/nope", b"", T0)
    w.close()
    w.close()
    assert w.closed
    with pytest.raises(ValueError):
        w.write("/chatter", b"\x00\x01\x00\x00\x01\x00\x00\x00\x00", T0)
    r = Rosbag2McapReader(bag2)
    assert r.topics()["/chatter"].count == 0
    assert list(r.messages()) == []


def test_rclpy_serialized_bytes(tmp_path: Path) -> None:
    pytest.importorskip("rclpy")
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    bag = tmp_path / "rclpy_bag"
    with Rosbag2McapWriter(bag) as w:
        add_topics(w)
        for i in range(5):
            w.write("/chatter", serialize_message(String(data=f"hi {i}")), T0 + i)
            p = PoseStamped()
            p.header.frame_id = "world"
            p.header.stamp.sec = i
            p.pose.position.x = 0.5 * i
            w.write("/uav1/pose", serialize_message(p), T0 + i)
    out = list(Rosbag2McapReader(bag).decoded())
    assert [o[1].data for o in out if o[0] == "/chatter"] == [f"hi {i}" for i in range(5)]
    poses = [o[1] for o in out if o[0] == "/uav1/pose"]
    assert [p.pose.position.x for p in poses] == [0.5 * i for i in range(5)]
    assert all(p.header.frame_id == "world" for p in poses)
