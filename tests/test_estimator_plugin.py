"""The example estimator plugin in the ROS graph: selected by name, validated, used over DDS."""

from __future__ import annotations

import subprocess

import numpy as np
from support.domains import claim_domain
from support.processes import REPO, ros2_run_command, ros_env, run_script

RUN_GRAPH = REPO / "scripts" / "run_graph.sh"
STEP = REPO / "netuav_sim" / "config" / "step.yaml"
PLUGIN = "velocity_extrapolation"
GAIN = 0.5


def _scenario(tmp_path, **ground):
    from netuav_sim.scenario import Scenario

    path = tmp_path / "plugin.yaml"
    path.write_text(Scenario.from_file(STEP).with_overrides(ground={"compensation": PLUGIN, **ground}).to_yaml())
    return path


def test_bad_plugin_parameter_stops_the_ground_station_naming_it(tmp_path, ros_domain):
    proc = subprocess.run(ros2_run_command("netuav_ground", "ground_station",
                                           ["--ros-args", "--params-file", str(_scenario(tmp_path)),
                                            "-p", "ground_station:estimator.gain:=7.0"]),
                          env=ros_env(ros_domain), capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if "invalid configuration" in line]
    assert len(lines) == 1 and "estimator.gain" in lines[0] and PLUGIN in lines[0], proc.stderr


def test_graph_runs_the_plugin(tmp_path):
    """run_graph.sh with real relay and vehicle nodes; each diagnosed estimate is ``y + gain v age``.

    The oracle rebuilds every estimate from the bag alone: the delayed state
    the station received with the stamp ``step time - observation_age``, its
    planner state (the reference x*) plus ``GAIN`` times its velocity times that age.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = tmp_path / "run"
    with claim_domain() as domain:
        proc = run_script([str(RUN_GRAPH), "--config", str(_scenario(tmp_path, **{"estimator.gain": GAIN})),
                           "--duration", "10", "--out", str(out)], env=ros_env(domain), timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    states: dict[tuple[int, int], tuple[float, float, float, float]] = {}
    diagnostics = []
    with open(out / "bag" / "bag_0.mcap", "rb") as handle:
        for _s, channel, _m, msg in make_reader(handle, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/ground/uav1/state", "/ground/uav2/state", "/ground/diagnostics"]):
            if channel.topic == "/ground/diagnostics":
                diagnostics.append(msg)
            else:
                stamp_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                # y is the planner state the scenario feeds back (planner_state: reference).
                states[(msg.uav_id, stamp_ns)] = (msg.reference.x, msg.reference.y, msg.velocity.x, msg.velocity.y)
    assert len(diagnostics) > 30, len(diagnostics)
    assert {d.compensation_mode for d in diagnostics} == {PLUGIN}
    assert diagnostics[-1].estimator_fallbacks == 0
    first_state = {uav: min(k[1] for k in states if k[0] == uav) for uav in (1, 2)}
    checked, at_start, observed, largest_shift = 0, 0, 0, 0.0
    for d in diagnostics:
        t_ns = d.header.stamp.sec * 10**9 + d.header.stamp.nanosec
        for i, uav in enumerate(d.uav_ids):
            age = d.observation_age[i]
            if t_ns - age * 1e9 < first_state[uav] - 2e3:
                # Before its first observation the UAV's known start stands in (step.yaml: the origin),
                # at rest, so the plugin's velocity term adds nothing.
                assert (d.estimate_x[i], d.estimate_y[i]) == (0.0, 0.0), (uav, d.estimate_x[i], d.estimate_y[i])
                at_start += 1
                continue
            observed += 1
            candidates = [k for k in states if k[0] == uav and abs(t_ns - k[1] - age * 1e9) < 2e3]
            if len(candidates) != 1:
                continue  # that state was not recorded (recorder start-up): nothing to check against
            x, y, vx, vy = states[candidates[0]]
            np.testing.assert_allclose([d.estimate_x[i], d.estimate_y[i]], [x + GAIN * vx * age, y + GAIN * vy * age],
                                       atol=1e-6)
            checked += 1
            largest_shift = max(largest_shift, GAIN * np.hypot(vx, vy) * age)
    # Steps at the known start happen only when the station steps before the first state reaches it,
    # which depends on the start-up order, not on the plugin: they are checked above when there are any.
    print(f"{at_start} estimates at the known start, {observed} from observations")
    assert observed > 0.4 * len(diagnostics) * 2, (at_start, observed, len(diagnostics))
    # Every recorded state the station used is checked; how many the recorder kept depends on the load
    # (reliable keep-last 10 writers overwrite what a stalled subscriber has not taken): enough to mean it.
    assert checked >= 20, (checked, observed)
    assert largest_shift > 0.05  # the UAVs moved: the plugin's term was not a zero
