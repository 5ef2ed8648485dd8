"""The bag writer: topics, messages, metadata.yaml, close."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .layout import DEFAULT_CHUNK_SIZE, MESSAGE_ENCODING, ROS_DISTRO, SCHEMA_ENCODING
from .mcap_file import CompleteState, McapFile
from .metadata import (
    EXPERIMENT_FIELD,
    EXPERIMENT_KEY,
    INCOMPLETE_KEY,
    FileSummary,
    TopicState,
    bag_metadata,
    write_metadata_yaml,
)
from .space_reserve import RESERVE_FILE, SpaceReserve, metadata_size_bound, topic_entry_bound
from .yaml_text import yaml_dump


class BagWriteError(OSError):
    """Writing the bag failed (disk full, I/O error); the writer took what was complete."""


class Rosbag2McapWriter:
    """Write a rosbag2 (Jazzy) MCAP bag directory.

    ``write`` is not thread-safe; call it from one thread (or lock around it).
    Each chunk is handed to the OS as soon as it is complete (``chunk_size``
    bytes of uncompressed records), so a killed process leaves a file that
    ``Rosbag2McapReader`` / ``recover_bag`` read up to its last chunk; call
    ``flush()`` to bound the loss in time as well. While it writes, it holds
    the space metadata.yaml will need (:mod:`.space_reserve`), so a full disk
    still gets one. ``experiment`` (a YAML text) goes into metadata.yaml's
    ``custom_data`` and into an MCAP metadata record written first
    (:data:`.metadata.EXPERIMENT_KEY`).
    """

    def __init__(
        self,
        bag_dir: str | os.PathLike[str],
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: str = "zstd",
        *,
        custom_data: dict[str, str] | None = None,
        experiment: str | None = None,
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
        self._file = McapFile(self.bag_dir / self.relative_file_path, chunk_size, compression, fsync)
        if experiment is not None:  # the record first, so that a killed writer's file has it too
            self.custom_data[EXPERIMENT_KEY] = experiment
            self._file.add_metadata(EXPERIMENT_KEY, {EXPERIMENT_FIELD: experiment})
        self._topics: dict[str, TopicState] = {}
        self._topic_entries_bytes = 0  # running sum of topic_entry_bound: no walk over every topic per add_topic
        self._reserve = SpaceReserve(self.bag_dir / RESERVE_FILE)
        self._reserve.ensure(self._metadata_size_bound())
        self._closed = False
        self.failure: str | None = None
        self._salvaged: CompleteState | None = None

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
    def kept_message_count(self) -> int:
        """Messages in the bag as it stands: all of them, or after a failure those of the complete chunks."""
        return self._salvaged.count if self._salvaged is not None else self._file.count

    @property
    def reserved_bytes(self) -> int:
        """Space held for metadata.yaml now (0 once it is written)."""
        return self._reserve.size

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
        self._topics[name] = TopicState(name, type_name, channel_id, offered_qos, type_hash, serialization_format)
        self._topic_entries_bytes += topic_entry_bound((name, type_name, offered_qos, type_hash, serialization_format))
        try:
            self._reserve.ensure(self._metadata_size_bound())
        except OSError as exc:
            raise self._fail(exc) from exc
        return channel_id

    def _metadata_size_bound(self) -> int:
        custom = sum(len(k) + len(v) for k, v in self.custom_data.items())
        return metadata_size_bound(self._topic_entries_bytes, custom)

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
        try:
            self._file.write(
                t.channel_id,
                data,
                log_time_ns,
                log_time_ns if publish_time_ns is None else publish_time_ns,
                t.count,
            )
        except OSError as exc:
            raise self._fail(exc) from exc
        t.count += 1

    def flush(self) -> None:
        """End the current chunk now and hand it to the OS."""
        self._check_open()
        try:
            self._file.flush()
        except OSError as exc:
            raise self._fail(exc) from exc

    def _fail(self, exc: OSError) -> BagWriteError:
        """A write failed: keep the complete chunks, write metadata.yaml for them, stop writing.

        The file is cut back to its last complete chunk (no summary: it reads
        as a killed recorder's file does); metadata.yaml counts those messages
        and names the failure under ``custom_data`` (:data:`INCOMPLETE_KEY`).
        Writing metadata.yaml may fail too on a full disk; then
        ``scripts/recover_bag.sh`` (with space) rebuilds it.
        """
        self.failure = f"{exc.strerror or exc}" if isinstance(exc, OSError) else str(exc)
        self._closed = True
        state = self._salvaged = self._file.salvage()
        by_channel = state.channel_counts
        topics = [TopicState(t.name, t.type_name, t.channel_id, t.offered_qos, t.type_hash,
                             t.serialization_format, by_channel.get(t.channel_id, 0))
                  for t in self._topics.values()]
        custom = {**self.custom_data, INCOMPLETE_KEY: f"write failed: {self.failure}; kept the "
                  f"{state.count} messages of the complete chunks"}
        meta = bag_metadata([FileSummary(self.relative_file_path, state.start_ns, state.end_ns, state.count)],
                            topics, custom, self.ros_distro)
        self._reserve.release()
        try:
            write_metadata_yaml(self.bag_dir, meta)
        except OSError:
            pass  # no space even so (the reserve is an estimate): recover_bag rebuilds it
        return BagWriteError(exc.errno, f"bag {self.bag_dir}: write failed ({self.failure}); "
                             f"kept {state.count} messages up to the last complete chunk")

    def metadata(self) -> dict[str, Any]:
        """The BagMetadata mapping (what goes under rosbag2_bagfile_information)."""
        f = self._file
        return bag_metadata(
            [FileSummary(self.relative_file_path, f.start_ns, f.end_ns, f.count)],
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
            self._file.add_metadata("rosbag2", {"serialized_metadata": yaml_dump(meta)})
            self._file.close()
        except BaseException:
            self._file.abort()
            raise
        self._reserve.release()
        write_metadata_yaml(self.bag_dir, meta)

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"bag {self.bag_dir} is closed")

    def __enter__(self) -> Rosbag2McapWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
