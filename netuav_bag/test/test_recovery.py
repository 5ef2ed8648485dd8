"""Recovery of bags cut short: a copy while open, a truncated chunk, a crash, SIGKILL."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from sample_bags import EXPECTED_KEYS, STRING, T0, add_topics, encoder, write_sample_bag

from netuav_bag.rosbag2 import (
    Rosbag2McapReader,
    Rosbag2McapWriter,
    recover_bag,
)


def _expected_strings(n: int) -> list[str]:
    return [f"payload {i:05d} " + "x" * (i % 17) for i in range(n)]


def test_copy_while_open_reads_complete_chunks_and_recovers(tmp_path: Path) -> None:
    enc = encoder(STRING)
    bag = tmp_path / "live"
    w = Rosbag2McapWriter(bag, chunk_size=2048)
    add_topics(w)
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
    enc = encoder(STRING)
    bag = tmp_path / "cut"
    payloads = _expected_strings(600)
    with Rosbag2McapWriter(bag, chunk_size=4096) as w:
        add_topics(w)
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
    write_sample_bag(bag, custom_data={"k": "v"})
    before = list(Rosbag2McapReader(bag).messages())
    report = recover_bag(bag)
    assert report.had_summary and not report.truncated and report.discarded_bytes == 0
    assert list(Rosbag2McapReader(bag).messages()) == before
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["custom_data"] == {"k": "v"} and info["message_count"] == 80


def test_crash_before_first_chunk(tmp_path: Path) -> None:
    enc = encoder(STRING)
    w = Rosbag2McapWriter(tmp_path / "early")
    add_topics(w)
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
    assert [p.name for p in bag.glob(".*")] == [".metadata.reserve"]  # the killed writer's space for metadata.yaml
    r = Rosbag2McapReader(bag)
    assert [d[1].data for d in r.decoded()] == [f"m{i}" for i in range(flushed)]
    report = recover_bag(bag)
    assert report.messages_per_topic == {"/chatter": flushed}
    assert not list(bag.glob(".*"))
    with open(bag / "killed_0.mcap", "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == flushed
