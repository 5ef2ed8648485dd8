"""Sequential, crash-tolerant scanning of an MCAP file's records, and the check of its summary.

Every length the file states (a record's, a chunk's records and uncompressed
size, a summary offset) is checked against what the file holds before
anything is read or allocated for it, and every step advances by at least one
record header, so a damaged file costs time and memory proportional to its
size. The first record that fails a check ends the scan; what it was is
:attr:`Scan.damage` (``"offset N: what"``).
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, ChunkIndex, Footer, Header, Message, Metadata, Schema, Statistics

from netuav_common.errors import BagError

from .layout import MAGIC

#: A chunk may claim at most this many bytes decompressed (libmcap writes 768 KiB chunks; rosbag2 at most 4 GiB).
MAX_CHUNK_BYTES = 1 << 30
_HEAD = struct.Struct("<BQ")  # opcode, record length
_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary_start, summary_offset_start, summary_crc
_CHUNK_FIXED = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length
_COMPRESSIONS = ("", "zstd", "lz4")


class RecordFault(ValueError):
    """A record that does not hold what its fields claim (internal: becomes :attr:`Scan.damage`)."""


@dataclass
class Scan:
    """Result of reading an MCAP file front to back, stopping at damage."""

    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    footer: Footer | None = None
    truncated: bool = False
    valid_end: int = 0
    file_size: int = 0
    damage: str | None = None  # "offset N: what", where the scan stopped early
    messages: int = 0


def scan_records(path: Path, scan: Scan) -> Iterator[Message]:
    """Yield messages of all complete records, filling ``scan`` as it goes.

    Stops cleanly at the first incomplete or undecodable top-level record
    (a recording killed mid-chunk), setting ``scan.truncated`` and ``scan.damage``.

    Raises
    ------
    BagError
        The file is not an MCAP file at all (empty, or no MCAP magic).
    """
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        scan.file_size = size
        if fh.read(len(MAGIC)) != MAGIC:
            what = "the file is empty" if size == 0 else "no MCAP magic (not an MCAP file)"
            raise BagError(f"{what}; expected an MCAP file starting with {MAGIC!r}", path, "offset 0")
        pos = len(MAGIC)
        scan.valid_end = pos

        def stop(what: str) -> None:
            scan.truncated = True
            scan.damage = f"offset {pos}: {what}"

        while True:
            head = fh.read(_HEAD.size)
            if len(head) < _HEAD.size:
                return stop(f"file ends {len(head)} bytes into a record header (truncated)" if head
                            else "file ends without a footer (truncated)")
            opcode, length = _HEAD.unpack(head)
            if opcode == 0:
                return stop("record opcode 0 (not a record)")
            if pos + _HEAD.size + length > size:
                return stop(f"record 0x{opcode:02x} claims {length} bytes, the file holds "
                            f"{size - pos - _HEAD.size} after its header (truncated or damaged)")
            body = fh.read(length)
            try:
                records = _parse_top_level(opcode, body)
            except Exception as exc:  # noqa: BLE001 - whatever mcap's parsers raise on a damaged body
                return stop(f"record 0x{opcode:02x} ({length} bytes) is damaged: {_describe(exc)}")
            pos += _HEAD.size + length
            scan.valid_end = pos
            for rec in records:
                if isinstance(rec, Message):
                    scan.messages += 1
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
                if fh.read(len(MAGIC)) == MAGIC:
                    scan.valid_end = pos + len(MAGIC)
                else:
                    stop("no MCAP magic after the footer")
                return


def _describe(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _parse_top_level(opcode: int, body: bytes) -> list[Any]:
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.CHUNK:
        return list(_chunk_records(body))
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


def chunk_fault(head: bytes, record_length: int) -> str | None:
    """What is wrong with a chunk record whose body starts with ``head`` (``record_length`` bytes), or None.

    Checks every size the chunk claims against the record and
    :data:`MAX_CHUNK_BYTES`, and a compressed frame's own content size against
    the chunk's, from the first bytes alone: nothing is decompressed or allocated.
    """
    if len(head) < _CHUNK_FIXED.size:
        return f"chunk record of {record_length} bytes is shorter than a chunk header"
    _start, _end, usize, _crc, clen = _CHUNK_FIXED.unpack_from(head)
    if clen > 16:
        return f"chunk compression name of {clen} bytes (expected one of {_COMPRESSIONS})"
    at = _CHUNK_FIXED.size + clen
    if len(head) < at + 8:
        return f"chunk record of {record_length} bytes is shorter than a chunk header"
    compression = head[_CHUNK_FIXED.size:at].decode("utf-8", "replace")
    if compression not in _COMPRESSIONS:
        return f"chunk compression {compression!r} (expected one of {_COMPRESSIONS})"
    (data_length,) = struct.unpack_from("<Q", head, at)
    if data_length != record_length - at - 8:
        return f"chunk data claims {data_length} bytes, its record holds {record_length - at - 8}"
    if usize > MAX_CHUNK_BYTES:
        return f"chunk claims {usize} bytes uncompressed (at most {MAX_CHUNK_BYTES})"
    data = head[at + 8:]
    if compression == "" and usize != data_length:
        return f"uncompressed chunk claims {usize} bytes, holds {data_length}"
    framed = _frame_content_size(compression, data)
    if framed is not None and framed != usize:
        return f"chunk claims {usize} bytes uncompressed, its {compression} frame {framed}"
    return None


def _frame_content_size(compression: str, data: bytes) -> int | None:
    """The content size a zstd/lz4 frame header states, None when it states none (or is too short to tell)."""
    try:
        if compression == "zstd":
            import zstandard

            size = zstandard.frame_content_size(data[:18])
            return None if size < 0 else int(size)
        if compression == "lz4":
            import lz4.frame

            info = lz4.frame.get_frame_info(data[:19])
            return int(info["content_size"]) or None
    except Exception as exc:  # noqa: BLE001 - a damaged frame header
        raise RecordFault(f"damaged {compression} frame header: {_describe(exc)}") from exc
    return None


def _chunk_records(body: bytes) -> Iterator[Any]:
    """The records of one chunk, its sizes and CRC checked before it is decompressed."""
    fault = chunk_fault(body[:_CHUNK_FIXED.size + 16 + 8 + 19], len(body))
    if fault:
        raise RecordFault(fault)
    chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
    usize = chunk.uncompressed_size
    if chunk.compression == "zstd":
        import zstandard

        with zstandard.ZstdDecompressor().stream_reader(chunk.data) as reader:  # grows with what is there
            parts: list[bytes] = []
            got = 0
            while got <= usize and (piece := reader.read(min(1 << 20, usize + 1 - got))):
                parts.append(piece)
                got += len(piece)
        data = b"".join(parts)
    elif chunk.compression == "lz4":
        import lz4.frame

        data = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=usize)
    else:
        data = chunk.data
    if len(data) != usize:
        raise RecordFault(f"chunk decompresses to {len(data)} bytes, claims {usize}")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise RecordFault("chunk CRC mismatch")
    pos = 0
    while pos < len(data):
        if pos + _HEAD.size > len(data):
            raise RecordFault(f"chunk ends {len(data) - pos} bytes into a record header")
        opcode, length = _HEAD.unpack_from(data, pos)
        end = pos + _HEAD.size + length
        if end > len(data):
            raise RecordFault(f"record 0x{opcode:02x} in a chunk claims {length} bytes, "
                              f"the chunk holds {len(data) - pos - _HEAD.size}")
        sub = data[pos + _HEAD.size:end]
        stream = ReadDataStream(io.BytesIO(sub))
        if opcode == Opcode.MESSAGE:
            yield Message.read(stream, length)
        elif opcode == Opcode.SCHEMA:
            yield Schema.read(stream)
        elif opcode == Opcode.CHANNEL:
            yield Channel.read(stream)
        pos = end


@dataclass(frozen=True)
class SummaryCheck:
    """Whether a file's summary can be trusted for an indexed read, and if not, why."""

    usable: bool
    why: str = ""


def check_summary(path: Path) -> SummaryCheck:
    """Is the summary of ``path`` whole (footer, CRC, statistics) and does every chunk index hold?

    Reads the footer, the summary section (its CRC checked when written) and
    each indexed chunk's header only; a file that fails is read sequentially
    instead (:func:`scan_records`).
    """
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        tail_size = _FOOTER.size + len(MAGIC)
        if size < len(MAGIC) + tail_size:
            return SummaryCheck(False, "too short for a footer")
        fh.seek(size - tail_size)
        tail = fh.read(tail_size)
        if tail[-len(MAGIC):] != MAGIC:
            return SummaryCheck(False, "no MCAP magic at the end")
        opcode, length, summary_start, _offsets, crc = _FOOTER.unpack_from(tail)
        footer_pos = size - tail_size
        if opcode != Opcode.FOOTER or length != _FOOTER.size - _HEAD.size:
            return SummaryCheck(False, f"no footer record at offset {footer_pos}")
        if not len(MAGIC) <= summary_start < footer_pos:
            return SummaryCheck(False, f"footer's summary_start {summary_start} outside the file's data")
        fh.seek(summary_start)
        section = fh.read(footer_pos - summary_start)
        if crc and zlib.crc32(tail[:_FOOTER.size - 4], zlib.crc32(section)) != crc:
            return SummaryCheck(False, "summary CRC mismatch")
        statistics = False
        chunk_indexes: list[ChunkIndex] = []
        pos = 0
        while pos < len(section):
            if pos + _HEAD.size > len(section):
                return SummaryCheck(False, f"summary record header cut at offset {summary_start + pos}")
            op, rlen = _HEAD.unpack_from(section, pos)
            end = pos + _HEAD.size + rlen
            if end > len(section):
                return SummaryCheck(False, f"summary record at offset {summary_start + pos} claims {rlen} bytes")
            stream = ReadDataStream(io.BytesIO(section[pos + _HEAD.size:end]))
            try:
                if op == Opcode.CHUNK_INDEX:
                    chunk_indexes.append(ChunkIndex.read(stream))
                elif op == Opcode.STATISTICS:
                    Statistics.read(stream)
                    statistics = True
            except Exception as exc:  # noqa: BLE001 - a damaged summary record
                return SummaryCheck(False, f"summary record at offset {summary_start + pos}: {_describe(exc)}")
            pos = end
        if not statistics:
            return SummaryCheck(False, "no statistics record in the summary")
        for ci in chunk_indexes:
            start, clen = ci.chunk_start_offset, ci.chunk_length
            if start < len(MAGIC) or start + clen > summary_start or clen < _HEAD.size:
                return SummaryCheck(False, f"chunk index points at {start}+{clen}, outside the data section")
            fh.seek(start)
            head = fh.read(min(clen, _HEAD.size + _CHUNK_FIXED.size + 16 + 8 + 19))
            op, rlen = _HEAD.unpack_from(head)
            if op != Opcode.CHUNK or rlen != clen - _HEAD.size:
                return SummaryCheck(False, f"no chunk of {clen} bytes at offset {start}")
            try:
                fault = chunk_fault(head[_HEAD.size:], rlen)
            except RecordFault as exc:
                fault = str(exc)
            if fault:
                return SummaryCheck(False, f"offset {start}: {fault}")
    return SummaryCheck(True)


def has_summary(path: Path) -> bool:
    """True when the file's summary can be trusted for an indexed read (:func:`check_summary`)."""
    return check_summary(path).usable
