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
from sample_bags import POSE, STRING, T0, add_topics, encoder

from netuav_bag import msg_definitions as md
from netuav_bag.rosbag2 import (
    INCOMPLETE_KEY,
    BagWriteError,
    Rosbag2McapReader,
    Rosbag2McapWriter,
    incomplete_reason,
    offered_qos_yaml,
)
from netuav_bag.rosbag2.space_reserve import RESERVE_FILE, SpaceReserve
from netuav_testing.tmpfs import small_tmpfs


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


def test_the_space_reserve_covers_metadata_yaml(tmp_path: Path) -> None:
    """The reserve is a bound on metadata.yaml: checked against the file itself, up to 400 topics."""
    for n_topics in (0, 1, 40, 400):
        bag = tmp_path / f"topics{n_topics}"
        w = Rosbag2McapWriter(bag, custom_data={"netuav.scenario": "s" * 300})
        qos = "\n".join(offered_qos_yaml("best_effort", "transient_local", "keep_last", d) for d in (1, 10, 1000))
        for i in range(n_topics):
            w.add_topic(f"/fleet_{i:03d}/uav{i}/a_rather_long_topic_name_{i}", POSE, md.message_definition(POSE),
                        md.type_hash(POSE), qos)
        reserved = w.reserved_bytes
        assert (bag / RESERVE_FILE).stat().st_size == reserved
        w.close()
        written = (bag / "metadata.yaml").stat().st_size
        assert written <= reserved, (n_topics, written, reserved)
        assert reserved < 8 * written + 8192  # and not wastefully more
        assert w.reserved_bytes == 0 and not list(bag.glob(".*"))


def _fill(path: Path) -> None:
    """Take every byte the file system has left (what the other processes' logs do on a shared disk)."""
    with open(path, "ab", buffering=0) as fh:
        for block in (65536, 4096, 512, 64, 1):
            try:
                while True:
                    fh.write(bytes(block))
            except OSError:
                continue


@pytest.mark.parametrize("reserve", [True, False], ids=["with_reserve", "control_without_reserve"])
def test_a_full_disk_still_gets_metadata_yaml(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, reserve: bool) -> None:
    """A real full disk (a tmpfs this test mounts, root only), filled after every message by another file."""
    with small_tmpfs(tmp_path / "disk", "128k") as disk:
        if not reserve:
            monkeypatch.setattr(SpaceReserve, "ensure", lambda self, size: None)
        enc = encoder(STRING)
        bag = disk / "bag"
        w = Rosbag2McapWriter(bag, chunk_size=4096, compression="none")
        add_topics(w)
        with pytest.raises(BagWriteError):
            for i in range(100_000):
                w.write("/chatter", enc({"data": f"message {i} " + "x" * 100}), T0 + i)
                if i >= 300:  # ~9 chunks complete by then
                    _fill(disk / "logs")
        if not reserve:  # the condition is real: without the reserve, no room for metadata.yaml
            assert not (bag / "metadata.yaml").exists()
            return
        assert w.kept_message_count > 0
        reason = incomplete_reason(bag)
        assert reason is not None and "write failed" in reason
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert info["message_count"] == w.kept_message_count
        assert len(list(Rosbag2McapReader(bag).messages())) == w.kept_message_count
        assert not list(bag.glob(".*"))
