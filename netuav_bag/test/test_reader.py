"""The reader: every compression round-trips."""

from __future__ import annotations

from pathlib import Path

import pytest
from sample_bags import POSE, STRING, T0, write_sample_bag

from netuav_bag import msg_definitions as md
from netuav_bag.rosbag2 import (
    Rosbag2McapReader,
    parse_offered_qos,
)


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_reader_roundtrip(tmp_path: Path, compression: str) -> None:
    bag = tmp_path / f"rt_{compression}"
    write_sample_bag(bag, compression=compression, chunk_size=512)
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
