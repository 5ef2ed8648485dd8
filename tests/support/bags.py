"""A recorded bag read with mcap's own reader (not netuav_bag's), for the tests' oracles."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml


@dataclass(frozen=True)
class BagCounts:
    """Messages per topic, three ways (topics without messages left out)."""

    read: dict[str, int]  # every message read back by mcap's reader
    statistics: dict[str, int]  # the MCAP summary's statistics record
    metadata: dict[str, int]  # metadata.yaml's topics_with_message_count
    metadata_total: int  # metadata.yaml's message_count


def _mcap(bag: Path) -> Path:
    files = sorted(bag.glob("*.mcap"))
    assert len(files) == 1, f"{bag}: expected one .mcap file, found {files}"
    return files[0]


def bag_counts(bag: Path) -> BagCounts:
    """Read every message of ``bag`` (a rosbag2 directory) and its two counts of them."""
    from mcap.reader import make_reader

    read: dict[str, int] = {}
    with open(_mcap(bag), "rb") as handle:
        reader = make_reader(handle)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None, f"{bag}: no summary (unfinished bag?)"
        statistics = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()
                      if n}
        for _schema, channel, _message in reader.iter_messages():
            read[channel.topic] = read.get(channel.topic, 0) + 1
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    metadata = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
                if t["message_count"]}
    return BagCounts(read, statistics, metadata, int(info["message_count"]))


def decoded_messages(bag: Path, topics: Sequence[str]) -> Iterator[Any]:
    """The messages of ``topics`` in ``bag``, decoded by mcap_ros2."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(_mcap(bag), "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _schema, _channel, _message, msg in reader.iter_decoded_messages(topics=list(topics)):
            yield msg
