"""metadata.yaml as rosbag2 (v9) writes it."""

from __future__ import annotations

from pathlib import Path

import yaml
from mcap.reader import make_reader
from sample_bags import EXPECTED_KEYS, POSE, T0, write_sample_bag

from netuav_bag import msg_definitions as md
from netuav_bag.rosbag2 import (
    Rosbag2McapWriter,
    offered_qos_yaml,
    parse_offered_qos,
)


def test_metadata_yaml(tmp_path: Path) -> None:
    bag = tmp_path / "run2"
    write_sample_bag(bag, custom_data={"scenario": "delay 200ms"})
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


def test_empty_bag_metadata(tmp_path: Path) -> None:
    bag = tmp_path / "empty"
    Rosbag2McapWriter(bag).close()
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 0 and info["topics_with_message_count"] == []
    with open(bag / "empty_0.mcap", "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 0
