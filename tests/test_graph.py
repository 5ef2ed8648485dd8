"""The whole node graph, started by scripts/run_graph.sh through ros2 run."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
from support.graph_rates import RATE_TOPICS, flow_problems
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
    # The periodic topics flow for most of the 40 s (how much depends on start-up), none stalls
    # (support/graph_rates.py); the relay records every packet in both directions.
    bag_end = max(times[-1] for times in log_times.values())
    assert not flow_problems(log_times, min_span_s=15.0)
    for topic in RATE_TOPICS:
        # ... until the graph stops (the ground station first, the recorder last): no topic died mid-run.
        # The stop sequence after the ground station took 5.06 s once in a fresh-clone suite, so the
        # margin is 10 s, a quarter of the run.
        assert (bag_end - log_times[topic][-1]) * 1e-9 < 10.0, (topic, (bag_end - log_times[topic][-1]) * 1e-9)
    assert counts["/netem/records"] >= counts["/ground/uav1/state"] + counts["/uav1/control"]

    from netuav_sim.bag_evaluation import load_bag_run, summarize
    from netuav_sim.scenario import Scenario

    bag_run = load_bag_run(bag)
    summary = summarize(bag_run, Scenario.from_file(out / "scenario.yaml"))
    # Both UAVs approach (2, -2) from (0, 0), 2.83 m away. The check is each one's median distance over
    # the run's last 10 s (a graph starts 3-5 s late, so those are its in-process 25-35 s). In-process,
    # same scenario, seeds 1-8: 0.005-0.019 m (agile) and 0.001-0.016 m (sluggish) with the online
    # learner; with no compensation 0.88-1.27 m. The bound leaves room for the graph's timing.
    for uav, bound_m in ((1, 0.3), (2, 0.3)):
        truth, target = bag_run.truth[uav], bag_run.reference[uav][-1, 1:]
        last_10_s = truth[truth[:, 0] >= truth[-1, 0] - 10.0]
        assert len(last_10_s) >= 10, (uav, len(last_10_s))  # enough for a median
        median_m = float(np.median(np.linalg.norm(last_10_s[:, 1:3] - target, axis=1)))
        assert median_m < bound_m, (uav, median_m, summary["uavs"])
    # Realized delays against the configured N(mean, variance 0.2), truncated at 0. (How late the relay
    # releases is the bench's: graph.release_lateness_ms.n2, relay.added_latency_ms.)
    from scipy.stats import truncnorm

    for direction, mean in (("uplink", 0.7), ("downlink", 2.5)):
        d = summary["delays"][direction]
        std = np.sqrt(0.2)
        dist = truncnorm((0 - mean) / std, np.inf, loc=mean, scale=std)
        assert abs(d["realized_mean_s"] - dist.mean()) < 5 * dist.std() / np.sqrt(d["packets"]) + 0.01, d
        assert abs(d["realized_std_s"] - dist.std()) < 0.08, d
    # The delay as the estimator saw it: keep-newest uses the youngest observation that has arrived.
    down = summary["delays"]["downlink"]
    assert 1.0 < down["observation_age_mean_s"] < down["realized_mean_s"], down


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


def test_online_ground_station_learns_during_the_run(recorded_graph_run):
    """step.yaml runs the online LS-SVR: it learns pair by pair, not only at episode ends (every 20 s)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = recorded_graph_run.out / "bag" / "bag_0.mcap"
    rows = []
    with open(bag, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _schema, _channel, _message, msg in reader.iter_decoded_messages(topics=["/ground/diagnostics"]):
            update = msg.learner_last_update.sec + msg.learner_last_update.nanosec * 1e-9
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            rows.append((stamp, update, msg.learner_samples, msg.compensation_mode))
    assert rows and {mode for *_, mode in rows} == {"online"}
    learning = [(stamp, update, samples) for stamp, update, samples, _ in rows if samples > 0]
    assert len(learning) > 50, f"the learner held samples in only {len(learning)} of {len(rows)} steps"
    # Once learning, every step's latest update is at most a second old, and
    # the sample count grows within the first episode (before 20 s of steps).
    ages = [stamp - update for stamp, update, _ in learning]
    assert max(ages) <= 1.0, max(ages)
    first_episode = [samples for stamp, _, samples in learning if stamp - rows[0][0] < 18.0]
    assert len(set(first_episode)) > 10, first_episode[:20]


def test_the_bag_carries_its_experiment(recorded_graph_run):
    """The run's bag names its scenario, seed, clock and code: read with the mcap library alone, then rebuilt."""
    import yaml
    from mcap.reader import make_reader

    from netuav_sim.code_digest import graph_digest
    from netuav_sim.experiment import experiment_of_bag
    from netuav_sim.simulator import Simulator

    bag = recorded_graph_run.out / "bag"
    with open(bag / "bag_0.mcap", "rb") as handle:
        records = {r.name: dict(r.metadata) for r in make_reader(handle).iter_metadata()}
    doc = yaml.safe_load(records["netuav.experiment"]["yaml"])
    step = yaml.safe_load(STEP.read_text())
    assert (doc["clock"], doc["duration"], doc["scenario_file"]) == ("realtime", 40.0, str(STEP.resolve()))
    assert doc["seed"] == step["/**"]["ros__parameters"]["seed"]
    assert doc["source_digest"] == graph_digest()
    custom = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    assert custom["netuav.experiment"] == records["netuav.experiment"]["yaml"]
    experiment = experiment_of_bag(bag)
    assert experiment.scenario.ground["compensation"] == "online"  # the run's --mode
    assert experiment.scenario.shared["n_uav"] == 2
    Simulator(experiment.scenario)  # the in-process simulator takes it as it is


def test_rerun_compares_the_bag_with_the_in_process_run(recorded_graph_run, ros_domain):
    """scripts/rerun.sh flies the bag's experiment in-process and prints one row per UAV (what it measures on a
    realtime run depends on the machine: the test checks the report, not the size of the difference)."""
    proc = subprocess.run([str(REPO / "scripts" / "rerun.sh"), str(recorded_graph_run.out / "bag")],
                          env=ros_env(ros_domain), capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    assert "clock realtime" in lines[0] and "compensation online" in lines[0]
    rows = [line.split() for line in lines if line[:1].isdigit()]
    assert [row[0] for row in rows] == ["1", "2"]
    for row in rows:
        ticks, max_m, rms_m = int(row[1]), float(row[2]), float(row[3])
        assert ticks > 100 and 0.0 <= rms_m <= max_m  # the run's 40 s, minus start-up, at 10 Hz
