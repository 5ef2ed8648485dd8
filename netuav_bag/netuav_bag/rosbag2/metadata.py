"""metadata.yaml: the BagMetadata node of a bag, written atomically."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from netuav_common.errors import BagError
from netuav_common.yaml_files import load_yaml_file

from .layout import BAG_METADATA_VERSION, MESSAGE_ENCODING, METADATA_FILE, STORAGE_IDENTIFIER
from .qos import parse_offered_qos
from .yaml_text import yaml_dump

#: ``custom_data`` key of metadata.yaml that marks a bag whose writing failed (value: the reason).
INCOMPLETE_KEY = "netuav.incomplete"
#: ``custom_data`` key, and name of the MCAP metadata record (its one field: :data:`EXPERIMENT_FIELD`), that
#: carry the run's experiment: a YAML document naming the scenario, seed, mode and source digest
#: (:mod:`netuav_sim.experiment`). The record is written when the bag opens, so a killed recorder's bag keeps it.
EXPERIMENT_KEY = "netuav.experiment"
EXPERIMENT_FIELD = "yaml"


def experiment_of_record(name: str, data: dict[str, str]) -> str | None:
    """The experiment text an MCAP metadata record (``name``, ``data``) carries, or None if it is not one."""
    text = data.get(EXPERIMENT_FIELD) if name == EXPERIMENT_KEY else None
    return text if isinstance(text, str) else None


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


def read_metadata_yaml(bag_dir: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The BagMetadata mapping of ``bag_dir``'s metadata.yaml, checked; None when there is none.

    Checks what the readers use (the file list, the topics and their counts,
    the times) and raises :class:`~netuav_common.errors.BagError` naming the
    key of the first that is not what rosbag2 writes.
    """
    path = Path(bag_dir) / METADATA_FILE
    if not path.exists():
        return None
    doc = load_yaml_file(path, BagError, "rosbag2 metadata.yaml")
    root = "rosbag2_bagfile_information"
    if not isinstance(doc, dict) or not isinstance(doc.get(root), dict):
        found = doc.get(root) if isinstance(doc, dict) else doc
        raise BagError(f"expected a mapping under {root!r}, got {_kind(found)}", path, f"key {root}")
    info: dict[str, Any] = doc[root]

    def bad(key: str, expected: str, value: Any) -> BagError:
        return BagError(f"expected {expected}, got {_kind(value)}", path, f"key {key}")

    def count(key: str, value: Any) -> None:
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise bad(key, "an integer >= 0", value)

    for key in ("message_count",):
        if key in info:
            count(key, info[key])
    for key, sub in (("starting_time", "nanoseconds_since_epoch"), ("duration", "nanoseconds")):
        if info.get(key) is not None:
            if not isinstance(info[key], dict):
                raise bad(key, f"a mapping with {sub!r}", info[key])
            count(f"{key}.{sub}", info[key].get(sub, 0))
    files = info.get("relative_file_paths")
    if files is not None:
        if not isinstance(files, list):
            raise bad("relative_file_paths", "a list of file names", files)
        for i, name in enumerate(files):
            if not isinstance(name, str) or not name or Path(name).is_absolute() or ".." in Path(name).parts:
                raise bad(f"relative_file_paths[{i}]", "a file name inside the bag directory", name)
    topics = info.get("topics_with_message_count")
    if topics is not None:
        if not isinstance(topics, list):
            raise bad("topics_with_message_count", "a list of topics", topics)
        for i, entry in enumerate(topics):
            where = f"topics_with_message_count[{i}]"
            if not isinstance(entry, dict) or not isinstance(entry.get("topic_metadata"), dict):
                raise bad(f"{where}.topic_metadata", "a mapping", entry.get("topic_metadata")
                          if isinstance(entry, dict) else entry)
            count(f"{where}.message_count", entry.get("message_count", 0))
            tm = entry["topic_metadata"]
            for key in ("name", "type"):
                if not isinstance(tm.get(key), str) or not tm[key]:
                    raise bad(f"{where}.topic_metadata.{key}", "a non-empty string", tm.get(key))
            for key in ("type_description_hash", "serialization_format"):
                if tm.get(key) is not None and not isinstance(tm[key], str):
                    raise bad(f"{where}.topic_metadata.{key}", "a string", tm[key])
            qos = tm.get("offered_qos_profiles", "")
            if not isinstance(qos, (str, list)) or (isinstance(qos, list) and not all(isinstance(q, dict)
                                                                                       for q in qos)):
                raise bad(f"{where}.topic_metadata.offered_qos_profiles", "a list of QoS profiles", qos)
    custom = info.get("custom_data")
    if custom is not None and not isinstance(custom, dict):
        raise bad("custom_data", "a mapping", custom)
    return info


def _kind(value: Any) -> str:
    text = repr(value)
    return f"{type(value).__name__} {text[:40]}{'...' if len(text) > 40 else ''}"


def incomplete_reason(bag_dir: str | os.PathLike[str]) -> str | None:
    """Why the bag in ``bag_dir`` is incomplete, or ``None`` when its writer finished it.

    Incomplete: no metadata.yaml (a killed or failed writer), one that cannot
    be read, or one whose ``custom_data`` carries :data:`INCOMPLETE_KEY` (the
    writer kept only the complete chunks after a write failed).
    """
    try:
        info = read_metadata_yaml(bag_dir)
    except BagError as exc:
        return f"{METADATA_FILE} unreadable: {exc}"
    if info is None:
        return f"no {METADATA_FILE} (run scripts/recover_bag.sh {bag_dir})"
    custom = info.get("custom_data") or {}
    reason = custom.get(INCOMPLETE_KEY)
    return str(reason) if reason else None
