"""rosbag2 (ROS 2 Jazzy) bag directories with MCAP storage, without rclpy.

A bag is ``<bag_dir>/metadata.yaml`` plus ``<bag_dir>/<bag_dir name>_0.mcap``.

Layout facts and the rosbag2 sources they were matched against (ros2/rosbag2):

* rosbag2_storage_mcap/src/mcap_storage.cpp
  - MCAP header profile ``"ros2"`` (``McapWriterOptions("ros2")``); the
    library string is not set by rosbag2 (free-form), ours names this module.
  - default writer options of the plugin: chunked, default chunk size
    (libmcap: 768 KiB), ``compression = None``, ``noChunkCRC = true``; preset
    ``zstd_fast`` = zstd chunks.  Both are rosbag2 layouts; we default to
    zstd chunks (with CRCs, which every reader accepts) and also offer
    ``"none"`` and ``"lz4"``.
  - ``create_topic``: one Schema per type, ``name`` = the type
    (``pkg/msg/Type``), ``encoding`` = the definition's encoding
    (``ros2msg``), ``data`` = the full concatenated definition (see
    msg_definitions.py); one Channel per topic, ``message_encoding`` = the
    serialization format (``cdr``), metadata ``offered_qos_profiles`` (the
    QoS list serialized with ``YAML::Dump``) and ``topic_type_hash``
    (``RIHS01_...``).
  - ``write``: Message ``log_time`` = receive time (ns), ``publish_time`` =
    send time (ns), ``sequence`` (we use a per-channel counter).
  - ``update_metadata`` (called by the SequentialWriter on close): a Metadata
    record named ``rosbag2`` with key ``serialized_metadata`` =
    ``YAML::Dump`` of the BagMetadata node.  ``read_metadata`` uses its
    ``version`` to decode the channels' QoS strings and assumes version 8
    when it is absent, which fails on version-9 enum strings; so we write it.
  - ``read_metadata``: message/topic counts come from the Statistics record
    (summary), so a complete file must have one.
* rosbag2_storage/include/rosbag2_storage/yaml.hpp (version >= 9)
  - BagMetadata keys, in emit order: version, storage_identifier, duration
    {nanoseconds}, starting_time {nanoseconds_since_epoch}, message_count,
    topics_with_message_count [{topic_metadata {name, type,
    serialization_format, offered_qos_profiles, type_description_hash},
    message_count}], compression_format, compression_mode,
    relative_file_paths, files [{path, starting_time, duration,
    message_count}], custom_data, ros_distro.
  - version >= 9: ``offered_qos_profiles`` in metadata.yaml is a YAML
    sequence of profiles (before 9 it was a string).
* rosbag2_storage/src/rosbag2_storage/qos.cpp
  - a profile encodes as history, depth, reliability, durability, deadline
    {sec, nsec}, lifespan {sec, nsec}, liveliness, liveliness_lease_duration
    {sec, nsec}, avoid_ros_namespace_conventions; for version 9 the policies
    are the rmw ``*_to_str`` strings (``keep_last``, ``reliable``,
    ``volatile``, ``automatic``, ...; ``unknown`` for UNKNOWN); channel
    metadata holds ``YAML::Dump`` of the sequence.  Infinite durations are
    rmw's RMW_DURATION_INFINITE {9223372036, 854775807}.
* rosbag2_storage/src/rosbag2_storage/metadata_io.cpp: metadata.yaml is the
  BagMetadata node under the key ``rosbag2_bagfile_information``.
* MCAP spec, ros2 profile: message_encoding ``cdr``, schema encoding
  ``ros2msg``, channel metadata ``offered_qos_profiles`` required.

YAML is emitted by hand in yaml-cpp's block style (sequences indented under
their key, ``~`` for an empty custom_data, ``""`` for empty strings) so the
files look like the ones ``ros2 bag record`` writes; any YAML parser reads it.
"""

from __future__ import annotations

import heapq
import io
import json
import os
import re
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as _McapWriter

try:
    from mcap.writer import __version__ as _MCAP_VERSION
except ImportError:  # pragma: no cover
    _MCAP_VERSION = "unknown"

__all__ = [
    "BAG_METADATA_VERSION",
    "DEFAULT_CHUNK_SIZE",
    "INFINITE_DURATION",
    "METADATA_FILE",
    "QosProfile",
    "RecoveryReport",
    "Rosbag2McapReader",
    "Rosbag2McapWriter",
    "TopicInfo",
    "dump_offered_qos",
    "offered_qos_yaml",
    "parse_offered_qos",
    "recover_bag",
]

BAG_METADATA_VERSION = 9
METADATA_FILE = "metadata.yaml"
STORAGE_IDENTIFIER = "mcap"
ROS_DISTRO = "jazzy"
PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
LIBRARY = f"netuav_bag.rosbag2_mcap (mcap-python/{_MCAP_VERSION})"
DEFAULT_CHUNK_SIZE = 768 * 1024  # libmcap McapWriterOptions::chunkSize default
INFINITE_DURATION = (9223372036, 854775807)  # RMW_DURATION_INFINITE
_MAGIC = b"\x89MCAP0\r\n"
_RECORD_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, seq, log, pub
_COMPRESSIONS = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
    "": CompressionType.NONE,
}

# ---------------------------------------------------------------------------
# YAML emission in yaml-cpp block style
# ---------------------------------------------------------------------------

_PLAIN_RE = re.compile(r"^[A-Za-z_/][A-Za-z0-9_/.\-]*$")
_RESERVED = {"true", "false", "yes", "no", "on", "off", "null", "y", "n"}


def _scalar(value: Any) -> str:
    if value is None:
        return "~"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        if _PLAIN_RE.match(value) and value.lower() not in _RESERVED:
            return value
        return json.dumps(value)
    if isinstance(value, dict) and not value:
        return "{}"
    if isinstance(value, list) and not value:
        return "[]"
    raise TypeError(f"cannot emit {type(value).__name__} as a YAML scalar")


def _is_block(value: Any) -> bool:
    return isinstance(value, (dict, list)) and bool(value)


def _yaml_lines(node: Any, indent: int) -> list[str]:
    pad = " " * indent
    lines: list[str] = []
    if isinstance(node, dict):
        for key, value in node.items():
            if _is_block(value):
                lines.append(f"{pad}{_scalar(str(key))}:")
                lines.extend(_yaml_lines(value, indent + 2))
            else:
                lines.append(f"{pad}{_scalar(str(key))}: {_scalar(value)}")
    elif isinstance(node, list):
        for item in node:
            if _is_block(item):
                sub = _yaml_lines(item, indent + 2)
                sub[0] = pad + "- " + sub[0][indent + 2 :]
                lines.extend(sub)
            else:
                lines.append(f"{pad}- {_scalar(item)}")
    else:
        lines.append(pad + _scalar(node))
    return lines


def _yaml_dump(node: Any) -> str:
    """Block-style YAML like ``YAML::Dump`` (no trailing newline)."""
    if not _is_block(node):
        return _scalar(node)
    return "\n".join(_yaml_lines(node, 0))


# ---------------------------------------------------------------------------
# QoS
# ---------------------------------------------------------------------------

_HISTORY = {"system_default", "keep_last", "keep_all", "unknown"}
_RELIABILITY = {"system_default", "reliable", "best_effort", "best_available", "unknown"}
_DURABILITY = {"system_default", "transient_local", "volatile", "best_available", "unknown"}
_LIVELINESS = {"system_default", "automatic", "manual_by_topic", "best_available", "unknown"}


def _duration(value: tuple[int, int]) -> dict[str, int]:
    sec, nsec = value
    return {"sec": int(sec), "nsec": int(nsec)}


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile as rosbag2 (metadata version 9) stores it."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = INFINITE_DURATION
    lifespan: tuple[int, int] = INFINITE_DURATION
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = INFINITE_DURATION
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (
            ("history", _HISTORY),
            ("reliability", _RELIABILITY),
            ("durability", _DURABILITY),
            ("liveliness", _LIVELINESS),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"QoS {name} {value!r} not one of {sorted(allowed)}")
        if self.depth < 0:
            raise ValueError("QoS depth must be >= 0")

    def to_dict(self) -> dict[str, Any]:
        """Key order of rosbag2_storage/src/rosbag2_storage/qos.cpp."""
        return {
            "history": self.history,
            "depth": int(self.depth),
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration(self.deadline),
            "lifespan": _duration(self.lifespan),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration(self.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }


def dump_offered_qos(profiles: Iterable[QosProfile | dict[str, Any]]) -> str:
    """Serialize a list of profiles like ``rosbag2_storage::serialize_rclcpp_qos_vector``."""
    items = [p.to_dict() if isinstance(p, QosProfile) else dict(p) for p in profiles]
    return _yaml_dump(items)


def offered_qos_yaml(
    reliability: str = "reliable",
    durability: str = "volatile",
    history: str = "keep_last",
    depth: int = 10,
    *,
    deadline: tuple[int, int] = INFINITE_DURATION,
    lifespan: tuple[int, int] = INFINITE_DURATION,
    liveliness: str = "automatic",
    liveliness_lease_duration: tuple[int, int] = INFINITE_DURATION,
    avoid_ros_namespace_conventions: bool = False,
) -> str:
    """The channel-metadata ``offered_qos_profiles`` string for one publisher."""
    return dump_offered_qos(
        [
            QosProfile(
                history=history,
                depth=depth,
                reliability=reliability,
                durability=durability,
                deadline=deadline,
                lifespan=lifespan,
                liveliness=liveliness,
                liveliness_lease_duration=liveliness_lease_duration,
                avoid_ros_namespace_conventions=avoid_ros_namespace_conventions,
            )
        ]
    )


def parse_offered_qos(text: str) -> list[dict[str, Any]]:
    """Parse an ``offered_qos_profiles`` string; ``[]`` for empty or malformed."""
    if not text:
        return []
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return [d for d in data if isinstance(d, dict)] if isinstance(data, list) else []


# ---------------------------------------------------------------------------
# metadata.yaml
# ---------------------------------------------------------------------------


@dataclass
class _TopicState:
    name: str
    type_name: str
    channel_id: int
    offered_qos: str
    type_hash: str
    serialization_format: str = MESSAGE_ENCODING
    count: int = 0


@dataclass
class _FileSummary:
    path: str
    start_ns: int
    end_ns: int
    count: int


def _bag_metadata(
    files: list[_FileSummary],
    topics: list[_TopicState],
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
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        if fsync:
            os.fsync(fh.fileno())
    os.replace(tmp, path)


def _write_metadata_yaml(bag_dir: Path, metadata: dict[str, Any]) -> Path:
    path = bag_dir / METADATA_FILE
    _write_text_atomic(path, _yaml_dump({"rosbag2_bagfile_information": metadata}) + "\n")
    return path


# ---------------------------------------------------------------------------
# MCAP file writer
# ---------------------------------------------------------------------------


class _McapFile:
    """One rosbag2-style MCAP file; flushes every completed chunk to the OS."""

    def __init__(self, path: Path, chunk_size: int, compression: str, fsync: bool) -> None:
        try:
            ctype = _COMPRESSIONS[compression.lower()]
        except KeyError:
            raise ValueError(f"compression must be one of 'zstd', 'lz4', 'none', not {compression!r}") from None
        if chunk_size <= 0:
            raise ValueError("chunk_size must be > 0")
        self.path = path
        self._fsync = fsync
        self._chunk_size = chunk_size
        self._fh: IO[bytes] = open(path, "xb")
        try:
            # mcap's own chunk-size trigger is disabled: we close chunks
            # ourselves via Writer.flush(), which also flushes the stream.
            self._mcap = _McapWriter(
                self._fh,
                chunk_size=1 << 62,
                compression=ctype,
                index_types=IndexType.ALL,
                use_chunking=True,
                use_statistics=True,
                use_summary_offsets=True,
                enable_crcs=True,
            )
            self._mcap.start(profile=PROFILE, library=LIBRARY)
            self._fh.flush()
        except BaseException:
            self._fh.close()
            raise
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self._pending = 0
        self.count = 0
        self.flushed_count = 0
        self.start_ns = 0
        self.end_ns = 0
        self.closed = False

    def add_channel(
        self,
        topic: str,
        schema_name: str,
        schema_encoding: str,
        schema_data: bytes,
        message_encoding: str,
        metadata: dict[str, str],
    ) -> int:
        key = (schema_name, schema_encoding, schema_data)
        schema_id = self._schemas.get(key)
        if schema_id is None:
            if schema_name or schema_encoding or schema_data:
                schema_id = self._mcap.register_schema(schema_name, schema_encoding, schema_data)
            else:
                schema_id = 0
            self._schemas[key] = schema_id
            self._pending += len(schema_data) + len(schema_name) + 32
        self._pending += 64 + sum(len(k) + len(v) for k, v in metadata.items())
        return int(self._mcap.register_channel(topic, message_encoding, schema_id, dict(metadata)))

    def write(self, channel_id: int, data: bytes, log_time: int, publish_time: int, sequence: int) -> None:
        self._mcap.add_message(channel_id, log_time, data, publish_time, sequence & 0xFFFFFFFF)
        if self.count:
            if log_time < self.start_ns:
                self.start_ns = log_time
            elif log_time > self.end_ns:
                self.end_ns = log_time
        else:
            self.start_ns = self.end_ns = log_time
        self.count += 1
        self._pending += len(data) + _RECORD_OVERHEAD
        if self._pending >= self._chunk_size:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk (if it has messages) and hand it to the OS."""
        self._mcap.flush()
        if self._fsync:
            os.fsync(self._fh.fileno())
        self._pending = 0
        self.flushed_count = self.count

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._mcap.add_metadata(name, data)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self._mcap.flush()
            self._mcap.finish()
            self._fh.flush()
            os.fsync(self._fh.fileno())
        finally:
            self._fh.close()
        self.flushed_count = self.count

    def abort(self) -> None:
        if not self.closed:
            self.closed = True
            self._fh.close()


# ---------------------------------------------------------------------------
# Public writer
# ---------------------------------------------------------------------------


class Rosbag2McapWriter:
    """Write a rosbag2 (Jazzy) MCAP bag directory.

    ``write`` is not thread-safe; call it from one thread (or lock around it).
    Each chunk is handed to the OS as soon as it is complete (``chunk_size``
    bytes of uncompressed records), so a killed process leaves a file that
    ``Rosbag2McapReader`` / ``recover_bag`` read up to its last chunk; call
    ``flush()`` to bound the loss in time as well.
    """

    def __init__(
        self,
        bag_dir: str | os.PathLike[str],
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: str = "zstd",
        *,
        custom_data: dict[str, str] | None = None,
        ros_distro: str = ROS_DISTRO,
        fsync: bool = False,
    ) -> None:
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists():
            if not self.bag_dir.is_dir():
                raise FileExistsError(f"{self.bag_dir} exists and is not a directory")
            if any(self.bag_dir.iterdir()):
                raise FileExistsError(f"bag directory {self.bag_dir} exists and is not empty")
        self.bag_dir.mkdir(parents=True, exist_ok=True)
        name = self.bag_dir.resolve().name
        self.relative_file_path = f"{name}_0.mcap"
        self.custom_data = dict(custom_data) if custom_data else {}
        self.ros_distro = ros_distro
        self._file = _McapFile(self.bag_dir / self.relative_file_path, chunk_size, compression, fsync)
        self._topics: dict[str, _TopicState] = {}
        self._closed = False

    @property
    def mcap_path(self) -> Path:
        return self._file.path

    @property
    def message_count(self) -> int:
        return self._file.count

    @property
    def flushed_message_count(self) -> int:
        """Messages already handed to the OS (survive a kill of this process)."""
        return self._file.flushed_count

    @property
    def closed(self) -> bool:
        return self._closed

    def topic_counts(self) -> dict[str, int]:
        return {name: t.count for name, t in self._topics.items()}

    def add_topic(
        self,
        name: str,
        type_name: str,
        definition: str,
        type_hash: str,
        offered_qos: str,
        *,
        schema_encoding: str = SCHEMA_ENCODING,
        serialization_format: str = MESSAGE_ENCODING,
    ) -> int:
        """Register a topic (schema + channel); returns its channel id.

        Idempotent for the same name and type; a different type for a known
        name raises ``ValueError``.
        """
        self._check_open()
        existing = self._topics.get(name)
        if existing is not None:
            if existing.type_name != type_name:
                raise ValueError(
                    f"topic {name!r} already registered with type {existing.type_name!r}, not {type_name!r}"
                )
            return existing.channel_id
        channel_id = self._file.add_channel(
            name,
            type_name,
            schema_encoding,
            definition.encode("utf-8"),
            serialization_format,
            {"offered_qos_profiles": offered_qos, "topic_type_hash": type_hash},
        )
        self._topics[name] = _TopicState(name, type_name, channel_id, offered_qos, type_hash, serialization_format)
        return channel_id

    def write(
        self,
        topic: str,
        data: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
    ) -> None:
        """Append one serialized (CDR) message; times in ns since the epoch."""
        try:
            t = self._topics[topic]
        except KeyError:
            self._check_open()
            raise KeyError(f"topic {topic!r} was not added with add_topic()") from None
        if self._closed:
            self._check_open()
        self._file.write(
            t.channel_id,
            data,
            log_time_ns,
            log_time_ns if publish_time_ns is None else publish_time_ns,
            t.count,
        )
        t.count += 1

    def flush(self) -> None:
        """End the current chunk now and hand it to the OS."""
        self._check_open()
        self._file.flush()

    def metadata(self) -> dict[str, Any]:
        """The BagMetadata mapping (what goes under rosbag2_bagfile_information)."""
        f = self._file
        return _bag_metadata(
            [_FileSummary(self.relative_file_path, f.start_ns, f.end_ns, f.count)],
            list(self._topics.values()),
            self.custom_data,
            self.ros_distro,
        )

    def close(self) -> None:
        """Finish the MCAP (summary, indexes) and write metadata.yaml. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            meta = self.metadata()
            self._file.flush()
            self._file.add_metadata("rosbag2", {"serialized_metadata": _yaml_dump(meta)})
            self._file.close()
        except BaseException:
            self._file.abort()
            raise
        _write_metadata_yaml(self.bag_dir, meta)

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"bag {self.bag_dir} is closed")

    def __enter__(self) -> Rosbag2McapWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------
# Sequential (crash-tolerant) scanning
# ---------------------------------------------------------------------------


@dataclass
class _Scan:
    """Result of reading an MCAP file front to back, stopping at damage."""

    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    footer: Footer | None = None
    truncated: bool = False
    valid_end: int = 0
    file_size: int = 0


def _scan_records(path: Path, scan: _Scan) -> Iterator[Message]:
    """Yield messages of all complete records, filling ``scan`` as it goes.

    Stops cleanly at the first incomplete or undecodable top-level record
    (a recording killed mid-chunk), setting ``scan.truncated``.
    """
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        scan.file_size = size
        if fh.read(len(_MAGIC)) != _MAGIC:
            raise McapError(f"{path}: not an MCAP file (bad magic)")
        pos = len(_MAGIC)
        scan.valid_end = pos
        while True:
            head = fh.read(9)
            if len(head) < 9:
                scan.truncated = True
                return
            opcode, length = struct.unpack("<BQ", head)
            if opcode == 0 or pos + 9 + length > size:
                scan.truncated = True
                return
            body = fh.read(length)
            if len(body) < length:
                scan.truncated = True
                return
            try:
                records = _parse_top_level(opcode, body)
            except Exception:  # damaged record: keep what came before
                scan.truncated = True
                return
            pos += 9 + length
            scan.valid_end = pos
            for rec in records:
                if isinstance(rec, Message):
                    yield rec
                elif isinstance(rec, Schema):
                    scan.schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    scan.channels[rec.id] = rec
                elif isinstance(rec, Metadata):
                    scan.metadata.append(rec)
                elif isinstance(rec, Header):
                    scan.header = rec
                elif isinstance(rec, Footer):
                    scan.footer = rec
            if scan.footer is not None:
                if fh.read(len(_MAGIC)) == _MAGIC:
                    scan.valid_end = pos + len(_MAGIC)
                else:
                    scan.truncated = True
                return


def _parse_top_level(opcode: int, body: bytes) -> list[Any]:
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.CHUNK:
        return list(breakup_chunk(Chunk.read(stream), validate_crc=True))
    if opcode == Opcode.MESSAGE:
        return [Message.read(stream, len(body))]
    if opcode == Opcode.SCHEMA:
        return [Schema.read(stream)]
    if opcode == Opcode.CHANNEL:
        return [Channel.read(stream)]
    if opcode == Opcode.METADATA:
        return [Metadata.read(stream)]
    if opcode == Opcode.HEADER:
        return [Header.read(stream)]
    if opcode == Opcode.FOOTER:
        return [Footer.read(stream)]
    return []  # indexes, statistics, attachments, data end: not needed


def _has_summary(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            summary = make_reader(fh).get_summary()
        return summary is not None and summary.statistics is not None
    except Exception:
        return False


# ---------------------------------------------------------------------------
# Reader
# ---------------------------------------------------------------------------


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
    sequentially up to the last complete record).
    """

    def __init__(self, bag_dir: str | os.PathLike[str]) -> None:
        self.bag_dir = Path(bag_dir)
        if not self.bag_dir.is_dir():
            raise FileNotFoundError(f"bag directory {self.bag_dir} does not exist")
        meta_path = self.bag_dir / METADATA_FILE
        self.metadata: dict[str, Any] | None = None
        if meta_path.is_file():
            with open(meta_path, encoding="utf-8") as fh:
                loaded = yaml.safe_load(fh) or {}
            self.metadata = loaded.get("rosbag2_bagfile_information")
        paths: list[Path] = []
        if self.metadata and self.metadata.get("relative_file_paths"):
            paths = [self.bag_dir / p for p in self.metadata["relative_file_paths"]]
        if not paths or not all(p.is_file() for p in paths):
            paths = _mcap_files(self.bag_dir)
        if not paths:
            raise FileNotFoundError(f"no .mcap file in {self.bag_dir}")
        self.mcap_paths = paths
        self.complete = {p: _has_summary(p) for p in paths}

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
                with open(path, "rb") as fh:
                    summary = make_reader(fh).get_summary()
                assert summary is not None and summary.statistics is not None
                stats = summary.statistics.channel_message_counts
                for cid, ch in summary.channels.items():
                    infos.setdefault(ch.topic, (summary.schemas.get(ch.schema_id), ch))
                    counts[ch.topic] = counts.get(ch.topic, 0) + int(stats.get(cid, 0))
            else:
                scan = _Scan()
                per_channel: dict[int, int] = {}
                for msg in _scan_records(path, scan):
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

    # -- messages ------------------------------------------------------------

    def _iter_file(self, path: Path, topics: list[str] | None) -> Iterator[_Item]:
        wanted = set(topics) if topics is not None else None
        if self.complete[path]:
            with open(path, "rb") as fh:
                reader = make_reader(fh)
                yield from reader.iter_messages(topics=topics, log_time_order=True)
            return
        scan = _Scan()
        items: list[_Item] = []
        for msg in _scan_records(path, scan):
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
        for schema, ch, msg in self._iter_all(topics):
            key = (schema.name if schema else "", schema.id if schema else 0)
            dec = decoders.get(key)
            if dec is None:
                dec = factory.decoder_for(ch.message_encoding, schema)
                if dec is None:
                    raise ValueError(
                        f"cannot decode topic {ch.topic!r}: encoding {ch.message_encoding!r}, "
                        f"schema encoding {schema.encoding if schema else None!r}"
                    )
                decoders[key] = dec
            yield ch.topic, dec(msg.data), msg.log_time


def _mcap_files(bag_dir: Path) -> list[Path]:
    def index(p: Path) -> tuple[int, str]:
        m = re.search(r"_(\d+)\.mcap$", p.name)
        return (int(m.group(1)) if m else 0, p.name)

    return sorted((p for p in bag_dir.glob("*.mcap") if not p.name.startswith(".")), key=index)


# ---------------------------------------------------------------------------
# Recovery
# ---------------------------------------------------------------------------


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
    """
    bag = Path(bag_dir)
    paths = _mcap_files(bag)
    if not paths:
        raise FileNotFoundError(f"no .mcap file in {bag}")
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

    topics: dict[str, _TopicState] = {}
    summaries: list[_FileSummary] = []
    truncated = False
    discarded = 0
    had_summary = True
    for path in paths:
        had_summary = had_summary and _has_summary(path)
        tmp = path.with_name(f".{path.name}.recovering")
        if tmp.exists():
            tmp.unlink()
        out = _McapFile(tmp, chunk_size, compression, fsync=False)
        try:
            scan = _Scan()
            id_map: dict[int, int] = {}
            for msg in _scan_records(path, scan):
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
            summaries.append(_FileSummary(path.name, out.start_ns, out.end_ns, out.count))
            meta = _bag_metadata(summaries, list(topics.values()), custom_data, ros_distro)
            out.flush()
            out.add_metadata("rosbag2", {"serialized_metadata": _yaml_dump(meta)})
            out.close()
        except BaseException:
            out.abort()
            tmp.unlink(missing_ok=True)
            raise
        os.replace(tmp, path)
    meta = _bag_metadata(summaries, list(topics.values()), custom_data, ros_distro)
    written = _write_metadata_yaml(bag, meta)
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


def _copy_channel(out: _McapFile, ch: Channel, schema: Schema | None, topics: dict[str, _TopicState]) -> int:
    new_id = out.add_channel(
        ch.topic,
        schema.name if schema else "",
        schema.encoding if schema else "",
        bytes(schema.data) if schema else b"",
        ch.message_encoding,
        dict(ch.metadata),
    )
    if ch.topic not in topics:
        topics[ch.topic] = _TopicState(
            name=ch.topic,
            type_name=schema.name if schema else "",
            channel_id=new_id,
            offered_qos=ch.metadata.get("offered_qos_profiles", ""),
            type_hash=ch.metadata.get("topic_type_hash", ""),
            serialization_format=ch.message_encoding,
        )
    return new_id
