"""The bag reader: topics, QoS and messages in log-time order, from the summary or by scanning."""

from __future__ import annotations

import heapq
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema

from netuav_common.errors import BagError

from .layout import MESSAGE_ENCODING
from .metadata import EXPERIMENT_KEY, experiment_of_record, read_metadata_yaml
from .qos import dump_offered_qos
from .scan import Scan, has_summary, scan_records


@dataclass(frozen=True)
class TopicInfo:
    type: str
    count: int
    qos: str
    type_hash: str
    serialization_format: str = MESSAGE_ENCODING


_Item = tuple[Schema | None, Channel, Message]


class Rosbag2McapReader:
    """Read a bag written by ``Rosbag2McapWriter`` or ``ros2 bag record -s mcap``.

    Works on complete bags (indexed read via the summary) and on bags of a
    killed recorder (no metadata.yaml, truncated MCAP without summary: read
    sequentially up to the last complete record). A file whose summary does
    not check out (:func:`.scan.check_summary`) is read sequentially too.

    Raises
    ------
    BagError
        No bag there, a metadata.yaml that is not rosbag2's, a file that is not
        MCAP; while reading, a damaged record of an indexed file (the error says
        how many messages came before it).
    """

    def __init__(self, bag_dir: str | os.PathLike[str]) -> None:
        self.bag_dir = Path(bag_dir)
        if not self.bag_dir.is_dir():
            raise BagError("no such directory (expected a bag directory)", self.bag_dir)
        self.metadata: dict[str, Any] | None = read_metadata_yaml(self.bag_dir)
        paths: list[Path] = []
        if self.metadata and self.metadata.get("relative_file_paths"):
            paths = [self.bag_dir / p for p in self.metadata["relative_file_paths"]]
        if not paths or not all(p.is_file() for p in paths):
            paths = mcap_files(self.bag_dir)
        if not paths:
            raise BagError("no .mcap file (expected <bag>/<bag>_0.mcap)", self.bag_dir)
        self.mcap_paths = paths
        self.complete = {p: has_summary(p) for p in paths}

    # -- topics --------------------------------------------------------------

    def topics(self) -> dict[str, TopicInfo]:
        if self.metadata and self.metadata.get("topics_with_message_count") is not None:
            out: dict[str, TopicInfo] = {}
            for entry in self.metadata["topics_with_message_count"]:
                tm = entry["topic_metadata"]
                qos = tm.get("offered_qos_profiles", "")
                out[tm["name"]] = TopicInfo(
                    type=tm["type"],
                    count=int(entry.get("message_count", 0)),
                    qos=qos if isinstance(qos, str) else dump_offered_qos(qos),
                    type_hash=tm.get("type_description_hash", "") or "",
                    serialization_format=tm.get("serialization_format", MESSAGE_ENCODING),
                )
            return out
        return self._topics_from_mcap()

    def _topics_from_mcap(self) -> dict[str, TopicInfo]:
        counts: dict[str, int] = {}
        infos: dict[str, tuple[Schema | None, Channel]] = {}
        for path in self.mcap_paths:
            if self.complete[path]:
                try:
                    with open(path, "rb") as fh:
                        summary = make_reader(fh).get_summary()
                except Exception as exc:  # noqa: BLE001 - whatever mcap raises on a summary record it cannot parse
                    raise BagError(f"its summary cannot be read ({type(exc).__name__}: {exc})", path,
                                   "summary") from exc
                if summary is None or summary.statistics is None:
                    raise BagError("its summary has no statistics record", path, "summary")
                stats = summary.statistics.channel_message_counts
                for cid, ch in summary.channels.items():
                    infos.setdefault(ch.topic, (summary.schemas.get(ch.schema_id), ch))
                    counts[ch.topic] = counts.get(ch.topic, 0) + int(stats.get(cid, 0))
            else:
                scan = Scan()
                per_channel: dict[int, int] = {}
                for msg in scan_records(path, scan):
                    per_channel[msg.channel_id] = per_channel.get(msg.channel_id, 0) + 1
                for cid, ch in scan.channels.items():
                    infos.setdefault(ch.topic, (scan.schemas.get(ch.schema_id), ch))
                    counts[ch.topic] = counts.get(ch.topic, 0) + per_channel.get(cid, 0)
        return {
            topic: TopicInfo(
                type=schema.name if schema is not None else "",
                count=counts.get(topic, 0),
                qos=ch.metadata.get("offered_qos_profiles", ""),
                type_hash=ch.metadata.get("topic_type_hash", ""),
                serialization_format=ch.message_encoding,
            )
            for topic, (schema, ch) in infos.items()
        }

    # -- the experiment --------------------------------------------------------

    def experiment(self) -> str | None:
        """The run's experiment (YAML text, :data:`.metadata.EXPERIMENT_KEY`), or None if the bag has none.

        From metadata.yaml's ``custom_data``, else (a killed recorder's bag) from
        the MCAP metadata record the writer put first in the file.
        """
        custom = (self.metadata or {}).get("custom_data") or {}
        if isinstance(custom, dict) and isinstance(custom.get(EXPERIMENT_KEY), str):
            return str(custom[EXPERIMENT_KEY])
        for path in self.mcap_paths:
            scan = Scan()
            for _ in scan_records(path, scan):
                break  # the record comes before the first message
            for record in scan.metadata:
                text = experiment_of_record(record.name, record.metadata)
                if text is not None:
                    return text
        return None

    # -- messages ------------------------------------------------------------

    def _iter_file(self, path: Path, topics: list[str] | None) -> Iterator[_Item]:
        wanted = set(topics) if topics is not None else None
        if self.complete[path]:
            yield from _indexed(path, topics)
            return
        scan = Scan()
        items: list[_Item] = []
        for msg in scan_records(path, scan):
            ch = scan.channels.get(msg.channel_id)
            if ch is None or (wanted is not None and ch.topic not in wanted):
                continue
            items.append((scan.schemas.get(ch.schema_id), ch, msg))
        items.sort(key=lambda it: it[2].log_time)  # stable: file order for ties
        yield from items

    def _iter_all(self, topics: list[str] | None) -> Iterator[_Item]:
        if len(self.mcap_paths) == 1:
            yield from self._iter_file(self.mcap_paths[0], topics)
            return
        yield from heapq.merge(
            *(self._iter_file(p, topics) for p in self.mcap_paths),
            key=lambda it: it[2].log_time,
        )

    def messages(self, topics: list[str] | None = None) -> Iterator[tuple[str, bytes, int, int]]:
        """``(topic, data, log_time_ns, publish_time_ns)`` in log-time order."""
        for _schema, ch, msg in self._iter_all(topics):
            yield ch.topic, msg.data, msg.log_time, msg.publish_time

    def decoded(self, topics: list[str] | None = None) -> Iterator[tuple[str, Any, int]]:
        """``(topic, decoded message, log_time_ns)``; objects from mcap_ros2's dynamic decoder."""
        from mcap_ros2.decoder import DecoderFactory

        factory = DecoderFactory()
        decoders: dict[tuple[str, int], Any] = {}
        decoded = 0
        for schema, ch, msg in self._iter_all(topics):
            key = (schema.name if schema else "", schema.id if schema else 0)
            dec = decoders.get(key)
            if dec is None:
                dec = factory.decoder_for(ch.message_encoding, schema)
                if dec is None:
                    raise BagError(
                        f"cannot decode topic {ch.topic!r}: encoding {ch.message_encoding!r}, "
                        f"schema encoding {schema.encoding if schema else None!r}", self.bag_dir
                    )
                decoders[key] = dec
            try:
                message = dec(msg.data)
            except Exception as exc:  # noqa: BLE001 - whatever the CDR decoder raises on a bad payload
                raise BagError(f"a {key[0] or 'message'} on {ch.topic!r} cannot be decoded "
                               f"({type(exc).__name__}: {exc})", self.bag_dir, f"log time {msg.log_time} ns",
                               partial=f"decoded {decoded} messages before it") from exc
            decoded += 1
            yield ch.topic, message, msg.log_time


def _indexed(path: Path, topics: list[str] | None) -> Iterator[_Item]:
    """The indexed read of a file whose summary checked out; a damaged chunk is a :class:`BagError`.

    The error names where a sequential scan finds the damage and how many
    messages were read before it.
    """
    read = 0
    with open(path, "rb") as fh:
        try:
            for item in make_reader(fh, validate_crcs=True).iter_messages(topics=topics, log_time_order=True):
                read += 1
                yield item
        except Exception as exc:  # noqa: BLE001 - whatever mcap raises on a damaged chunk
            scan = Scan()
            for _ in scan_records(path, scan):
                pass
            where, _, what = (scan.damage or "").partition(": ")
            raise BagError(what or f"damaged chunk ({type(exc).__name__}: {exc})", path, where or None,
                           partial=f"read {read} messages before it; scripts/recover_bag.sh keeps "
                           f"the {scan.messages} of the complete records") from exc


def mcap_files(bag_dir: Path) -> list[Path]:
    def index(p: Path) -> tuple[int, str]:
        m = re.search(r"_(\d+)\.mcap$", p.name)
        return (int(m.group(1)) if m else 0, p.name)

    return sorted((p for p in bag_dir.glob("*.mcap") if not p.name.startswith(".")), key=index)
