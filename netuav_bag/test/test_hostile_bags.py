"""Hostile bags (issue 30): a corpus of damaged bags the project wrote, and property tests of writer and recovery.

Every case must meet the error contract: the reader and recover_bag either
work or raise :class:`BagError` (one line, naming the file), never another
exception, never a hang (an alarm per case), and reading takes at most twice
the memory of reading the intact bag (tracemalloc peak; plus 64 KiB for these
tiny files, where a decoder's fixed buffers dominate). Recovery oracles come
from the record boundaries this file finds by itself in the intact file, and
from the messages it generated, not from the scanner under test.
"""

from __future__ import annotations

import os
import shutil
import signal
import struct
import time
import tracemalloc
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sample_bags import POSE, STRING, T0, add_topics, encoder, pose

from netuav_bag.rosbag2 import Rosbag2McapReader, Rosbag2McapWriter, recover_bag
from netuav_common.errors import BagError, NetuavError

PER_CHUNK = 5  # the test bag closes a chunk every PER_CHUNK messages, so chunk i holds messages 5i..5i+4
N_MESSAGES = 40
MEMORY_ALLOWANCE = 64 * 1024
PROPERTY = settings(max_examples=200, derandomize=True, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

Msg = tuple[str, bytes, int]


def write_bag(bag: Path) -> list[Msg]:
    """A small bag of the project's writer: two topics, a chunk per PER_CHUNK messages; returns what it wrote."""
    enc_s, enc_p = encoder(STRING), encoder(POSE)
    written: list[Msg] = []
    with Rosbag2McapWriter(bag) as w:
        add_topics(w)
        for i in range(N_MESSAGES):
            topic, data = ("/chatter", enc_s({"data": f"msg {i}"})) if i % 2 else ("/uav1/pose", enc_p(pose(i)))
            w.write(topic, data, T0 + i * 1000)
            written.append((topic, data, T0 + i * 1000))
            if (i + 1) % PER_CHUNK == 0:
                w.flush()
    return written


def records(data: bytes) -> list[tuple[int, int, int]]:
    """``(opcode, start, end)`` of each top-level record, walked here from the MCAP layout (magic, opcode, u64)."""
    out, pos = [], 8
    while pos + 9 <= len(data) - 8:
        opcode, length = struct.unpack_from("<BQ", data, pos)
        out.append((opcode, pos, pos + 9 + length))
        pos += 9 + length
    return out


@pytest.fixture(scope="module")
def intact(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Msg]]:
    root = tmp_path_factory.mktemp("intact")
    prefix = os.environ.get("AMENT_PREFIX_PATH")
    from sample_bags import ROS_PREFIX

    if ROS_PREFIX is None:
        pytest.skip("no ROS 2 share dirs installed")
    os.environ["AMENT_PREFIX_PATH"] = ROS_PREFIX
    try:
        written = write_bag(root / "bag")
    finally:
        if prefix is None:
            os.environ.pop("AMENT_PREFIX_PATH", None)
        else:
            os.environ["AMENT_PREFIX_PATH"] = prefix
    return root / "bag", written


def mcap_of(bag: Path) -> Path:
    return bag / "bag_0.mcap"


def copy_bag(src: Path, dst: Path) -> Path:
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    return dst


@contextmanager
def alarm(seconds: int) -> Iterator[None]:
    """A hang becomes a failure: SIGALRM raises in the main thread after ``seconds``."""
    def fire(*_: object) -> None:
        raise TimeoutError(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def read_all(bag: Path) -> list[Msg]:
    return [(t, bytes(d), log) for t, d, log, _ in Rosbag2McapReader(bag).messages()]


def peak_of(fn: Callable[[], object]) -> int:
    tracemalloc.start()
    try:
        try:
            fn()
        except NetuavError:
            pass
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def check_contract(bag: Path, written: list[Msg], intact_peak: int) -> tuple[list[Msg] | None, str | None]:
    """Read and recover ``bag`` under the contract; returns (messages read or None, the one line or None)."""
    line = None
    got: list[Msg] | None = None
    with alarm(10):
        t0 = time.monotonic()
        try:
            got = read_all(bag)
        except NetuavError as exc:
            line = str(exc)
            assert "\n" not in line and str(bag) in line, line
        peak = peak_of(lambda: read_all(bag))
        assert peak <= 2 * intact_peak + MEMORY_ALLOWANCE, (peak, intact_peak)
        if got is not None:  # whatever was read is what was written (a subset, in order)
            assert all(m in written for m in got) and got == sorted(got, key=lambda m: m[2])
        try:
            recovered = recover_bag(bag)
        except NetuavError as exc:
            assert "\n" not in str(exc) and str(bag) in str(exc), str(exc)
        else:
            again = read_all(bag)
            assert again == written[:len(again)] or all(m in written for m in again)
            assert recovered.total_messages == len(again)
        assert time.monotonic() - t0 < 10
    return got, line


def flip(offsets: Callable[[bytes], list[int]]) -> Callable[[Path], None]:
    def damage(bag: Path) -> None:
        data = bytearray(mcap_of(bag).read_bytes())
        for off in offsets(bytes(data)):
            data[off] ^= 0xFF
        mcap_of(bag).write_bytes(bytes(data))
    return damage


def set_u64(where: Callable[[bytes], int], value: int) -> Callable[[Path], None]:
    def damage(bag: Path) -> None:
        data = bytearray(mcap_of(bag).read_bytes())
        struct.pack_into("<Q", data, where(bytes(data)), value)
        mcap_of(bag).write_bytes(bytes(data))
    return damage


def first(opcode: int, data: bytes) -> tuple[int, int, int]:
    return next(r for r in records(data) if r[0] == opcode)


def summary_start(data: bytes) -> int:
    return int(struct.unpack_from("<Q", data, len(data) - 8 - 20)[0])


def write_meta(text: str | bytes) -> Callable[[Path], None]:
    def damage(bag: Path) -> None:
        path = bag / "metadata.yaml"
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text)
    return damage


def edit_meta(change: Callable[[dict], None]) -> Callable[[Path], None]:
    def damage(bag: Path) -> None:
        doc = yaml.safe_load((bag / "metadata.yaml").read_text())
        change(doc["rosbag2_bagfile_information"])
        (bag / "metadata.yaml").write_text(yaml.safe_dump(doc))
    return damage


CHUNK, FOOTER, HEADER, CHANNEL = 0x06, 0x02, 0x01, 0x04
BIG = 1 << 62
BOMB = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
    for p, c in zip("abcdefg", "bcdefgh"))

#: kind -> damage; each is applied to a fresh copy of the intact bag.
CORPUS: dict[str, Callable[[Path], None]] = {
    "truncate_mid_magic": lambda b: os.truncate(mcap_of(b), 5),
    "truncate_after_magic": lambda b: os.truncate(mcap_of(b), 8),
    "truncate_mid_header_record": lambda b: os.truncate(mcap_of(b), 12),
    "truncate_mid_chunk": lambda b: os.truncate(mcap_of(b), first(CHUNK, mcap_of(b).read_bytes())[2] - 10),
    "truncate_in_summary": lambda b: os.truncate(mcap_of(b), summary_start(mcap_of(b).read_bytes()) + 20),
    "truncate_footer": lambda b: os.truncate(mcap_of(b), mcap_of(b).stat().st_size - 12),
    "empty_mcap": lambda b: os.truncate(mcap_of(b), 0),
    "no_magic": flip(lambda d: [0, 1, 2]),
    "flip_header_record": flip(lambda d: [first(HEADER, d)[1] + 1, first(HEADER, d)[1] + 12]),
    "flip_channel_record": flip(lambda d: [first(CHANNEL, d)[1] + 14]),
    "flip_chunk_data": flip(lambda d: [first(CHUNK, d)[2] - 20]),
    "flip_every_chunk_middle": flip(lambda d: [(s + e) // 2 for op, s, e in records(d) if op == CHUNK]),
    "flip_summary": flip(lambda d: [summary_start(d) + 11, summary_start(d) + 40]),
    "flip_footer": flip(lambda d: [len(d) - 8 - 5]),
    "flip_trailing_magic": flip(lambda d: [len(d) - 2]),
    "zero_opcode": lambda b: _poke(b, first(CHUNK, mcap_of(b).read_bytes())[1], 0),
    "chunk_length_huge": set_u64(lambda d: first(CHUNK, d)[1] + 1, BIG),
    "chunk_length_past_end": set_u64(lambda d: first(CHUNK, d)[1] + 1, 1 << 20),  # the file is ~10 KiB
    "chunk_uncompressed_size_huge": set_u64(lambda d: first(CHUNK, d)[1] + 9 + 16, BIG),
    "chunk_uncompressed_size_1gib": set_u64(lambda d: first(CHUNK, d)[1] + 9 + 16, (1 << 30) - 1),
    "chunk_data_length_huge": set_u64(lambda d: first(CHUNK, d)[1] + 9 + 28 + 4 + 4, BIG),
    "summary_record_length_huge": set_u64(lambda d: summary_start(d) + 1, BIG),
    "footer_summary_start_past_end": set_u64(lambda d: len(d) - 8 - 20, BIG),
    "header_record_length_huge": set_u64(lambda d: 9, BIG),
    "zero_filled_chunk": lambda b: _fill(b, first(CHUNK, mcap_of(b).read_bytes())[1:], 0),
    "garbage_after_footer": lambda b: mcap_of(b).write_bytes(mcap_of(b).read_bytes() + b"\x07" * 100),
    "random_body": lambda b: mcap_of(b).write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 8),
    "no_mcap_file": lambda b: mcap_of(b).unlink(),
    "no_metadata": lambda b: (b / "metadata.yaml").unlink(),
    "metadata_not_yaml": write_meta("rosbag2_bagfile_information: {version: [9\n"),
    "metadata_empty": write_meta(""),
    "metadata_binary": write_meta(bytes(range(256))),
    "metadata_top_level_list": write_meta("- 1\n- 2\n"),
    "metadata_count_not_int": edit_meta(lambda m: m.update(message_count="lots")),
    "metadata_topics_not_list": edit_meta(lambda m: m.update(topics_with_message_count={"a": 1})),
    "metadata_topic_without_name": edit_meta(lambda m: m["topics_with_message_count"][0]["topic_metadata"].pop("name")),
    "metadata_path_escapes": edit_meta(lambda m: m.update(relative_file_paths=["../../etc/passwd"])),
    "metadata_alias_bomb": write_meta(BOMB),
    "metadata_oversized": lambda b: os.truncate(b / "metadata.yaml", 17 << 20),
}


def _poke(bag: Path, offset: int, value: int) -> None:
    data = bytearray(mcap_of(bag).read_bytes())
    data[offset] = value
    mcap_of(bag).write_bytes(bytes(data))


def _fill(bag: Path, span: tuple[int, int], value: int) -> None:
    data = bytearray(mcap_of(bag).read_bytes())
    data[span[0]:span[1]] = bytes([value]) * (span[1] - span[0])
    mcap_of(bag).write_bytes(bytes(data))


def test_corpus_is_large_enough() -> None:
    assert len(CORPUS) >= 30


@pytest.mark.parametrize("kind", sorted(CORPUS))
def test_damaged_bag_meets_the_contract(kind: str, intact: tuple[Path, list[Msg]], tmp_path: Path) -> None:
    """Each kind of damage: one line (BagError naming the file) or a read of what was written; bounded memory."""
    src, written = intact
    intact_peak = peak_of(lambda: read_all(src))
    bag = copy_bag(src, tmp_path / "bag")
    CORPUS[kind](bag)
    check_contract(bag, written, intact_peak)


@pytest.mark.parametrize("kind", ["metadata_not_yaml", "metadata_count_not_int", "metadata_path_escapes",
                                  "empty_mcap", "no_magic", "no_mcap_file"])
def test_refusals_name_the_place(kind: str, intact: tuple[Path, list[Msg]], tmp_path: Path) -> None:
    """These are refused outright, and the line says where: a YAML line or key, an offset, the directory."""
    bag = copy_bag(intact[0], tmp_path / "bag")
    CORPUS[kind](bag)
    with pytest.raises(BagError) as err:
        read_all(bag)
    expected = {"metadata_not_yaml": "metadata.yaml: line 2", "metadata_count_not_int": "key message_count",
                "metadata_path_escapes": "key relative_file_paths[0]", "empty_mcap": "offset 0: the file is empty",
                "no_magic": "offset 0: no MCAP magic", "no_mcap_file": "no .mcap file"}[kind]
    assert expected in str(err.value)
    assert err.value.exit_code == 2


def test_damaged_chunk_behind_an_intact_summary_says_how_much_was_read(intact: tuple[Path, list[Msg]],
                                                                       tmp_path: Path) -> None:
    """The indexed read meets a damaged third chunk: BagError, exit 1, 10 messages read, the chunk's offset."""
    bag = copy_bag(intact[0], tmp_path / "bag")
    data = mcap_of(bag).read_bytes()
    third = [r for r in records(data) if r[0] == CHUNK][2]
    flip(lambda d: [third[2] - 20])(bag)
    with pytest.raises(BagError) as err:
        read_all(bag)
    assert err.value.exit_code == 1
    assert "read 10 messages" in str(err.value) and f"offset {third[1]}" in str(err.value)
    report = recover_bag(bag)
    assert report.total_messages == 2 * PER_CHUNK
    assert read_all(bag) == intact[1][:2 * PER_CHUNK]
    assert any(f"offset {third[1]}" in d for d in report.dropped), report.dropped


def kept_after_truncation(data: bytes, at: int) -> int:
    """Messages recovery must keep when the file is cut at ``at``: those of every chunk that ends by then."""
    return PER_CHUNK * sum(1 for op, _s, end in records(data) if op == CHUNK and end <= at)


def test_truncation_at_every_record_boundary(intact: tuple[Path, list[Msg]], tmp_path: Path) -> None:
    """Cut at each record boundary (and one byte either side): recovery keeps every complete chunk before it."""
    src, written = intact
    data = mcap_of(src).read_bytes()
    cuts = sorted({c for _op, s, _e in records(data) for c in (s - 1, s, s + 1) if c >= 8} | {len(data) - 8})
    assert len(records(data)) > 10 + 2 * (N_MESSAGES // PER_CHUNK)
    for at in cuts:
        bag = copy_bag(src, tmp_path / "bag")
        os.truncate(mcap_of(bag), at)
        (bag / "metadata.yaml").unlink()
        with alarm(10):
            report = recover_bag(bag)
        want = kept_after_truncation(data, at)
        assert report.total_messages == want, at
        assert read_all(bag) == written[:want], at
        assert report.dropped, at  # it says what it dropped


@PROPERTY
@given(st.data())
def test_truncation_at_random_offsets(intact: tuple[Path, list[Msg]], tmp_path: Path, data: st.DataObject) -> None:
    src, written = intact
    raw = mcap_of(src).read_bytes()
    at = data.draw(st.integers(8, len(raw) - 1), label="cut")
    bag = tmp_path / "cut"
    bag.mkdir(exist_ok=True)
    (bag / "bag_0.mcap").write_bytes(raw[:at])
    (bag / "metadata.yaml").unlink(missing_ok=True)
    report = recover_bag(bag)
    want = kept_after_truncation(raw, at)
    assert report.total_messages == want
    assert read_all(bag) == written[:want]


@PROPERTY
@given(st.data())
def test_random_byte_flips_meet_the_contract(intact: tuple[Path, list[Msg]], tmp_path: Path,
                                             data: st.DataObject) -> None:
    src, written = intact
    raw = bytearray(mcap_of(src).read_bytes())
    for off in data.draw(st.lists(st.integers(0, len(raw) - 1), min_size=1, max_size=4), label="flips"):
        raw[off] ^= data.draw(st.integers(1, 255))
    bag = tmp_path / "flip"
    if bag.exists():
        shutil.rmtree(bag)
    bag.mkdir()
    (bag / "bag_0.mcap").write_bytes(bytes(raw))
    with alarm(10):
        try:
            got = read_all(bag)
            assert all(m in written for m in got)
        except BagError as exc:
            assert "\n" not in str(exc) and str(bag) in str(exc)
        try:
            report = recover_bag(bag)
            assert all(m in written for m in read_all(bag))
            assert report.total_messages <= len(written)
        except BagError as exc:
            assert "\n" not in str(exc)


payload = st.binary(min_size=0, max_size=200)
message = st.tuples(st.sampled_from(["/chatter", "/uav1/pose"]), payload, st.integers(0, 10**12))


@PROPERTY
@given(msgs=st.lists(message, max_size=60), chunk_size=st.sampled_from([64, 1024, 768 * 1024]))
def test_writer_round_trip(tmp_path_factory: pytest.TempPathFactory, msgs: list[Msg], chunk_size: int) -> None:
    """Any sequence written reads back equal (log-time order, file order for ties); metadata counts what is there."""
    bag = tmp_path_factory.mktemp("rt") / "bag"
    with Rosbag2McapWriter(bag, chunk_size=chunk_size) as w:
        add_topics(w)
        for topic, data, log in msgs:
            w.write(topic, data, T0 + log)
    expected = sorted(((t, d, T0 + log) for t, d, log in msgs), key=lambda m: m[2])
    assert read_all(bag) == expected
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == len(msgs)
    counts = {e["topic_metadata"]["name"]: e["message_count"] for e in info["topics_with_message_count"]}
    assert counts == {t: sum(1 for m in msgs if m[0] == t) for t in ("/chatter", "/uav1/pose")}
    assert {t: i.count for t, i in Rosbag2McapReader(bag).topics().items()} == counts
    shutil.rmtree(bag.parent)


def test_undecodable_payload_in_a_sound_bag_is_one_line(tmp_path: Path) -> None:
    """A bag whose records are sound but one message's bytes are not its type's CDR: a BagError saying how far.

    The control: the same bag with the payload the encoder made decodes whole.
    """
    from sample_bags import ROS_PREFIX

    if ROS_PREFIX is None:
        pytest.skip("no ROS 2 share dirs installed")
    enc = encoder(POSE)
    for name, bad in (("good", None), ("bad", b"\x00\x01\x00\x00\xff")):  # a CDR header, then too few bytes
        bag = tmp_path / name
        with Rosbag2McapWriter(bag) as w:
            add_topics(w)
            for i in range(6):
                w.write("/uav1/pose", bad if (bad is not None and i == 4) else enc(pose(i)), T0 + i * 1000)
        reader = Rosbag2McapReader(bag)
        if bad is None:
            assert len(list(reader.decoded(["/uav1/pose"]))) == 6
            continue
        seen = 0
        with pytest.raises(BagError) as err:
            for _ in reader.decoded(["/uav1/pose"]):
                seen += 1
        assert seen == 4 and err.value.exit_code == 1
        text = str(err.value)
        assert "\n" not in text and str(bag) in text and "decoded 4 messages" in text and "/uav1/pose" in text
