"""The graph in lockstep on simulated time: the same experiment as the in-process simulator, and a stuck node named.

The oracle of the equivalence is the other engine: :class:`netuav_sim.simulator.Simulator` on the
bag's experiment. The bag is read with mcap and mcap_ros2 only (not the project's reader), and
each series is compared tick by tick: every UAV's true position, the input it applied, and every
link's sampled delays in send order.
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from collections import defaultdict
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from support.netns import ADDR_A, ADDR_B, host_env, run_in
from support.processes import REPO, ros_env, wait_until

RUN_GRAPH = REPO / "scripts" / "run_graph.sh"
CONFIGS = {"gaussian": REPO / "netuav_sim" / "config" / "step.yaml",
           "ns3": REPO / "netuav_sim" / "config" / "ns3_step.yaml"}
DURATION_S = 5.0  # the downlink's 2.5 s mean delay: online learns from about 2.5 s on
TOLERANCE_M = 1e-9


def _bag_series(mcap_path: Path) -> tuple[dict[int, dict[int, tuple]], dict[tuple[int, int], list[tuple]]]:
    """Per UAV, tick -> (x, y, ux, uy) of its ground truth; per (direction, UAV), (seq, delay) of held packets."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    truth: dict[int, dict[int, tuple]] = defaultdict(dict)
    delays: dict[tuple[int, int], list[tuple]] = defaultdict(list)
    with open(mcap_path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, msg in reader.iter_decoded_messages(
                topics=["/uav1/ground_truth", "/uav2/ground_truth", "/netem/records"]):
            if channel.topic == "/netem/records":
                if not msg.dropped or msg.reason == "shutdown":  # the packets the relay held
                    delays[(msg.direction, msg.uav_id)].append((msg.seq, msg.sampled_delay))
                continue
            ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            assert ns % 100_000_000 == 0, f"a lockstep stamp off the 0.1 s tick grid: {ns} ns"
            truth[msg.uav_id][ns // 100_000_000] = (msg.position.x, msg.position.y, *msg.applied_input)
    return truth, delays


def _lockstep_run(tmp_path: Path, domain: int, link: str, mode: str, *extra: str) -> Path:
    out = tmp_path / "run"
    run = subprocess.run([str(RUN_GRAPH), "--lockstep", "--config", str(CONFIGS[link]), "--duration",
                          str(DURATION_S), "--mode", mode, "--out", str(out), *extra], env=ros_env(domain),
                         capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr[-3000:]
    return out


def _assert_is_the_in_process_run(out: Path, mode: str) -> None:
    """The bag of the lockstep run in ``out`` is the in-process simulator's run of its experiment."""
    truth, delays = _bag_series(out / "bag" / "bag_0.mcap")

    from netuav_sim.experiment import experiment_of_bag
    from netuav_sim.simulator import Simulator

    experiment = experiment_of_bag(out / "bag")
    assert experiment.clock == "lockstep" and experiment.scenario.ground["compensation"] == mode
    result = Simulator(experiment.scenario).run_episode(DURATION_S)
    ticks = len(result.times)
    assert ticks == 50
    for q in range(2):
        rows = truth[q + 1]
        assert sorted(rows) == list(range(ticks)), f"uav{q + 1}: the bag lacks ticks"
        series = np.array([rows[k] for k in range(ticks)])
        np.testing.assert_allclose(series[:, :2], result.positions[:, q, :2], rtol=0, atol=TOLERANCE_M)
        # A state reports the input applied at the tick before it.
        np.testing.assert_allclose(series[1:, 2:], result.applied_inputs[:-1, q], rtol=0, atol=TOLERANCE_M)
        for direction, sim_delays in ((0, result.uplink_delays), (1, result.downlink_delays)):
            bag_delays = [d for _seq, d in sorted(delays[(direction, q + 1)])]
            assert len(bag_delays) == len(sim_delays[q]) > 0
            np.testing.assert_allclose(bag_delays, sim_delays[q], rtol=0, atol=1e-12)
    assert result.positions[-1, 0, 0] > 0.1, "the UAVs did not move: the comparison compared nothing"
    if mode == "online":
        assert result.learner_samples[-1] > 0
    # rerun says the same (scripts/rerun.sh prints it; its own test is netuav_sim's).
    from netuav_sim.rerun import format_report, rerun

    report = rerun(out / "bag")
    assert report.clock == "lockstep" and report.same_code and report.max_m <= TOLERANCE_M, format_report(report)
    assert all(link.max_s == 0.0 and link.packets_bag == link.packets_sim for link in report.links)


@pytest.mark.parametrize("link", ["gaussian", "ns3"])
@pytest.mark.parametrize("mode", ["linear", "online"])
def test_a_lockstep_run_is_the_in_process_run(tmp_path: Path, ros_domain: int, link: str, mode: str) -> None:
    out = _lockstep_run(tmp_path, ros_domain, link, mode, *(("--fleet",) if mode == "online" else ()))
    _assert_is_the_in_process_run(out, mode)


@pytest.mark.needs_root
@pytest.mark.needs_netns
def test_a_lockstep_graph_split_across_two_hosts_is_the_same_run(tmp_path: Path, ros_domain: int, processes,
                                                               two_hosts) -> None:
    """The vehicles on host B, the rest on host A (network namespaces, ROS_STATIC_PEERS): the barrier runs over DDS."""
    from netuav_sim.experiment import write_experiment
    from netuav_sim.graph import graph_description
    from netuav_sim.launcher import node_command

    out = tmp_path / "run"
    experiment = write_experiment(CONFIGS["gaussian"], out, None, "linear", DURATION_S, clock="lockstep")
    nodes = graph_description(CONFIGS["gaussian"], out, mode="linear", experiment=experiment, lockstep=True,
                              duration=DURATION_S)
    envs = {two_hosts.a: ros_env(ros_domain, **host_env(ADDR_B)), two_hosts.b: ros_env(ros_domain, **host_env(ADDR_A))}
    clock = None
    for node in nodes:
        host = two_hosts.b if node.executable == "vehicle" else two_hosts.a
        log = tmp_path / f"{node.name}.log"
        proc = processes.start(run_in(host, node_command(node)), env=envs[host], log=log)
        if node.ready_log:
            ready = partial(_logged, log, node.ready_log)
            assert wait_until(ready, 120.0), log.read_text()
        if node.executable == "lockstep_clock":
            clock = proc
    assert clock is not None and clock.wait(300) == 0, (tmp_path / "lockstep_clock.log").read_text()[-2000:]
    assert all(code == 0 for code in processes.stop_all()), "a node did not stop cleanly"
    _assert_is_the_in_process_run(out, "linear")


def _child(launcher: subprocess.Popen[str], word: str) -> int:
    """The PID of the launcher's child whose command line has ``word`` (the launcher's own children only)."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (OSError, IndexError, ValueError):
            continue
        if ppid == launcher.pid and word in cmdline:
            return int(entry.name)
    raise AssertionError(f"no child of the launcher runs {word}")


def _logged(log: Path, line: str) -> bool:
    return log.exists() and line in log.read_text(errors="replace")


def _started(out: Path) -> bool:
    log = out / "logs" / "lockstep_clock.log"
    return log.exists() and "participants:" in log.read_text()


@pytest.mark.parametrize("how", ["killed", "hung"])
def test_a_node_that_stops_answering_ends_the_run_naming_it(tmp_path: Path, ros_domain: int, how: str) -> None:
    """SIGKILL (the launcher sees the exit) or SIGSTOP (the clock's timeout) mid-run: an error naming it within 10 s."""
    out = tmp_path / "run"
    launcher = subprocess.Popen([str(RUN_GRAPH), "--lockstep", "--duration", "600", "--out", str(out)],
                                env=ros_env(ros_domain), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
    lines: list[tuple[float, str]] = []
    reader = threading.Thread(target=lambda: lines.extend((time.monotonic(), line) for line in launcher.stderr),
                              daemon=True)
    reader.start()
    victim = None
    try:
        assert wait_until(lambda: _started(out), 120.0), "the lockstep run did not start"
        time.sleep(1.0)  # mid-run
        victim = _child(launcher, "ground_station" if how == "killed" else "uav2")
        os.killpg(victim, signal.SIGKILL if how == "killed" else signal.SIGSTOP)
        hit = time.monotonic()
        expected = "ground_station exited early" if how == "killed" else "no acknowledgement from /uav2/vehicle"
        seen = wait_until(lambda: any(expected in line for _t, line in lines), 30.0)
        assert seen, "".join(text for _t, text in lines)
        named_at = next(t for t, line in lines if expected in line)
    finally:
        if victim is not None and how == "hung":
            os.killpg(victim, signal.SIGCONT)  # so that it can stop
        launcher.wait(60)
        reader.join(5)
    assert named_at - hit < 10.0, named_at - hit
    assert launcher.returncode == 1, "".join(text for _t, text in lines)[-2000:]
