"""Recovery of a bag whose writer died: index, summary and metadata.yaml rebuilt from the complete chunks."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.records import Channel, Schema

from .layout import DEFAULT_CHUNK_SIZE, METADATA_FILE, ROS_DISTRO
from .mcap_file import McapFile
from .metadata import FileSummary, TopicState, bag_metadata, write_metadata_yaml
from .reader import mcap_files
from .scan import Scan, has_summary, scan_records
from .space_reserve import RESERVE_FILE, SpaceReserve
from .yaml_text import yaml_dump


@dataclass
class RecoveryReport:
    bag_dir: Path
    files: list[str]
    messages_per_topic: dict[str, int]
    total_messages: int
    truncated: bool
    discarded_bytes: int
    had_summary: bool
    metadata_path: Path

    def __str__(self) -> str:
        lines = [
            f"bag {self.bag_dir}: recovered {self.total_messages} messages "
            f"({'truncated file, ' if self.truncated else ''}{self.discarded_bytes} bytes discarded)"
        ]
        lines += [f"  {topic}: {n}" for topic, n in sorted(self.messages_per_topic.items())]
        return "\n".join(lines)


def recover_bag(
    bag_dir: str | os.PathLike[str],
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    compression: str = "zstd",
) -> RecoveryReport:
    """Repair the bag of a killed recorder.

    Every complete record of each ``*.mcap`` file is read sequentially; the
    file is rewritten as a complete indexed MCAP (temp file, then
    ``os.replace``) with the same schemas, channels (metadata included),
    messages and user metadata records, and metadata.yaml is (re)written.
    The writer's space reserve (:mod:`.space_reserve`) is deleted.
    """
    bag = Path(bag_dir)
    paths = mcap_files(bag)
    if not paths:
        raise FileNotFoundError(f"no .mcap file in {bag}")
    SpaceReserve(bag / RESERVE_FILE).release()  # what a killed writer held for metadata.yaml: room to rewrite
    old_meta: dict[str, Any] = {}
    meta_path = bag / METADATA_FILE
    if meta_path.is_file():
        try:
            old_meta = (yaml.safe_load(meta_path.read_text(encoding="utf-8")) or {}).get(
                "rosbag2_bagfile_information"
            ) or {}
        except yaml.YAMLError:
            old_meta = {}
    custom_data = old_meta.get("custom_data") or None
    ros_distro = old_meta.get("ros_distro") or ROS_DISTRO

    topics: dict[str, TopicState] = {}
    summaries: list[FileSummary] = []
    truncated = False
    discarded = 0
    had_summary = True
    for path in paths:
        had_summary = had_summary and has_summary(path)
        tmp = path.with_name(f".{path.name}.recovering")
        if tmp.exists():
            tmp.unlink()
        out = McapFile(tmp, chunk_size, compression, fsync=False)
        try:
            scan = Scan()
            id_map: dict[int, int] = {}
            for msg in scan_records(path, scan):
                new_id = id_map.get(msg.channel_id)
                if new_id is None:
                    ch = scan.channels.get(msg.channel_id)
                    if ch is None:
                        continue  # message before its channel: cannot be typed
                    new_id = _copy_channel(out, ch, scan.schemas.get(ch.schema_id), topics)
                    id_map[msg.channel_id] = new_id
                out.write(new_id, msg.data, msg.log_time, msg.publish_time, msg.sequence)
                topics[scan.channels[msg.channel_id].topic].count += 1
            for cid, ch in scan.channels.items():  # channels without messages
                if cid not in id_map:
                    id_map[cid] = _copy_channel(out, ch, scan.schemas.get(ch.schema_id), topics)
            for md in scan.metadata:
                if md.name == "rosbag2" and "serialized_metadata" in md.metadata:
                    try:
                        old = yaml.safe_load(md.metadata["serialized_metadata"]) or {}
                        custom_data = custom_data or old.get("custom_data") or None
                        ros_distro = old.get("ros_distro") or ros_distro
                    except yaml.YAMLError:
                        pass
                    continue  # rewritten below with the recovered counts
                out.flush()
                out.add_metadata(md.name, dict(md.metadata))
            truncated = truncated or scan.truncated or scan.footer is None
            discarded += scan.file_size - scan.valid_end
            summaries.append(FileSummary(path.name, out.start_ns, out.end_ns, out.count))
            meta = bag_metadata(summaries, list(topics.values()), custom_data, ros_distro)
            out.flush()
            out.add_metadata("rosbag2", {"serialized_metadata": yaml_dump(meta)})
            out.close()
        except BaseException:
            out.abort()
            tmp.unlink(missing_ok=True)
            raise
        os.replace(tmp, path)
    meta = bag_metadata(summaries, list(topics.values()), custom_data, ros_distro)
    written = write_metadata_yaml(bag, meta)
    return RecoveryReport(
        bag_dir=bag,
        files=[s.path for s in summaries],
        messages_per_topic={t.name: t.count for t in topics.values()},
        total_messages=sum(s.count for s in summaries),
        truncated=truncated,
        discarded_bytes=discarded,
        had_summary=had_summary,
        metadata_path=written,
    )


def _copy_channel(out: McapFile, ch: Channel, schema: Schema | None, topics: dict[str, TopicState]) -> int:
    new_id = out.add_channel(
        ch.topic,
        schema.name if schema else "",
        schema.encoding if schema else "",
        bytes(schema.data) if schema else b"",
        ch.message_encoding,
        dict(ch.metadata),
    )
    if ch.topic not in topics:
        topics[ch.topic] = TopicState(
            name=ch.topic,
            type_name=schema.name if schema else "",
            channel_id=new_id,
            offered_qos=ch.metadata.get("offered_qos_profiles", ""),
            type_hash=ch.metadata.get("topic_type_hash", ""),
            serialization_format=ch.message_encoding,
        )
    return new_id
