"""The recorder's write backlog: a bounded queue between the subscription callbacks and one writer thread.

ROS-free.  The callbacks (executor thread) only :meth:`WriteBacklog.put`; one
:class:`BacklogWriter` thread takes what is queued and writes it into a
:class:`~netuav_bag.rosbag2.Rosbag2McapWriter` (topics, messages, the periodic
flush, the close), so a slow disk blocks that thread only, never the
executor, and DDS histories keep being emptied.

Bounds: ``max_messages`` queued messages and ``max_bytes`` of queued payload
(serialized message bytes; each queued message also costs ~150 B of Python
objects, which ``max_messages`` bounds).  Drop policy when either bound is
reached: *tail drop* -- the arriving message is refused and counted per topic;
what is queued stays.  The bag then keeps a contiguous record up to the stall
and a gap while the disk cannot keep up (never a record with holes spread over
the backlog), and a refused message costs O(1) on the executor thread.
Control items (a new topic) are never refused.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from netuav_bag.rosbag2 import BagWriteError, Rosbag2McapWriter

__all__ = ["DROPPED_KEY", "DROPPED_TOPICS_KEY", "BacklogWriter", "WriteBacklog", "dropped_text"]

#: metadata.yaml ``custom_data`` keys: messages not written because the backlog was full, and per topic.
DROPPED_KEY = "netuav.dropped_write_backlog"
DROPPED_TOPICS_KEY = "netuav.dropped_write_backlog_topics"

#: How long :meth:`BacklogWriter.stop` waits for the close after the drain, s.
CLOSE_WAIT_S = 3.0
#: The writer takes the queue at most this often: batches, not a thread hand-off per message
#: (at 5,000 msg/s the hand-offs cost the recorder more than the writes).
BATCH_PERIOD_S = 0.02

_Message = tuple[str, bytes, int, int]  # topic, serialized data, log time ns, publish time ns


def dropped_text(per_topic: dict[str, int]) -> str:
    """``/a: 3, /b: 1`` (topics sorted, zeros left out)."""
    return ", ".join(f"{t}: {n}" for t, n in sorted(per_topic.items()) if n)


class WriteBacklog:
    """A bounded, thread-safe FIFO of messages (and control items) with per-topic drop counts."""

    def __init__(self, max_messages: int, max_bytes: int) -> None:
        if max_messages < 1 or max_bytes < 1:
            raise ValueError("max_messages and max_bytes must be >= 1")
        self.max_messages = max_messages
        self.max_bytes = max_bytes
        self._items: deque[_Message | Callable[[], Any]] = deque()
        self._cond = threading.Condition(threading.Lock())
        self._messages = 0
        self._bytes = 0
        self._closed = False
        self.dropped: dict[str, int] = {}  # per topic, refused (full) or discarded (stop deadline)
        self.dropped_total = 0
        self.accepted = 0
        self.peak_messages = 0
        self.peak_bytes = 0

    @property
    def queued_messages(self) -> int:
        return self._messages

    @property
    def queued_bytes(self) -> int:
        return self._bytes

    def put(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> bool:
        """Queue one message; False (and counted as dropped for ``topic``) if a bound is reached or closed."""
        size = len(data)
        with self._cond:
            if self._closed or self._messages >= self.max_messages or self._bytes + size > self.max_bytes:
                self.dropped[topic] = self.dropped.get(topic, 0) + 1
                self.dropped_total += 1
                return False
            self._items.append((topic, data, log_time_ns, publish_time_ns))
            self._messages += 1
            self._bytes += size
            self.accepted += 1
            if self._messages > self.peak_messages:
                self.peak_messages = self._messages
            if self._bytes > self.peak_bytes:
                self.peak_bytes = self._bytes
            self._cond.notify()
        return True

    def put_control(self, action: Callable[[], Any]) -> None:
        """Queue ``action`` (run by the writer thread, in order with the messages); never refused."""
        with self._cond:
            self._items.append(action)
            self._cond.notify()

    def take(self, timeout: float | None) -> list[_Message | Callable[[], Any]] | None:
        """Everything queued (waiting up to ``timeout`` s for something); None once closed and empty."""
        with self._cond:
            if not self._items and not self._closed:
                self._cond.wait(timeout)
            if not self._items:
                return None if self._closed else []
            items = list(self._items)
            self._items.clear()
            self._messages = 0
            self._bytes = 0
            return items

    def close(self) -> None:
        """Refuse (and count) every further message; :meth:`take` returns None once what is queued is taken."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def count_dropped(self, items: list[_Message | Callable[[], Any]]) -> int:
        """Count the messages of ``items`` (taken but not to be written) as dropped; how many there were."""
        n = 0
        with self._cond:
            for item in items:
                if isinstance(item, tuple):
                    self.dropped[item[0]] = self.dropped.get(item[0], 0) + 1
                    n += 1
            self.dropped_total += n
        return n


class BacklogWriter:
    """The one thread that writes a :class:`WriteBacklog` into a bag.

    ``flush_period`` (s, 0: never) ends the open chunk that often while there
    is something unflushed.  A failed write (:class:`BagWriteError`: the writer
    kept its complete chunks) is passed once to ``on_failure`` (from this
    thread); everything taken after it is discarded (not counted as a backlog
    drop: it is what the failure cost).  :meth:`stop` drains the backlog for at
    most ``drain_timeout`` s, counts the rest as dropped, records the drop
    counts in the bag's ``custom_data`` and closes the bag.
    """

    def __init__(self, writer: Rosbag2McapWriter, backlog: WriteBacklog, flush_period: float,
                 on_failure: Callable[[BagWriteError], None]) -> None:
        self.writer = writer
        self.backlog = backlog
        self.flush_period = flush_period
        self.on_failure = on_failure
        self.failure: BagWriteError | None = None
        self.close_error: BaseException | None = None
        self.lost_after_failure = 0
        self._deadline: float | None = None
        self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        unflushed = False
        next_flush = time.monotonic() + self.flush_period
        last_take = 0.0
        while True:
            if (pause := last_take + BATCH_PERIOD_S - time.monotonic()) > 0 and self._deadline is None:
                time.sleep(pause)
            timeout = max(0.0, next_flush - time.monotonic()) if unflushed and self.flush_period > 0 else 0.5
            items = self.backlog.take(timeout)
            last_take = time.monotonic()
            if items is None:
                break
            for i, item in enumerate(items):
                if self._deadline is not None and time.monotonic() > self._deadline:
                    self.backlog.count_dropped(items[i:])
                    self._discard_rest()
                    items = []
                    break
                if self.failure is not None:
                    self.lost_after_failure += isinstance(item, tuple)
                    continue
                try:
                    if isinstance(item, tuple):
                        self.writer.write(*item)
                        unflushed = True
                    else:
                        item()
                except BagWriteError as exc:
                    self._failed(exc)
            if unflushed and self.failure is None and self.flush_period > 0 and time.monotonic() >= next_flush:
                try:
                    self.writer.flush()
                except BagWriteError as exc:
                    self._failed(exc)
                unflushed = False
                next_flush = time.monotonic() + self.flush_period
            elif not unflushed:
                next_flush = time.monotonic() + self.flush_period
        if self.failure is None:
            self.writer.custom_data[DROPPED_KEY] = str(self.backlog.dropped_total)
            if self.backlog.dropped_total:
                self.writer.custom_data[DROPPED_TOPICS_KEY] = dropped_text(self.backlog.dropped)
            try:
                self.writer.close()
            except BaseException as exc:  # re-raised by stop() on the caller's thread
                self.close_error = exc

    def _discard_rest(self) -> None:
        """Past the stop deadline: everything still queued is dropped (the backlog is closed: take ends)."""
        while (rest := self.backlog.take(0.0)) is not None:
            self.backlog.count_dropped(rest)

    def _failed(self, exc: BagWriteError) -> None:
        if self.failure is None:
            self.failure = exc
            self.on_failure(exc)

    def stop(self, drain_timeout: float) -> bool:
        """Write what is queued (for at most ``drain_timeout`` s), then close the bag; True if all was written.

        Raises what closing the bag raised.  Waits a further :data:`CLOSE_WAIT_S`
        at most for the close itself (the summary; then the bag is left as a
        killed recorder's, which ``scripts/recover_bag.sh`` reads).
        """
        before = self.backlog.dropped_total
        self.backlog.close()
        self._deadline = time.monotonic() + drain_timeout
        self._thread.join(drain_timeout + CLOSE_WAIT_S)
        if self.close_error is not None:
            raise self.close_error
        return self.backlog.dropped_total == before and not self._thread.is_alive()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()
