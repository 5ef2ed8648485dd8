"""The recorder's write backlog and its writer thread (netuav_bag.write_backlog), on real bag files.

The writer thread is held up by a control item that waits on an event the
test sets (the thread really blocks, as on a slow disk), so what is queued,
refused and written is deterministic; the counts are read back with the
independent mcap reader and metadata.yaml.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from sample_bags import STRING, T0, add_topics, encoder
from test_write_failure import file_size_limit

from netuav_bag.rosbag2 import BagWriteError, Rosbag2McapWriter, incomplete_reason
from netuav_bag.write_backlog import DROPPED_KEY, DROPPED_TOPICS_KEY, BacklogWriter, WriteBacklog


def _read_counts(bag: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    with open(next(bag.glob("*.mcap")), "rb") as fh:
        for _schema, channel, _message in make_reader(fh).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def _custom(bag: Path) -> dict[str, str]:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"] or {}


def test_bounds_and_tail_drop() -> None:
    q = WriteBacklog(max_messages=3, max_bytes=100)
    assert [q.put("/a", b"x" * 10, i, i) for i in range(4)] == [True, True, True, False]
    assert q.dropped == {"/a": 1} and q.queued_messages == 3 and q.queued_bytes == 30
    items = q.take(0.0)
    assert items is not None and [it[2] for it in items if isinstance(it, tuple)] == [0, 1, 2]  # FIFO, oldest kept
    assert q.queued_messages == 0 and q.queued_bytes == 0
    # The byte bound: 60 + 50 > 100 refuses the second; a small one still fits.
    assert q.put("/b", b"y" * 60, 0, 0) and not q.put("/b", b"y" * 50, 1, 1) and q.put("/a", b"z" * 40, 2, 2)
    assert q.dropped == {"/a": 1, "/b": 1} and q.dropped_total == 2 and q.peak_bytes == 100
    q.put_control(lambda: None)  # control items are never refused
    assert len(q.take(0.0) or []) == 3
    q.close()
    assert not q.put("/a", b"", 3, 3) and q.dropped["/a"] == 2
    assert q.take(0.0) is None
    with pytest.raises(ValueError):
        WriteBacklog(0, 10)


def test_take_waits_for_a_put() -> None:
    q = WriteBacklog(10, 1000)
    assert q.take(0.05) == []
    threading.Timer(0.1, lambda: q.put("/a", b"1", 1, 1)).start()
    t0 = time.monotonic()
    got = q.take(5.0)
    assert got and time.monotonic() - t0 < 4.0


def _stalled_writer(tmp_path: Path, max_messages: int, flush_period: float = 0.0):
    w = Rosbag2McapWriter(tmp_path / "bag", chunk_size=4096, compression="none")
    q = WriteBacklog(max_messages=max_messages, max_bytes=1 << 20)
    failures: list[BagWriteError] = []
    bw = BacklogWriter(w, q, flush_period, failures.append)
    q.put_control(lambda: add_topics(w))
    release = threading.Event()
    q.put_control(lambda: release.wait(30.0))
    return w, q, bw, release, failures


def test_a_stalled_writer_drops_the_excess_and_records_it(tmp_path: Path) -> None:
    enc = encoder(STRING)
    w, q, bw, release, failures = _stalled_writer(tmp_path, max_messages=50)
    time.sleep(0.2)  # the thread takes the control items and blocks in the second
    accepted = sum(q.put("/chatter", enc({"data": f"m{i}"}), T0 + i, T0 + i) for i in range(80))
    assert accepted == 50 and q.dropped == {"/chatter": 30}
    release.set()
    deadline = time.monotonic() + 10.0
    while q.queued_messages and time.monotonic() < deadline:  # the thread takes the backlog
        time.sleep(0.01)
    for i in range(80, 90):  # once the disk is back, everything fits again
        assert q.put("/chatter", enc({"data": f"m{i}"}), T0 + i, T0 + i)
    assert bw.stop(drain_timeout=10.0)
    assert not failures and not bw.running
    bag = tmp_path / "bag"
    assert _read_counts(bag) == {"/chatter": 60} == {k: v for k, v in w.topic_counts().items() if v}
    assert _custom(bag) == {DROPPED_KEY: "30", DROPPED_TOPICS_KEY: "/chatter: 30"}


def test_stop_drains_within_its_deadline_and_counts_the_rest(tmp_path: Path) -> None:
    enc = encoder(STRING)
    w, q, bw, release, _ = _stalled_writer(tmp_path, max_messages=1000)
    time.sleep(0.2)
    for i in range(100):
        assert q.put("/chatter", enc({"data": f"m{i}"}), T0 + i, T0 + i)
    threading.Timer(0.5, release.set).start()  # the disk comes back after the stop's deadline
    t0 = time.monotonic()
    assert not bw.stop(drain_timeout=0.2)
    assert time.monotonic() - t0 < 5.0
    bag = tmp_path / "bag"
    written = _read_counts(bag).get("/chatter", 0)
    assert written + q.dropped_total == 100 and q.dropped_total > 0
    assert _custom(bag)[DROPPED_KEY] == str(q.dropped_total)


def test_a_clean_run_records_zero(tmp_path: Path) -> None:
    enc = encoder(STRING)
    w = Rosbag2McapWriter(tmp_path / "bag", chunk_size=512, compression="zstd")
    q = WriteBacklog(10_000, 1 << 20)
    bw = BacklogWriter(w, q, 0.05, lambda exc: None)
    q.put_control(lambda: add_topics(w))
    for i in range(500):
        assert q.put("/chatter", enc({"data": f"m{i}"}), T0 + i, T0 + i)
    time.sleep(0.2)
    assert w.flushed_message_count > 0  # the periodic flush ran on the writer thread
    assert bw.stop(5.0)
    assert _read_counts(tmp_path / "bag") == {"/chatter": 500}
    assert _custom(tmp_path / "bag") == {DROPPED_KEY: "0"}


def test_a_failed_write_is_reported_once_and_the_bag_keeps_its_chunks(tmp_path: Path) -> None:
    enc = encoder(STRING)
    w = Rosbag2McapWriter(tmp_path / "bag", chunk_size=4096, compression="none")
    q = WriteBacklog(100_000, 1 << 24)
    failures: list[BagWriteError] = []
    with file_size_limit(64 * 1024):
        bw = BacklogWriter(w, q, 0.0, failures.append)
        q.put_control(lambda: add_topics(w))
        for i in range(2000):
            q.put("/chatter", enc({"data": f"message {i} " + "x" * 200}), T0 + i, T0 + i)
        bw.stop(10.0)
    assert len(failures) == 1 and "kept" in str(failures[0])
    assert bw.lost_after_failure > 0 and q.dropped_total == 0
    bag = tmp_path / "bag"
    reason = incomplete_reason(bag)
    assert reason is not None and "write failed" in reason
    assert 0 < w.kept_message_count < 2000
