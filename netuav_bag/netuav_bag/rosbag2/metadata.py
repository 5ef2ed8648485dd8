"""metadata.yaml: the BagMetadata node of a bag, written atomically."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .layout import BAG_METADATA_VERSION, MESSAGE_ENCODING, METADATA_FILE, STORAGE_IDENTIFIER
from .qos import parse_offered_qos
from .yaml_text import yaml_dump

#: ``custom_data`` key of metadata.yaml that marks a bag whose writing failed (value: the reason).
INCOMPLETE_KEY = "netuav.incomplete"


@dataclass
class TopicState:
    name: str
    type_name: str
    channel_id: int
    offered_qos: str
    type_hash: str
    serialization_format: str = MESSAGE_ENCODING
    count: int = 0


@dataclass
class FileSummary:
    path: str
    start_ns: int
    end_ns: int
    count: int


def bag_metadata(
    files: list[FileSummary],
    topics: list[TopicState],
    custom_data: dict[str, str] | None,
    ros_distro: str,
) -> dict[str, Any]:
    counted = [f for f in files if f.count]
    start = min((f.start_ns for f in counted), default=0)
    end = max((f.end_ns for f in counted), default=0)
    total = sum(f.count for f in files)
    return {
        "version": BAG_METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": total,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type_name,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": parse_offered_qos(t.offered_qos),
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.start_ns if f.count else 0},
                "duration": {"nanoseconds": (f.end_ns - f.start_ns) if f.count else 0},
                "message_count": f.count,
            }
            for f in files
        ],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ros_distro,
    }


def _write_text_atomic(path: Path, text: str, fsync: bool = True) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            if fsync:
                os.fsync(fh.fileno())
    except OSError:
        tmp.unlink(missing_ok=True)  # e.g. a full disk: no half-written file left behind
        raise
    os.replace(tmp, path)


def write_metadata_yaml(bag_dir: Path, metadata: dict[str, Any]) -> Path:
    path = bag_dir / METADATA_FILE
    _write_text_atomic(path, yaml_dump({"rosbag2_bagfile_information": metadata}) + "\n")
    return path


def incomplete_reason(bag_dir: str | os.PathLike[str]) -> str | None:
    """Why the bag in ``bag_dir`` is incomplete, or ``None`` when its writer finished it.

    Incomplete: no metadata.yaml (a killed or failed writer), or one whose
    ``custom_data`` carries :data:`INCOMPLETE_KEY` (the writer kept only the
    complete chunks after a write failed).
    """
    path = Path(bag_dir) / METADATA_FILE
    if not path.is_file():
        return f"no {METADATA_FILE} (run scripts/recover_bag.sh {bag_dir})"
    try:
        info = (yaml.safe_load(path.read_text(encoding="utf-8")) or {}).get("rosbag2_bagfile_information") or {}
    except (yaml.YAMLError, OSError) as exc:
        return f"{METADATA_FILE} unreadable: {exc}"
    custom = info.get("custom_data") or {}
    reason = custom.get(INCOMPLETE_KEY) if isinstance(custom, dict) else None
    return str(reason) if reason else None
