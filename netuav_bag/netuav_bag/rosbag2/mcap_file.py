"""One rosbag2-style MCAP file on disk: chunked, indexed, every completed chunk flushed to the OS."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from mcap.writer import IndexType
from mcap.writer import Writer as _McapWriter

from .layout import COMPRESSIONS, LIBRARY, PROFILE, RECORD_OVERHEAD


@dataclass(frozen=True)
class CompleteState:
    """The file as of its last complete chunk: end offset, messages, time span, messages per channel."""

    offset: int
    count: int
    start_ns: int
    end_ns: int
    channel_counts: dict[int, int]


class McapFile:
    """One rosbag2-style MCAP file; flushes every completed chunk to the OS."""

    def __init__(self, path: Path, chunk_size: int, compression: str, fsync: bool) -> None:
        try:
            ctype = COMPRESSIONS[compression.lower()]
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
        self._channel_counts: dict[int, int] = {}
        self.last_chunk = CompleteState(self._fh.tell(), 0, 0, 0, {})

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
        self._channel_counts[channel_id] = self._channel_counts.get(channel_id, 0) + 1
        self._pending += len(data) + RECORD_OVERHEAD
        if self._pending >= self._chunk_size:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk (if it has messages) and hand it to the OS."""
        self._mcap.flush()
        if self._fsync:
            os.fsync(self._fh.fileno())
        self._pending = 0
        self.flushed_count = self.count
        self.last_chunk = CompleteState(self._fh.tell(), self.count, self.start_ns, self.end_ns,
                                        dict(self._channel_counts))

    def salvage(self) -> CompleteState:
        """After a failed write: cut the file back to its last complete chunk and close it.

        Whatever the failed write left behind (a partial chunk) is removed,
        which also gives its space back on a full disk; the file then reads as
        a killed recorder's does (complete chunks, no summary).
        """
        self.closed = True
        try:
            self._fh.close()
        except OSError:
            pass  # the buffered rest of the failed chunk: cut off below anyway
        os.truncate(self.path, self.last_chunk.offset)
        self.flushed_count = self.last_chunk.count
        return self.last_chunk

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record (outside any chunk); then the open chunk is ended, and the file is complete up to here."""
        self._mcap.add_metadata(name, data)
        self.flush()  # a later failed write's salvage cuts back to here, not before the record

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
