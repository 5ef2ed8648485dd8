"""The recorder node in its own process, its bag checked with mcap's own reader."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from support.processes import REPO, ros2_run_command, ros_env, wait_until

PUBLISHER = Path(__file__).parent / "support" / "publisher.py"
COUNT = 50
RATE = 50.0


def _publisher(topic: str, type_name: str, fields: dict, count: int = COUNT, rate: float = RATE) -> list[str]:
    return [sys.executable, str(PUBLISHER), topic, type_name, json.dumps(fields), str(rate), str(count),
            "--wait-subscriber=30"]


def _start_recorder(processes, ros_domain, bag: Path, log: Path, *params: str):
    args = ["--ros-args", "-p", f"output:={bag}", *[x for p in params for x in ("-p", p)]]
    proc = processes.start(ros2_run_command("netuav_bag", "recorder", args), env=ros_env(ros_domain), log=log)
    assert wait_until(lambda: "recorder ready" in log.read_text() or proc.poll() is not None, 30.0), \
        "recorder did not start"
    assert proc.poll() is None, log.read_text()
    return proc


def _read_independently(mcap_path: Path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(mcap_path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        decoded = [(ch.topic, schema, ch, msg, ros) for schema, ch, msg, ros in reader.iter_decoded_messages()]
    return header, summary, decoded


def _wait_exit(proc, timeout: float) -> int | None:
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        return None


def test_records_netuav_topics_only(tmp_path, ros_domain, processes):
    bag = tmp_path / "bag"
    log = tmp_path / "recorder.log"
    rec = _start_recorder(processes, ros_domain, bag, log)
    env = ros_env(ros_domain)
    pubs = [
        processes.start(_publisher("/uav1/state", "netuav_msgs/msg/UavState",
                                   {"uav_id": 1, "seq": "$seq", "position.x": 1.25, "applied_input": [0.5, -0.25],
                                    "failsafe": True}),
                        env=env, log=tmp_path / "pub_state.log"),
        processes.start(_publisher("/netem/records", "netuav_msgs/msg/DelayRecord",
                                   {"topic": "/ground/uav1/control", "uav_id": 2, "seq": "$seq",
                                    "sampled_delay": 0.7, "reason": "loss", "dropped": True}),
                        env=env, log=tmp_path / "pub_records.log"),
    ]
    # Not a netuav topic: never subscribed, so it must not wait for a subscriber.
    other = processes.start([sys.executable, str(PUBLISHER), "/other/chatter", "std_msgs/msg/String",
                             json.dumps({"data": "hello"}), "50", "0"], env=env)
    for p, name in zip(pubs, ("pub_state.log", "pub_records.log")):
        assert _wait_exit(p, 60.0) == 0, (tmp_path / name).read_text() + "\n--- recorder:\n" + log.read_text()
    time.sleep(0.3)
    assert rec.poll() is None
    assert processes.stop(rec, signal.SIGINT, timeout=20.0) == 0, log.read_text()
    processes.stop(other)
    text = log.read_text()
    assert "recording /uav1/state" in text and "recording /netem/records" in text
    assert "/other/chatter" not in text
    assert "/uav1/state: 50 messages" in text and str(bag.resolve()) in text

    files = sorted(p.name for p in bag.iterdir())
    mcaps = [f for f in files if f.endswith(".mcap")]
    assert "metadata.yaml" in files and len(mcaps) == 1, files
    header, summary, decoded = _read_independently(bag / mcaps[0])
    assert header.profile == "ros2"
    assert summary is not None and summary.statistics is not None
    schemas = {s.name: s for s in summary.schemas.values()}
    # The recorder's own /diagnostics is recorded too (the default prefixes include it).
    assert set(schemas) == {"netuav_msgs/msg/UavState", "netuav_msgs/msg/DelayRecord",
                            "diagnostic_msgs/msg/DiagnosticArray"}
    assert all(s.encoding == "ros2msg" for s in schemas.values())
    channels = {c.topic: c for c in summary.channels.values()}
    assert set(channels) == {"/uav1/state", "/netem/records", "/diagnostics"}
    for ch in channels.values():
        assert ch.message_encoding == "cdr"
        qos = yaml.safe_load(ch.metadata["offered_qos_profiles"])
        assert isinstance(qos, list) and qos[0]["reliability"] == "reliable"
        assert ch.metadata["topic_type_hash"].startswith("RIHS01_")

    states = [ros for topic, _s, _c, _m, ros in decoded if topic == "/uav1/state"]
    records = [ros for topic, _s, _c, _m, ros in decoded if topic == "/netem/records"]
    assert len(states) == COUNT and len(records) == COUNT
    assert [m.seq for m in states] == list(range(COUNT))
    assert [m.seq for m in records] == list(range(COUNT))
    assert all(m.uav_id == 1 and m.position.x == 1.25 and m.failsafe for m in states)
    assert list(states[0].applied_input) == [0.5, -0.25]
    assert all(m.topic == "/ground/uav1/control" and m.reason == "loss" and m.dropped for m in records)
    for _t, _s, _c, msg, _r in decoded:
        assert 0 < msg.publish_time <= msg.log_time + 10**9  # source timestamp, same machine clock

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    diagnostics = [ros for topic, _s, _c, _m, ros in decoded if topic == "/diagnostics"]
    assert meta["message_count"] == 2 * COUNT + len(diagnostics)
    assert sum(t["message_count"] for t in meta["topics_with_message_count"]) == meta["message_count"]
    # Once per second: what it had written and flushed so far, never more than the bag holds.
    statuses = [st for array in diagnostics for st in array.status]
    assert len(statuses) >= 1 and all(st.name == "recorder" and st.hardware_id == "recorder" for st in statuses)
    written = [int({kv.key: kv.value for kv in st.values}["messages_written"]) for st in statuses]
    assert written == sorted(written) and written[-1] <= meta["message_count"]
    last = {kv.key: kv.value for kv in statuses[-1].values}
    assert int(last["dropped"]) == 0 and int(last["bytes"]) > 0 and int(last["topics"]) >= 2


def test_explicit_topic_list(tmp_path, ros_domain, processes):
    bag = tmp_path / "bag"
    log = tmp_path / "recorder.log"
    rec = _start_recorder(processes, ros_domain, bag, log, "topics:=['/other/chatter']")
    env = ros_env(ros_domain)
    pub = processes.start(_publisher("/other/chatter", "std_msgs/msg/String", {"data": "hi"}, count=10),
                          env=env, log=tmp_path / "pub.log")
    state = processes.start([sys.executable, str(PUBLISHER), "/uav1/state", "netuav_msgs/msg/UavState",
                             "{}", "50", "0"], env=env)
    assert _wait_exit(pub, 60.0) == 0
    assert processes.stop(rec, signal.SIGINT, timeout=20.0) == 0
    processes.stop(state)
    from netuav_bag.rosbag2 import Rosbag2McapReader

    topics = Rosbag2McapReader(bag).topics()
    assert set(topics) == {"/other/chatter"} and topics["/other/chatter"].count == 10


@pytest.mark.parametrize("params,expect", [
    (["bogus:=1"], "unknown parameter"),
    ([], "not empty"),
    (["write_queue_messages:=0"], "write_queue_messages"),
    (["write_queue_bytes:=10"], "write_queue_bytes"),
    (["drain_timeout:=61.0"], "drain_timeout"),
])
def test_bad_parameters_exit_2(tmp_path, ros_domain, params, expect):
    bag = tmp_path / "bag"
    bag.mkdir()
    if not params:
        (bag / "x").write_text("x")
    args = ["--ros-args", "-p", f"output:={bag}", *[x for p in params for x in ("-p", p)]]
    res = subprocess.run(ros2_run_command("netuav_bag", "recorder", args), env=ros_env(ros_domain),
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert expect in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_sigkill_then_recover(tmp_path, ros_domain, processes):
    from mcap.reader import make_reader

    bag = tmp_path / "bag"
    log = tmp_path / "recorder.log"
    n = 100
    rec = _start_recorder(processes, ros_domain, bag, log, "chunk_size:=4096", "flush_period:=0.0")
    pub = processes.start(_publisher("/uav1/state", "netuav_msgs/msg/UavState", {"uav_id": 1, "seq": "$seq"},
                                     count=n, rate=100.0),
                          env=ros_env(ros_domain), log=tmp_path / "pub.log")
    assert _wait_exit(pub, 60.0) == 0, (tmp_path / "pub.log").read_text()
    time.sleep(2.0)  # delivered (acknowledged); let the recorder write them out
    processes.stop(rec, signal.SIGKILL)
    mcap_path = next(bag.glob("*.mcap"))
    assert not (bag / "metadata.yaml").exists()
    # Messages in complete chunks: one UavState record is ~200 B, so at most
    # the last ~4 KiB chunk (about 20 messages) is lost.
    res = subprocess.run([str(REPO / "scripts" / "recover_bag.sh"), str(bag)], env=ros_env(ros_domain),
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "/uav1/state" in res.stdout
    with open(mcap_path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        total = summary.statistics.message_count
        messages = [(channel.topic, m.sequence) for _s, channel, m in reader.iter_messages()]
    # The states, in order; the recorder's own /diagnostics (1 Hz) is in the bag beside them.
    seqs = [seq for topic, seq in messages if topic == "/uav1/state"]
    recovered = len(seqs)
    assert n - 30 <= recovered <= n
    assert seqs == list(range(recovered))
    assert {topic for topic, _seq in messages} <= {"/uav1/state", "/diagnostics"}
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == total == len(messages)
