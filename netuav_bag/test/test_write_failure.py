"""The writer when the disk refuses a write: complete chunks kept, metadata.yaml for them, no more writes.

The failure is a real one: a file size limit (``RLIMIT_FSIZE``) makes the
kernel refuse the write that crosses it (``EFBIG``), as a full disk refuses
with ``ENOSPC``; the tmpfs test in tests/test_exhaustion_graph.py does the latter.
"""

from __future__ import annotations

import resource
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml
from mcap.exceptions import EndOfFile
from mcap.records import Message
from mcap.stream_reader import StreamReader
from sample_bags import STRING, T0, add_topics, encoder

from netuav_bag.rosbag2 import (
    INCOMPLETE_KEY,
    BagWriteError,
    Rosbag2McapReader,
    Rosbag2McapWriter,
    incomplete_reason,
)


@contextmanager
def file_size_limit(limit: int) -> Iterator[None]:
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    previous = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of the signal
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, previous)


def test_write_failure_keeps_complete_chunks(tmp_path: Path) -> None:
    enc = encoder(STRING)
    bag = tmp_path / "full"
    w = Rosbag2McapWriter(bag, chunk_size=4096, compression="none")
    add_topics(w)
    payloads = [f"message {i} " + "x" * 200 for i in range(2000)]
    written = 0
    with file_size_limit(64 * 1024), pytest.raises(BagWriteError) as failed:
        for i, p in enumerate(payloads):
            w.write("/chatter", enc({"data": p}), T0 + i)
            written += 1
    assert 0 < w.kept_message_count < written
    kept = w.kept_message_count
    assert "kept" in str(failed.value) and w.failure
    assert w.mcap_path.stat().st_size <= 64 * 1024
    with pytest.raises(ValueError):
        w.write("/chatter", enc({"data": "after"}), T0)
    w.close()  # idempotent after a failure: no summary is attempted

    reader = Rosbag2McapReader(bag)
    got = [d[1].data for d in reader.decoded()]
    assert got == payloads[:kept]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == kept
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts == {"/chatter": kept, "/uav1/pose": 0}
    assert INCOMPLETE_KEY in info["custom_data"]
    assert incomplete_reason(bag) == info["custom_data"][INCOMPLETE_KEY]
    assert not list(bag.glob(".*"))
    n = 0
    with open(w.mcap_path, "rb") as fh:  # mcap's own streaming reader: every kept message, then the cut
        try:
            for record in StreamReader(fh, skip_magic=False).records:
                n += isinstance(record, Message)
        except EndOfFile:
            pass
    assert n == kept


def test_complete_bag_is_not_incomplete(tmp_path: Path) -> None:
    bag = tmp_path / "ok"
    with Rosbag2McapWriter(bag) as w:
        add_topics(w)
    assert incomplete_reason(bag) is None
    (bag / "metadata.yaml").unlink()
    assert "no metadata.yaml" in (incomplete_reason(bag) or "")
