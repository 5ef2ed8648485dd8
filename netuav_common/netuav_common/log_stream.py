"""A node's stderr that a full disk cannot turn into an exception.

A node's log is its stderr, redirected to a file that may sit on the disk
the recorder fills (``run_graph.sh --out`` on a small filesystem). Python's
``print(..., file=sys.stderr)`` then raises ``OSError: [Errno 28]`` and a
node that did its job exits 1 on its last log line. rcutils' own logging
(C, straight to fd 2) already ignores such errors; :class:`LossTolerantStream`
gives Python's writes the same behaviour: each write goes to the file
descriptor unbuffered (nothing is left to fail again at exit), and what the
disk does not take is counted, not raised.
"""

from __future__ import annotations

import os
import sys

__all__ = ["LossTolerantStream", "tolerate_stderr_loss"]


class LossTolerantStream:
    """A text stream over a file descriptor whose failed writes are counted and dropped."""

    encoding = "utf-8"
    errors = "backslashreplace"

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.lost_writes = 0

    def write(self, text: str) -> int:
        data = text.encode(self.encoding, self.errors)
        try:
            while data:
                data = data[os.write(self.fd, data):]
        except OSError:  # ENOSPC, EPIPE, EIO: the log loses this line, the node goes on
            self.lost_writes += 1
        return len(text)

    def flush(self) -> None:
        """Nothing is buffered."""

    def fileno(self) -> int:
        return self.fd

    def isatty(self) -> bool:
        return os.isatty(self.fd)

    def writable(self) -> bool:
        return True


def tolerate_stderr_loss() -> LossTolerantStream:
    """Replace ``sys.stderr`` by a :class:`LossTolerantStream` on its file descriptor (once)."""
    if not isinstance(sys.stderr, LossTolerantStream):
        sys.stderr.flush()
        sys.stderr = LossTolerantStream(sys.stderr.fileno())
    return sys.stderr
