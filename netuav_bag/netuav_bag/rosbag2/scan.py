"""Sequential, crash-tolerant scanning of an MCAP file's records (no summary needed)."""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from .layout import MAGIC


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


def scan_records(path: Path, scan: Scan) -> Iterator[Message]:
    """Yield messages of all complete records, filling ``scan`` as it goes.

    Stops cleanly at the first incomplete or undecodable top-level record
    (a recording killed mid-chunk), setting ``scan.truncated``.
    """
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        scan.file_size = size
        if fh.read(len(MAGIC)) != MAGIC:
            raise McapError(f"{path}: not an MCAP file (bad magic)")
        pos = len(MAGIC)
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
                if fh.read(len(MAGIC)) == MAGIC:
                    scan.valid_end = pos + len(MAGIC)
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


def has_summary(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            summary = make_reader(fh).get_summary()
        return summary is not None and summary.statistics is not None
    except Exception:
        return False
