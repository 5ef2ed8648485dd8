"""Crash-safe bags: SIGKILL the recorder of a running graph, recover, count.

The graph (delay relay, two vehicles, ground station, recorder) is started
here through ``ros2 run`` (or the project's stand-in), every node in its own
process group.  The recorder runs with a small ``chunk_size`` and
``flush_period`` and is killed with SIGKILL at a seeded random moment
(``NETUAV_CRASH_SEED``, default 7, picks the delay in a window), while the
rest of the graph keeps running.  Then:

* before recovery the truncated file is read with a sequential stream reader
  (``mcap.stream_reader.StreamReader``) up to its first damaged record;
* ``scripts/recover_bag.sh BAG`` must rebuild the index, summary and
  metadata.yaml;
* the recovered bag is read three ways -- mcap's indexed reader with the
  mcap_ros2 decoder (independent of our code), its Statistics record, and
  metadata.yaml -- and the per-topic counts must agree; the recovered count
  is at least what the stream reader got before recovery, and at most the
  last ``flush_period`` plus one chunk of time is lost;
* every DelayRecord of a released packet, inside the window in which both
  ``/netem/records`` and the packet's output topic were recorded (minus a
  tail allowance), has its output message in the bag (publish time just
  before the record's ``actual_release``), and the counts match.
"""

from __future__ import annotations

import bisect
import os
import random
import signal
import subprocess
import time
from pathlib import Path

import yaml
from support.processes import REPO, ros2_run_command, ros_env, wait_until

STEP = REPO / "netuav_sim" / "config" / "step.yaml"
RECOVER = REPO / "scripts" / "recover_bag.sh"
SEED = int(os.environ.get("NETUAV_CRASH_SEED", "7"))
KILL_WINDOW_S = (6.0, 14.0)  # after the graph is flowing
CHUNK_SIZE = 8192
FLUSH_PERIOD = 0.2
OUTPUT_TOPICS = ("/uav1/control", "/uav2/control", "/ground/uav1/state", "/ground/uav2/state")
TAIL_S = 1.0  # ignore this much at either end of the common recorded window
MATCH_S = 0.05  # record stamped at most this long after its packet's publish


def start_graph(processes, env: dict[str, str], logs: Path, n_uav: int = 2, mode: str = "linear",
                config: Path = STEP) -> dict[str, object]:
    """Relay, vehicles and ground station, as scripts/run_graph.sh starts them."""
    common = ["--ros-args", "--params-file", str(config), "-p", f"n_uav:={n_uav}"]
    procs: dict[str, object] = {}
    procs["delay_relay"] = processes.start(ros2_run_command("netuav_netem", "delay_relay", common), env=env,
                                           log=logs / "delay_relay.log")
    for i in range(1, n_uav + 1):
        procs[f"vehicle_uav{i}"] = processes.start(
            ros2_run_command("netuav_vehicle", "vehicle", [*common, "-r", f"__ns:=/uav{i}", "-p", f"uav_id:={i}"]),
            env=env, log=logs / f"vehicle_uav{i}.log")
    procs["ground_station"] = processes.start(
        ros2_run_command("netuav_ground", "ground_station", [*common, "-p", f"ground_station:compensation:={mode}"]),
        env=env, log=logs / "ground_station.log")
    return procs


def stream_read_count(path: Path) -> tuple[int, str]:
    """Messages a sequential reader gets from a (possibly truncated) MCAP file, and why it stopped."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    n = 0
    stop = "end of file"
    with open(path, "rb") as fh:
        try:
            for record in StreamReader(fh, validate_crcs=True).records:
                if isinstance(record, Message):
                    n += 1
        except Exception as exc:  # noqa: BLE001 - truncation shows as any of several errors
            stop = f"{type(exc).__name__}: {exc}"
    return n, stop


def independent_read(path: Path):
    """Per-topic counts, statistics counts and decoded messages, via mcap + mcap_ros2 only."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts: dict[str, int] = {}
    messages: dict[str, list] = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None and summary.chunk_indexes
        stats = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
        for _schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            messages.setdefault(channel.topic, []).append((message, decoded))
    return counts, stats, summary.statistics.message_count, messages


def test_sigkill_mid_run_recover_and_count(tmp_path, ros_domain, processes):
    rng = random.Random(SEED)
    kill_after = rng.uniform(*KILL_WINDOW_S)
    env = ros_env(ros_domain)
    logs = tmp_path / "logs"
    logs.mkdir()
    bag = tmp_path / "bag"
    rec_log = logs / "recorder.log"
    rec = processes.start(ros2_run_command("netuav_bag", "recorder", [
        "--ros-args", "-p", f"output:={bag}", "-p", f"chunk_size:={CHUNK_SIZE}",
        "-p", f"flush_period:={FLUSH_PERIOD}"]), env=env, log=rec_log)
    assert wait_until(lambda: "recorder ready" in rec_log.read_text() or rec.poll() is not None, 60.0)
    assert rec.poll() is None, rec_log.read_text()
    graph = start_graph(processes, env, logs)
    flowing = wait_until(lambda: all(f"recording {t} " in rec_log.read_text()
                                     for t in (*OUTPUT_TOPICS, "/netem/records")), 90.0, interval=0.2)
    assert flowing, rec_log.read_text()[-3000:]
    time.sleep(kill_after)
    for name, proc in graph.items():
        assert proc.poll() is None, f"{name} died: {(logs / f'{name}.log').read_text()[-2000:]}"
    os.kill(rec.pid, signal.SIGKILL)  # the recorder only: the graph keeps running
    killed_ns = time.time_ns()
    rec.wait(10)
    assert rec.returncode == -signal.SIGKILL
    for proc in graph.values():
        processes.stop(proc)

    mcaps = list(bag.glob("*.mcap"))
    assert len(mcaps) == 1, list(bag.iterdir())
    mcap_path = mcaps[0]
    assert not (bag / "metadata.yaml").exists(), "a killed recorder cannot have finished the bag"
    before, why = stream_read_count(mcap_path)
    size_before = mcap_path.stat().st_size
    assert before > 0, f"nothing readable before recovery ({why}, {size_before} bytes)"

    res = subprocess.run([str(RECOVER), str(bag)], env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    counts, stats, total, messages = independent_read(mcap_path)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    meta_counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    print(f"seed {SEED}: killed {kill_after:.2f} s after the graph was flowing; "
          f"stream reader before recovery: {before} messages ({why}); recovered {total}; "
          + " ".join(line for line in res.stdout.splitlines() if "recovered" in line))
    assert {t: n for t, n in meta_counts.items() if n} == counts
    assert {t: n for t, n in stats.items() if n} == counts
    assert meta["message_count"] == total == sum(counts.values())
    assert total >= before
    from netuav_bag.rosbag2 import Rosbag2McapReader

    ours = {t: i.count for t, i in Rosbag2McapReader(bag).topics().items() if i.count}
    assert ours == counts
    # Little is lost: at most the open chunk, which is ended every flush_period.
    last_log_ns = max(m.log_time for msgs in messages.values() for m, _ in msgs)
    assert killed_ns - last_log_ns < 2.0e9, (killed_ns - last_log_ns) / 1e9
    # Sequence numbers per channel are contiguous from 0: nothing lost in the middle.
    for topic, msgs in messages.items():
        seqs = sorted(m.sequence for m, _ in msgs)
        assert seqs == list(range(len(seqs))), topic

    # Relay records against the output topics.
    records = [d for _m, d in messages["/netem/records"]]
    rec_times = [m.log_time for m, _ in messages["/netem/records"]]
    checked = 0
    for topic in OUTPUT_TOPICS:
        outs = sorted(m.publish_time for m, _ in messages.get(topic, []))
        assert outs, f"no {topic} in the bag"
        released = sorted(d.actual_release.sec * 10**9 + d.actual_release.nanosec
                          for d in records if d.output_topic == topic and not d.dropped)
        lo = max(outs[0], released[0], rec_times[0]) + TAIL_S * 1e9
        hi = min(outs[-1], released[-1], rec_times[-1]) - TAIL_S * 1e9
        assert hi - lo > 2e9, f"{topic}: common window too short"
        in_window = [a for a in released if lo <= a <= hi]
        for a in in_window:
            j = bisect.bisect_right(outs, a)
            assert j > 0 and a - outs[j - 1] < MATCH_S * 1e9, \
                f"{topic}: released packet at {a} has no output message in the bag"
        outs_in_window = [p for p in outs if lo <= p <= hi]
        assert abs(len(outs_in_window) - len(in_window)) <= 2, (topic, len(outs_in_window), len(in_window))
        checked += len(in_window)
    assert checked > 40, checked
