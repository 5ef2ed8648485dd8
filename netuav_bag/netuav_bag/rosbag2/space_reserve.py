"""Disk space held back for metadata.yaml, so a full disk still gets one.

When the disk fills up, the writer cuts the MCAP file back to its last
complete chunk and writes metadata.yaml for what it kept. Cutting back frees
only what the failed chunk had written, often nothing (the other processes'
logs on the same disk take every page that frees up), so metadata.yaml
would fail too. The writer therefore keeps a hidden file in the bag
directory as large as metadata.yaml will be (it grows with each topic) and
deletes it just before writing metadata.yaml. A killed writer leaves it
behind; ``recover_bag`` deletes it.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

__all__ = ["RESERVE_FILE", "SpaceReserve", "metadata_size_bound", "topic_entry_bound"]

RESERVE_FILE = ".metadata.reserve"
#: metadata.yaml without topics (bag fields, the file entry, custom_data), bytes; about 1 KiB in practice.
_BASE_BYTES = 4096
#: A topic's entry beyond its name, type, QoS string and type hash (keys, counts, indentation); about 150.
_TOPIC_OVERHEAD_BYTES = 512


def topic_entry_bound(fields: tuple[str, ...]) -> int:
    """An upper bound on one topic's entry in metadata.yaml, from its string fields, bytes."""
    return _TOPIC_OVERHEAD_BYTES + 2 * sum(map(len, fields))


def metadata_size_bound(topic_entries_bytes: int, custom_bytes: int = 0) -> int:
    """An upper bound on metadata.yaml's size, from the sum of :func:`topic_entry_bound` over its topics, bytes."""
    return _BASE_BYTES + custom_bytes + topic_entries_bytes


class SpaceReserve:
    """A file of ``size`` bytes of allocated space that :meth:`release` gives back."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.size = 0

    def ensure(self, size: int) -> None:
        """Grow the reserve to at least ``size`` bytes; raises ``OSError`` (ENOSPC) when the disk has no room."""
        if size <= self.size:
            return
        fd = os.open(self.path, os.O_WRONLY | os.O_CREAT, 0o644)
        try:
            try:
                os.posix_fallocate(fd, 0, size)
            except OSError as exc:
                if exc.errno not in (errno.EOPNOTSUPP, errno.EINVAL):
                    raise
                os.pwrite(fd, bytes(size - self.size), self.size)  # a file system without fallocate
        finally:
            os.close(fd)
        self.size = size

    def release(self) -> None:
        """Give the space back (idempotent)."""
        self.path.unlink(missing_ok=True)
        self.size = 0
