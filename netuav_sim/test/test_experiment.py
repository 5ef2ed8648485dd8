"""The experiment a graph run writes: the scenario as the nodes read it, and back from a bag."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from netuav_bag.rosbag2 import Rosbag2McapWriter
from netuav_common.errors import BagError, ConfigError
from netuav_sim.experiment import Experiment, experiment_for_run, experiment_of_bag
from netuav_sim.graph import graph_description
from netuav_sim.scenario import Scenario
from netuav_sim.simulator import Simulator

CONFIG = Path(__file__).resolve().parents[1] / "config" / "step.yaml"


def test_the_experiment_is_the_file_with_the_launchers_overrides():
    experiment = experiment_for_run(CONFIG, 3, "oracle", 12.5, "sha256:abc")
    raw = yaml.safe_load(CONFIG.read_text())
    assert experiment.scenario.shared["n_uav"] == 3
    assert experiment.scenario.ground["compensation"] == "oracle"
    assert experiment.seed == raw["/**"]["ros__parameters"]["seed"]
    assert (experiment.clock, experiment.duration_s, experiment.source_digest) == ("realtime", 12.5, "sha256:abc")
    unchanged = experiment_for_run(CONFIG, None, None, 1.0, "")
    assert unchanged.scenario.shared == Scenario.from_file(CONFIG).shared


def test_the_yaml_round_trip_gives_the_same_run():
    """Rebuilt from its text, the experiment's scenario flies the same in-process episode, bit for bit."""
    experiment = experiment_for_run(CONFIG, None, "linear", 3.0, "sha256:abc")
    again = Experiment.from_yaml(experiment.to_yaml())
    assert again == experiment
    first, second = (Simulator(e.scenario).run_episode(3.0) for e in (experiment, again))
    np.testing.assert_array_equal(first.positions, second.positions)
    np.testing.assert_array_equal(first.applied_inputs, second.applied_inputs)


def test_the_recorder_is_handed_the_experiment_file(tmp_path: Path):
    nodes = graph_description(CONFIG, tmp_path, experiment=tmp_path / "experiment.yaml")
    recorder = next(n for n in nodes if n.executable == "recorder")
    assert ("experiment", str((tmp_path / "experiment.yaml").resolve())) in recorder.overrides
    plain = next(n for n in graph_description(CONFIG, tmp_path) if n.executable == "recorder")
    assert all(name != "experiment" for name, _ in plain.overrides)


def test_a_bag_gives_its_experiment_back(tmp_path: Path):
    experiment = experiment_for_run(CONFIG, 2, "online", 30.0, "sha256:abc")
    Rosbag2McapWriter(tmp_path / "bag", experiment=experiment.to_yaml()).close()
    assert experiment_of_bag(tmp_path / "bag") == experiment


def test_a_bag_without_one_is_a_bag_error(tmp_path: Path):
    Rosbag2McapWriter(tmp_path / "bag").close()
    with pytest.raises(BagError, match="carries no experiment"):
        experiment_of_bag(tmp_path / "bag")


@pytest.mark.parametrize(("change", "named"), [
    ({"netuav_experiment": 2}, "key netuav_experiment: experiment format 2"),
    ({"clock": "wall"}, "key clock: clock must be one of realtime, lockstep"),
    ({"duration": 0}, "key duration: duration must be a number > 0 or null"),
    ({"seed": 999}, "key seed: seed 999 is not the scenario's"),
    ({"scenario": {"/nowhere": {"ros__parameters": {}}}}, "unknown section '/nowhere'"),
])
def test_a_damaged_experiment_is_refused_naming_the_key(change: dict, named: str):
    doc = yaml.safe_load(experiment_for_run(CONFIG, None, None, 1.0, "").to_yaml())
    doc.update(change)
    with pytest.raises(ConfigError, match=named):
        Experiment.from_yaml(yaml.safe_dump(doc), "run/experiment.yaml")
    del doc["clock"]
    with pytest.raises(ConfigError, match="experiment lacks clock"):
        Experiment.from_yaml(yaml.safe_dump(doc))


def test_the_command_prints_a_bags_experiment_or_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    from netuav_sim.experiment import main

    experiment = experiment_for_run(CONFIG, None, None, 5.0, "sha256:abc")
    Rosbag2McapWriter(tmp_path / "bag", experiment=experiment.to_yaml()).close()
    assert main([str(tmp_path / "bag")]) == 0
    assert Experiment.from_yaml(capsys.readouterr().out) == experiment
    Rosbag2McapWriter(tmp_path / "plain").close()
    assert main([str(tmp_path / "plain")]) == 2
    err = capsys.readouterr().err.strip()
    assert "carries no experiment" in err and "\n" not in err
