"""Recovery of a bag whose writer died: index, summary and metadata.yaml rebuilt from the complete chunks."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.records import Channel, Schema

from netuav_common.errors import BagError

from .layout import DEFAULT_CHUNK_SIZE, METADATA_FILE, ROS_DISTRO
from .mcap_file import McapFile
from .metadata import (
    EXPERIMENT_KEY,
    FileSummary,
    TopicState,
    bag_metadata,
    experiment_of_record,
    read_metadata_yaml,
    write_metadata_yaml,
)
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
    dropped: list[str] = field(default_factory=list)  # what was not kept, and where: one line each

    def __str__(self) -> str:
        lines = [
            f"bag {self.bag_dir}: recovered {self.total_messages} messages "
            f"({'truncated file, ' if self.truncated else ''}{self.discarded_bytes} bytes discarded)"
        ]
        lines += [f"  {topic}: {n}" for topic, n in sorted(self.messages_per_topic.items())]
        lines += [f"  dropped: {d}" for d in self.dropped]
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
    The writer's space reserve (:mod:`.space_reserve`) is deleted. Everything
    before the first damaged record of a file is kept; the report's
    ``dropped`` says what was not (from which offset, why), and a
    metadata.yaml that cannot be read is rebuilt and named there too.

    Raises
    ------
    BagError
        No bag directory, no .mcap in it, or a file that is not MCAP at all.
    """
    bag = Path(bag_dir)
    if not bag.is_dir():
        raise BagError("no such directory (expected a bag directory)", bag)
    paths = mcap_files(bag)
    if not paths:
        raise BagError("no .mcap file (expected <bag>/<bag>_0.mcap)", bag)
    SpaceReserve(bag / RESERVE_FILE).release()  # what a killed writer held for metadata.yaml: room to rewrite
    dropped: list[str] = []
    try:
        old_meta: dict[str, Any] = read_metadata_yaml(bag) or {}
    except BagError as exc:
        old_meta = {}
        dropped.append(f"{METADATA_FILE}, rebuilt: {exc}")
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
            untyped = 0
            for msg in scan_records(path, scan):
                new_id = id_map.get(msg.channel_id)
                if new_id is None:
                    ch = scan.channels.get(msg.channel_id)
                    if ch is None:
                        untyped += 1  # message before its channel: cannot be typed
                        continue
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
                        old = yaml.safe_load(md.metadata["serialized_metadata"])
                    except (yaml.YAMLError, RecursionError):  # unreadable: rebuilt from the records
                        old = None
                    if isinstance(old, dict):
                        if isinstance(old.get("custom_data"), dict):
                            custom_data = custom_data or old["custom_data"] or None
                        if isinstance(old.get("ros_distro"), str):
                            ros_distro = old["ros_distro"] or ros_distro
                    continue  # rewritten below with the recovered counts
                experiment = experiment_of_record(md.name, md.metadata)
                if experiment is not None:
                    custom_data = {EXPERIMENT_KEY: experiment, **(custom_data or {})}
                out.flush()
                out.add_metadata(md.name, dict(md.metadata))
            truncated = truncated or scan.truncated or scan.footer is None
            discarded += scan.file_size - scan.valid_end
            if untyped:
                dropped.append(f"{path.name}: {untyped} messages of channels the file does not define")
            if scan.damage:
                dropped.append(f"{path.name} from {scan.damage} ({scan.file_size - scan.valid_end} bytes)")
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
        dropped=dropped,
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
