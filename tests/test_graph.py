"""The whole node graph, started by scripts/run_graph.sh through ros2 run."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
from support.processes import REPO, ros_env, wait_until

RUN_GRAPH = REPO / "scripts" / "run_graph.sh"
STEP = REPO / "netuav_sim" / "config" / "step.yaml"


def _independent_counts(mcap_path: Path) -> tuple[dict[str, int], dict[str, str], list, dict[str, list[int]]]:
    """Read the bag with mcap + mcap_ros2 only (not our reader): counts, schemas, truth, log times."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts: dict[str, int] = {}
    schemas: dict[str, str] = {}
    truth = []
    log_times: dict[str, list[int]] = {}
    with open(mcap_path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, "bag has no summary / chunk index"
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert {"offered_qos_profiles", "topic_type_hash"} <= set(channel.metadata)
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding == "ros2msg"
            schemas[channel.topic] = schema.name
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            log_times.setdefault(channel.topic, []).append(message.log_time)
            if channel.topic == "/uav1/ground_truth" or channel.topic == "/uav2/ground_truth":
                truth.append((decoded.uav_id, message.log_time, decoded.position.x, decoded.position.y))
    return counts, schemas, truth, log_times


def test_default_scenario_runs_records_and_approaches_reference(recorded_graph_run):
    run = recorded_graph_run
    assert run.returncode == 0, run.stderr[-2000:]
    out = run.out
    assert f"bag: {out / 'bag'}" in run.stdout
    bag = out / "bag"
    assert (bag / "metadata.yaml").is_file()
    counts, schemas, truth, log_times = _independent_counts(bag / "bag_0.mcap")
    expected = {"/uav1/state": "netuav_msgs/msg/UavState", "/ground/uav1/state": "netuav_msgs/msg/UavState",
                "/ground/uav2/control": "netuav_msgs/msg/ControlSequence",
                "/uav2/control": "netuav_msgs/msg/ControlSequence",
                "/netem/records": "netuav_msgs/msg/DelayRecord",
                "/ground/diagnostics": "netuav_msgs/msg/GroundDiagnostics",
                "/uav1/pose": "geometry_msgs/msg/PoseStamped",
                "/ground/uav1/estimated_path": "nav_msgs/msg/Path"}
    for topic, type_name in expected.items():
        assert schemas.get(topic) == type_name, topic
    # 10 Hz on every per-UAV topic for most of the 30 s (how much depends on
    # start-up); the relay records every packet in both directions.
    bag_end = max(times[-1] for times in log_times.values())
    for topic in ("/uav1/state", "/uav2/state", "/ground/uav1/control"):
        span_s = (log_times[topic][-1] - log_times[topic][0]) * 1e-9
        assert span_s >= 15.0 and abs((counts[topic] - 1) / span_s - 10.0) < 0.5, (topic, counts[topic], span_s)
        # ... until the graph stops (the ground station first, the recorder last).
        assert (bag_end - log_times[topic][-1]) * 1e-9 < 5.0, (topic, (bag_end - log_times[topic][-1]) * 1e-9)
    assert counts["/netem/records"] >= counts["/ground/uav1/state"] + counts["/uav1/control"]

    from netuav_sim.bag_evaluation import load_bag_run, summarize
    from netuav_sim.scenario import Scenario

    summary = summarize(load_bag_run(bag), Scenario.from_file(out / "scenario.yaml"))
    # Both UAVs approach (2, -2) from (0, 0), 2.83 m away.
    for uav in (1, 2):
        assert summary["uavs"][uav]["final_distance_m"] < 0.5, summary["uavs"]
    # Realized delays against the configured N(mean, variance 0.2), truncated at 0.
    from scipy.stats import truncnorm

    for direction, mean in (("uplink", 0.7), ("downlink", 2.5)):
        d = summary["delays"][direction]
        std = np.sqrt(0.2)
        dist = truncnorm((0 - mean) / std, np.inf, loc=mean, scale=std)
        assert abs(d["realized_mean_s"] - dist.mean()) < 5 * dist.std() / np.sqrt(d["packets"]) + 0.01, d
        assert abs(d["realized_std_s"] - dist.std()) < 0.08, d
        assert d["release_error_ms_p50"] < 5.0, d


def test_sigint_mid_run_leaves_valid_bag_and_no_processes(tmp_path, ros_domain):
    out = tmp_path / "run"
    proc = subprocess.Popen([str(RUN_GRAPH), "--config", str(STEP), "--duration", "60", "--out", str(out)],
                            env=ros_env(ros_domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        recorder_log = out / "logs" / "recorder.log"
        # Mid-run: every node started and the recorder has the vehicles' topics.
        assert wait_until(lambda: (out / "logs" / "ground_station.log").exists() and recorder_log.exists()
                          and "recording /uav1/ground_truth" in recorder_log.read_text(), 60.0)
        time.sleep(4)
        os.killpg(proc.pid, signal.SIGINT)
        output, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, output[-2000:]
    assert f"bag: {out / 'bag'}" in output
    counts, _schemas, truth, _log_times = _independent_counts(out / "bag" / "bag_0.mcap")
    assert counts.get("/uav1/ground_truth", 0) > 20
    # Nothing of the graph survives: no process still has the run's directory on its command line.
    survivors = []
    for pid_dir in Path("/proc").iterdir():
        if pid_dir.name.isdigit():
            try:
                cmdline = (pid_dir / "cmdline").read_bytes().decode(errors="replace")
            except OSError:
                continue
            if str(out) in cmdline:
                survivors.append(cmdline)
    assert not survivors, survivors
