"""Bad configuration, through the real processes and scripts.

Each case stops the node (or script) before it runs anything, with exactly one
message that names the parameter and what is allowed, and a non-zero exit
code (2 for the nodes and for run_graph.sh's own checks).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from support.processes import REPO, ros2_run_command, ros_env, run_script

STEP = REPO / "netuav_sim" / "config" / "step.yaml"
RUN_GRAPH = REPO / "scripts" / "run_graph.sh"


def _run(cmd: list[str], domain: int, timeout: float = 40.0) -> subprocess.CompletedProcess[str]:
    return run_script(cmd, env=ros_env(domain), timeout=timeout)


def _one_message(proc: subprocess.CompletedProcess[str], *needles: str) -> str:
    text = proc.stdout + proc.stderr
    lines = [line for line in text.splitlines() if "invalid configuration" in line]
    assert len(lines) == 1, text
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


@pytest.mark.parametrize("override,named,allowed", [
    ("ground_station:mpc.horizon:=0", "mpc.horizon", ">= 1"),
    ("ground_station:mpc.control_horizon:=30", "mpc.control_horizon", "[1, mpc.horizon=20]"),
    ("ground_station:estimator.budget:=0", "estimator.budget", ">= 1"),  # step.yaml flies online
    ("ground_station:compensation:=magic", "compensation", "none, linear, batch, online"),
    ("ground_station:no_such_parameter:=1", "no_such_parameter", "allowed:"),
    ("ground_station:stale_timeout:=-1.0", "stale_timeout", "> 0"),
    ("ground_station:estimator.c:=-1.0", "estimator.c", "> 0"),
    ("ground_station:estimator.length_scale:=-2.0", "estimator.length_scale", "> 0"),
    ("ground_station:learner.c:=10.0", "learner.c", "is now estimator.c"),
    ("ground_station:reference.type:=magic", "reference.type", "step, waypoints, file"),
])
def test_ground_station_bad_configuration(override, named, allowed, ros_domain):
    proc = _run(ros2_run_command("netuav_ground", "ground_station",
                                 ["--ros-args", "--params-file", str(STEP), "-p", override]), ros_domain)
    assert proc.returncode == 2, proc.stderr[-2000:]
    _one_message(proc, "ground_station", named, allowed)
    assert "ground station:" not in proc.stderr  # stopped before the node started its timers


def test_ground_station_unreadable_checkpoint(tmp_path, ros_domain):
    checkpoint = tmp_path / "learner.npz"
    checkpoint.write_text("not an npz file\n")
    proc = _run(ros2_run_command("netuav_ground", "ground_station", [
        "--ros-args", "--params-file", str(STEP), "-p", f"ground_station:learner.checkpoint:={checkpoint}"]),
        ros_domain)
    assert proc.returncode == 2, proc.stderr[-2000:]
    _one_message(proc, "learner.checkpoint", "allowed:")


@pytest.mark.parametrize("override,named,allowed", [
    ("expected_length:=-1", "expected_length", ">= 0"),
    ("control_period:=-0.1", "control_period", "> 0"),
    ("bogus_parameter:=1", "bogus_parameter", "allowed:"),
    ("profile:=no_such_quadrotor", "no_such_quadrotor", ""),
    ("wind.gust_time_constant:=0.0", "wind.gust_time_constant", "> 0"),
    ("tracking:=feedforward", "tracking", "smoothed, mismatched"),
])
def test_vehicle_bad_configuration(override, named, allowed, ros_domain):
    proc = _run(ros2_run_command("netuav_vehicle", "vehicle", [
        "--ros-args", "--params-file", str(STEP), "-r", "__ns:=/uav1", "-p", "uav_id:=1", "-p", override]),
        ros_domain)
    assert proc.returncode == 2, proc.stderr[-2000:]
    _one_message(proc, "vehicle", named, allowed)


def _relay_scenario(tmp_path: Path, relay_body: str) -> Path:
    path = tmp_path / "relay.yaml"
    path.write_text("/**:\n  ros__parameters:\n    n_uav: 2\n/delay_relay:\n  ros__parameters:\n" + relay_body)
    return path


GOOD_DOWN = "    downlink:\n      delay: {type: constant, value: 0.1}\n"


@pytest.mark.parametrize("body,named,allowed", [
    ("    uplink:\n      delay: {type: gaussian, mean: 0.5, std: -0.1}\n" + GOOD_DOWN, "delay.std", ">= 0"),
    ("    uplink:\n      delay: {type: gaussian, mean: 0.5, variance: -0.2}\n" + GOOD_DOWN, "variance", ">= 0"),
    ("    bogus: 1\n    uplink:\n      delay: {type: constant, value: 0.1}\n" + GOOD_DOWN, "bogus", "allowed:"),
    ("    uplink:\n      delay: {type: constant, value: 0.1}\n      cut_windows: [8.0]\n" + GOOD_DOWN,
     "cut_windows", "[start, end]"),
])
def test_relay_bad_configuration(tmp_path, body, named, allowed, ros_domain):
    params = _relay_scenario(tmp_path, body)
    proc = _run(ros2_run_command("netuav_netem", "delay_relay", ["--ros-args", "--params-file", str(params)]),
                ros_domain)
    assert proc.returncode == 2, proc.stderr[-2000:]
    _one_message(proc, "delay_relay", named, allowed)


@pytest.mark.parametrize("args,named", [
    (["--config", "/nonexistent/scenario.yaml"], "--config"),
    (["--mode", "magic"], "--mode"),
    (["--duration", "soon"], "--duration"),
    (["--n-uav", "0"], "--n-uav"),
])
def test_run_graph_rejects_bad_arguments_before_starting(tmp_path, args, named, ros_domain):
    out = tmp_path / "run"
    proc = _run([str(RUN_GRAPH), *args, "--out", str(out)], ros_domain, timeout=60)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert named in proc.stderr
    assert not (out / "logs").exists()  # nothing was started


def test_run_graph_with_an_invalid_scenario_fails(tmp_path, ros_domain):
    """A scenario with a bad value: run_graph.sh stops before starting any node, with one line."""
    text = STEP.read_text().replace("delay: {type: gaussian, mean: 0.7, variance: 0.2}",
                                    "delay: {type: gaussian, mean: 0.7, variance: -0.2}", 1)
    assert "variance: -0.2" in text
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(text)
    out = tmp_path / "run"
    proc = _run([str(RUN_GRAPH), "--config", str(scenario), "--duration", "20", "--out", str(out)],
                ros_domain, timeout=90)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert not out.exists()  # nothing was started, not even the recorder
    _one_message(proc, "variance")
