"""rerun: a bag's experiment flown in-process and compared with the bag's ground truth."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap_ros2._dynamic import serialize_dynamic

from netuav_bag import msg_definitions as md
from netuav_bag.rosbag2 import Rosbag2McapWriter, offered_qos_yaml
from netuav_common.errors import BagError
from netuav_sim.code_digest import graph_digest
from netuav_sim.experiment import experiment_for_run
from netuav_sim.rerun import format_report, main, rerun
from netuav_sim.simulator import Simulator

CONFIG = Path(__file__).resolve().parents[1] / "config" / "step.yaml"
STATE, DIAGNOSTICS = "netuav_msgs/msg/UavState", "netuav_msgs/msg/GroundDiagnostics"
T0_S = 1000  # the graph's clock at the ground station's first step (small: float seconds resolve 1e-13 s here)


def _encode(type_name: str):
    return serialize_dynamic(type_name, md.message_definition(type_name))[type_name]


def _stamp(t: float) -> dict:
    ns = round((T0_S + t) * 1e9)
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}


def _bag_of(tmp_path: Path, duration: float, shift_m: float = 0.0) -> Path:
    """A bag as a graph run would write it, whose ground truth is the in-process run's (moved by shift_m in x)."""
    experiment = experiment_for_run(CONFIG, None, "linear", duration, graph_digest())
    result = Simulator(experiment.scenario).run_episode(duration)
    bag = tmp_path / "bag"
    writer = Rosbag2McapWriter(bag, experiment=experiment.to_yaml())
    state, diagnostics = _encode(STATE), _encode(DIAGNOSTICS)
    for uav in (1, 2):
        writer.add_topic(f"/uav{uav}/ground_truth", STATE, md.message_definition(STATE), md.type_hash(STATE),
                         offered_qos_yaml())
    writer.add_topic("/ground/diagnostics", DIAGNOSTICS, md.message_definition(DIAGNOSTICS),
                     md.type_hash(DIAGNOSTICS), offered_qos_yaml())
    for k, t in enumerate(result.times):
        log_ns = round((T0_S + t) * 1e9)
        writer.write("/ground/diagnostics", diagnostics({"header": {"stamp": _stamp(t)}}), log_ns)
        for q in range(2):
            x, y, z = result.positions[k, q]
            applied = result.applied_inputs[k - 1, q] if k else (0.0, 0.0)  # a state reports the tick before's
            writer.write(f"/uav{q + 1}/ground_truth", state({
                "header": {"stamp": _stamp(t)}, "uav_id": q + 1,
                "position": {"x": float(x) + shift_m, "y": float(y), "z": float(z)},
                "applied_input": [float(u) for u in applied]}), log_ns)
    writer.close()
    return bag


def test_a_bag_of_the_in_process_run_differs_by_nothing(tmp_path: Path):
    report = rerun(_bag_of(tmp_path, 4.0))
    assert report.same_code and report.clock == "realtime" and report.compensation == "linear"
    assert [u.uav for u in report.uavs] == [1, 2]
    for u in report.uavs:
        assert u.ticks == 40  # every control tick of the 4 s
        assert u.max_m <= 1e-9 and u.rms_m <= 1e-9  # the stamps' float seconds, nothing else
        assert u.input_max <= 1e-9
        assert u.tracking_bag_m == pytest.approx(u.tracking_sim_m, abs=1e-9)


def test_the_difference_is_measured_in_metres(tmp_path: Path):
    """Moved 0.25 m in x, every tick differs by 0.25 m."""
    report = rerun(_bag_of(tmp_path, 2.0, shift_m=0.25))
    for u in report.uavs:
        assert u.max_m == pytest.approx(0.25, abs=1e-9) and u.rms_m == pytest.approx(0.25, abs=1e-9)
    text = format_report(report)
    assert "clock realtime" in text and "depends on the machine" in text


def test_a_bag_without_an_experiment_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    Rosbag2McapWriter(tmp_path / "plain").close()
    with pytest.raises(BagError, match="carries no experiment"):
        rerun(tmp_path / "plain")
    assert main([str(tmp_path / "plain")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
