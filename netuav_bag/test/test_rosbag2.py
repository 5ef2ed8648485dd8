"""Tests of netuav_bag.rosbag2, checked with mcap's own reader + mcap_ros2."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory

from netuav_bag import msg_definitions as md
from netuav_bag.rosbag2 import (
    QosProfile,
    Rosbag2McapReader,
    Rosbag2McapWriter,
    offered_qos_yaml,
    parse_offered_qos,
    recover_bag,
)


def _ros_prefix() -> str | None:
    candidates = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    candidates += [sys.prefix, "/tmp/probe/venv"]
    for prefix in candidates:
        if Path(prefix, "share/ament_index/resource_index/packages/geometry_msgs").exists():
            return prefix
    return None


ROS_PREFIX = _ros_prefix()
pytestmark = pytest.mark.skipif(ROS_PREFIX is None, reason="no ROS 2 share dirs installed")

STRING = "std_msgs/msg/String"
POSE = "geometry_msgs/msg/PoseStamped"
T0 = 1_700_000_000_000_000_000

EXPECTED_KEYS = [
    "version",
    "storage_identifier",
    "duration",
    "starting_time",
    "message_count",
    "topics_with_message_count",
    "compression_format",
    "compression_mode",
    "relative_file_paths",
    "files",
    "custom_data",
    "ros_distro",
]


@pytest.fixture(autouse=True)
def ament_prefix(monkeypatch: pytest.MonkeyPatch) -> str:
    assert ROS_PREFIX is not None
    monkeypatch.setenv("AMENT_PREFIX_PATH", ROS_PREFIX)
    return ROS_PREFIX


def _encoder(type_name: str) -> Any:
    return serialize_dynamic(type_name, md.message_definition(type_name))[type_name]


def _pose(i: int) -> dict[str, Any]:
    return {
        "header": {"stamp": {"sec": i, "nanosec": 1000 * i}, "frame_id": f"uav{i % 3}"},
        "pose": {
            "position": {"x": float(i), "y": -0.5 * i, "z": 10.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
        },
    }


def _add_topics(w: Rosbag2McapWriter) -> None:
    w.add_topic("/chatter", STRING, md.message_definition(STRING), md.type_hash(STRING), offered_qos_yaml())
    w.add_topic(
        "/uav1/pose",
        POSE,
        md.message_definition(POSE),
        md.type_hash(POSE),
        offered_qos_yaml("best_effort", "volatile", "keep_last", 5),
    )


def _write_sample_bag(bag: Path, n_str: int = 50, n_pose: int = 30, **kwargs: Any) -> None:
    enc_s, enc_p = _encoder(STRING), _encoder(POSE)
    with Rosbag2McapWriter(bag, **kwargs) as w:
        _add_topics(w)
        for i in range(max(n_str, n_pose)):
            if i < n_str:
                w.write("/chatter", enc_s({"data": f"msg {i}"}), T0 + 2 * i * 1000, T0 + 2 * i * 1000 - 7)
            if i < n_pose:
                w.write("/uav1/pose", enc_p(_pose(i)), T0 + (2 * i + 1) * 1000)


def test_offered_qos_yaml_format() -> None:
    assert offered_qos_yaml() == (
        "- history: keep_last\n"
        "  depth: 10\n"
        "  reliability: reliable\n"
        "  durability: volatile\n"
        "  deadline:\n"
        "    sec: 9223372036\n"
        "    nsec: 854775807\n"
        "  lifespan:\n"
        "    sec: 9223372036\n"
        "    nsec: 854775807\n"
        "  liveliness: automatic\n"
        "  liveliness_lease_duration:\n"
        "    sec: 9223372036\n"
        "    nsec: 854775807\n"
        "  avoid_ros_namespace_conventions: false"
    )
    parsed = parse_offered_qos(offered_qos_yaml("best_effort", "transient_local", "keep_all", 1))
    assert parsed == [QosProfile("keep_all", 1, "best_effort", "transient_local").to_dict()]
    with pytest.raises(ValueError):
        offered_qos_yaml("sometimes")


def test_written_bag_read_by_mcap_reader(tmp_path: Path) -> None:
    bag = tmp_path / "run1"
    _write_sample_bag(bag)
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


def test_metadata_yaml(tmp_path: Path) -> None:
    bag = tmp_path / "run2"
    _write_sample_bag(bag, custom_data={"scenario": "delay 200ms"})
    doc = yaml.safe_load((bag / "metadata.yaml").read_text())
    info = doc["rosbag2_bagfile_information"]
    assert list(info) == EXPECTED_KEYS
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["message_count"] == 80
    assert info["starting_time"] == {"nanoseconds_since_epoch": T0}
    assert info["duration"] == {"nanoseconds": 98 * 1000}
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["custom_data"] == {"scenario": "delay 200ms"}
    assert info["relative_file_paths"] == ["run2_0.mcap"]
    assert (bag / info["relative_file_paths"][0]).is_file()
    assert info["files"] == [
        {
            "path": "run2_0.mcap",
            "starting_time": {"nanoseconds_since_epoch": T0},
            "duration": {"nanoseconds": 98 * 1000},
            "message_count": 80,
        }
    ]
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert topics["/chatter"]["message_count"] == 50
    assert topics["/uav1/pose"]["message_count"] == 30
    pose_md = topics["/uav1/pose"]["topic_metadata"]
    assert list(pose_md) == ["name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"]
    assert pose_md["type"] == POSE and pose_md["serialization_format"] == "cdr"
    assert pose_md["type_description_hash"] == md.type_hash(POSE)
    assert pose_md["offered_qos_profiles"][0]["reliability"] == "best_effort"
    assert pose_md["offered_qos_profiles"][0]["depth"] == 5
    assert pose_md["offered_qos_profiles"] == parse_offered_qos(
        offered_qos_yaml("best_effort", "volatile", "keep_last", 5)
    )
    assert not list(bag.glob(".*"))  # no temp files left


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_reader_roundtrip(tmp_path: Path, compression: str) -> None:
    bag = tmp_path / f"rt_{compression}"
    _write_sample_bag(bag, compression=compression, chunk_size=512)
    r = Rosbag2McapReader(bag)
    topics = r.topics()
    assert topics["/chatter"].type == STRING and topics["/chatter"].count == 50
    assert topics["/uav1/pose"].count == 30
    assert parse_offered_qos(topics["/uav1/pose"].qos)[0]["reliability"] == "best_effort"
    assert topics["/uav1/pose"].type_hash == md.type_hash(POSE)
    msgs = list(r.messages())
    assert len(msgs) == 80
    assert [m[2] for m in msgs] == sorted(m[2] for m in msgs)
    assert [m[0] for m in r.messages(["/uav1/pose"])] == ["/uav1/pose"] * 30
    decoded = list(r.decoded(["/chatter"]))
    assert [d[1].data for d in decoded] == [f"msg {i}" for i in range(50)]
    assert decoded[3][2] == T0 + 6000


def test_out_of_order_log_times(tmp_path: Path) -> None:
    enc = _encoder(STRING)
    bag = tmp_path / "ooo"
    with Rosbag2McapWriter(bag, chunk_size=200) as w:
        _add_topics(w)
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


def test_empty_bag_metadata(tmp_path: Path) -> None:
    bag = tmp_path / "empty"
    Rosbag2McapWriter(bag).close()
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 0 and info["topics_with_message_count"] == []
    with open(bag / "empty_0.mcap", "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 0


def _expected_strings(n: int) -> list[str]:
    return [f"payload {i:05d} " + "x" * (i % 17) for i in range(n)]


def test_copy_while_open_reads_complete_chunks_and_recovers(tmp_path: Path) -> None:
    enc = _encoder(STRING)
    bag = tmp_path / "live"
    w = Rosbag2McapWriter(bag, chunk_size=2048)
    _add_topics(w)
    payloads = _expected_strings(1000)
    for i, p in enumerate(payloads):
        w.write("/chatter", enc({"data": p}), T0 + i)
    flushed = w.flushed_message_count
    assert 0 < flushed < 1000

    crashed = tmp_path / "crashed"
    crashed.mkdir()
    shutil.copyfile(w.mcap_path, crashed / "crashed_0.mcap")
    w.close()

    r = Rosbag2McapReader(crashed)
    assert r.complete[crashed / "crashed_0.mcap"] is False
    got = [d[1].data for d in r.decoded()]
    assert got == payloads[:flushed]
    assert r.topics()["/chatter"].count == flushed
    assert r.topics()["/uav1/pose"].count == 0

    report = recover_bag(crashed)
    assert report.messages_per_topic == {"/chatter": flushed, "/uav1/pose": 0}
    assert report.total_messages == flushed
    assert report.truncated and not report.had_summary
    with open(crashed / "crashed_0.mcap", "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == flushed
        assert summary.chunk_indexes
        assert {c.topic for c in summary.channels.values()} == {"/chatter", "/uav1/pose"}
        for ch in summary.channels.values():
            assert set(ch.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert [d.data for _, _, _, d in reader.iter_decoded_messages()] == payloads[:flushed]
    info = yaml.safe_load((crashed / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert list(info) == EXPECTED_KEYS
    assert info["message_count"] == flushed
    assert info["relative_file_paths"] == ["crashed_0.mcap"]
    assert Rosbag2McapReader(crashed).complete[crashed / "crashed_0.mcap"] is True
    assert not list(crashed.glob(".*"))


def test_truncated_last_chunk(tmp_path: Path) -> None:
    enc = _encoder(STRING)
    bag = tmp_path / "cut"
    payloads = _expected_strings(600)
    with Rosbag2McapWriter(bag, chunk_size=4096) as w:
        _add_topics(w)
        for i, p in enumerate(payloads):
            w.write("/chatter", enc({"data": p}), T0 + i)
    path = bag / "cut_0.mcap"
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and len(summary.chunk_indexes) >= 3
    last = max(summary.chunk_indexes, key=lambda ci: ci.chunk_start_offset)
    expected = [p for i, p in enumerate(payloads) if T0 + i < last.message_start_time]
    assert 0 < len(expected) < len(payloads)
    with open(path, "r+b") as fh:
        fh.truncate(last.chunk_start_offset + last.chunk_length // 2)
    (bag / "metadata.yaml").unlink()

    r = Rosbag2McapReader(bag)
    assert [d[1].data for d in r.decoded()] == expected
    assert [m[2] for m in r.messages()] == [T0 + i for i in range(len(expected))]

    report = recover_bag(bag)
    assert report.messages_per_topic["/chatter"] == len(expected)
    assert report.discarded_bytes > 0
    with open(path, "rb") as fh:
        summary2 = make_reader(fh).get_summary()
    assert summary2 is not None and summary2.statistics is not None
    assert summary2.statistics.message_count == len(expected)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == len(expected)
    assert info["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"][0]["depth"] == 10


def test_recover_complete_bag_is_lossless(tmp_path: Path) -> None:
    bag = tmp_path / "whole"
    _write_sample_bag(bag, custom_data={"k": "v"})
    before = list(Rosbag2McapReader(bag).messages())
    report = recover_bag(bag)
    assert report.had_summary and not report.truncated and report.discarded_bytes == 0
    assert list(Rosbag2McapReader(bag).messages()) == before
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["custom_data"] == {"k": "v"} and info["message_count"] == 80


def test_rclpy_serialized_bytes(tmp_path: Path) -> None:
    pytest.importorskip("rclpy")
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    bag = tmp_path / "rclpy_bag"
    with Rosbag2McapWriter(bag) as w:
        _add_topics(w)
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


def test_crash_before_first_chunk(tmp_path: Path) -> None:
    enc = _encoder(STRING)
    w = Rosbag2McapWriter(tmp_path / "early")
    _add_topics(w)
    w.write("/chatter", enc({"data": "lost"}), T0)
    crashed = tmp_path / "early_crash"
    crashed.mkdir()
    shutil.copyfile(w.mcap_path, crashed / "early_crash_0.mcap")
    w.close()
    assert list(Rosbag2McapReader(crashed).messages()) == []
    report = recover_bag(crashed)
    assert report.total_messages == 0 and report.messages_per_topic == {}
    info = yaml.safe_load((crashed / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 0


_CHILD = """
import os, signal, sys
from netuav_bag import msg_definitions as md
from netuav_bag.rosbag2 import Rosbag2McapWriter, offered_qos_yaml
from mcap_ros2._dynamic import serialize_dynamic
T = "std_msgs/msg/String"
enc = serialize_dynamic(T, md.message_definition(T))[T]
w = Rosbag2McapWriter(sys.argv[1], chunk_size=4096)
w.add_topic("/chatter", T, md.message_definition(T), md.type_hash(T), offered_qos_yaml())
for i in range(5000):
    w.write("/chatter", enc({"data": "m%d" % i}), 1000 + i)
with open(sys.argv[2], "w") as fh:
    fh.write(str(w.flushed_message_count))
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_sigkill_leaves_readable_bag(tmp_path: Path) -> None:
    import subprocess

    bag = tmp_path / "killed"
    count_file = tmp_path / "count.txt"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).resolve().parents[1]), env.get("PYTHONPATH", "")])
    proc = subprocess.run([sys.executable, "-c", _CHILD, str(bag), str(count_file)], env=env, timeout=120)
    assert proc.returncode == -9
    flushed = int(count_file.read_text())
    assert 0 < flushed < 5000
    assert not (bag / "metadata.yaml").exists()
    r = Rosbag2McapReader(bag)
    assert [d[1].data for d in r.decoded()] == [f"m{i}" for i in range(flushed)]
    report = recover_bag(bag)
    assert report.messages_per_topic == {"/chatter": flushed}
    with open(bag / "killed_0.mcap", "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == flushed
