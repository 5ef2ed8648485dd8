"""A bag keeps the run's experiment: metadata.yaml custom_data and an MCAP metadata record, even after a kill."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from sample_bags import STRING, T0, add_topics, encoder

from netuav_bag.recorder_node import read_config
from netuav_bag.rosbag2 import EXPERIMENT_KEY, Rosbag2McapReader, Rosbag2McapWriter, recover_bag
from netuav_common.errors import ConfigError

EXPERIMENT = "netuav_experiment: 1\nclock: realtime\nseed: 7\nscenario: {}\n"


def _write(bag: Path, n: int, close: bool = True) -> Rosbag2McapWriter:
    writer = Rosbag2McapWriter(bag, chunk_size=1024, experiment=EXPERIMENT)
    add_topics(writer)
    enc = encoder(STRING)
    for i in range(n):
        writer.write("/chatter", enc({"data": f"message {i} " + "x" * 40}), T0 + i)
    if close:
        writer.close()
    return writer


def _records(mcap: Path) -> dict[str, dict[str, str]]:
    """The file's metadata records, read with the mcap library alone (not our reader)."""
    with open(mcap, "rb") as fh:
        return {record.name: dict(record.metadata) for record in make_reader(fh).iter_metadata()}


def test_a_closed_bag_carries_the_experiment_in_metadata_yaml_and_the_mcap(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    _write(bag, 200)
    custom = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    assert custom[EXPERIMENT_KEY] == EXPERIMENT
    records = _records(bag / "bag_0.mcap")
    assert records[EXPERIMENT_KEY] == {"yaml": EXPERIMENT}
    assert "rosbag2" in records  # beside the rosbag2 record, not instead of it
    assert Rosbag2McapReader(bag).experiment() == EXPERIMENT


def test_a_killed_writers_bag_keeps_the_experiment_and_recovery_restores_it(tmp_path: Path) -> None:
    writer = _write(tmp_path / "live", 500, close=False)
    assert writer.flushed_message_count > 0
    killed = tmp_path / "killed"
    killed.mkdir()
    shutil.copyfile(writer.mcap_path, killed / "killed_0.mcap")  # what a SIGKILL leaves: no summary, no yaml
    writer.close()
    assert not (killed / "metadata.yaml").exists()
    assert Rosbag2McapReader(killed).experiment() == EXPERIMENT  # from the record written first

    recover_bag(killed)
    custom = yaml.safe_load((killed / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    assert custom[EXPERIMENT_KEY] == EXPERIMENT
    assert _records(killed / "killed_0.mcap")[EXPERIMENT_KEY] == {"yaml": EXPERIMENT}


def test_a_bag_without_an_experiment_says_none(tmp_path: Path) -> None:
    writer = Rosbag2McapWriter(tmp_path / "plain")
    add_topics(writer)
    writer.close()
    assert Rosbag2McapReader(tmp_path / "plain").experiment() is None
    assert EXPERIMENT_KEY not in _records(tmp_path / "plain" / "plain_0.mcap")


def test_the_recorder_reads_the_experiment_file(tmp_path: Path) -> None:
    path = tmp_path / "experiment.yaml"
    path.write_text(EXPERIMENT)
    assert read_config({"output": str(tmp_path / "bag"), "experiment": str(path)}).experiment == EXPERIMENT
    assert read_config({"output": str(tmp_path / "bag")}).experiment is None


@pytest.mark.parametrize(("content", "named"), [
    (None, "experiment file not found"),
    ("- a list\n", "expected a YAML mapping, got list"),
    ("key: [unclosed\n", "not valid YAML"),
])
def test_a_bad_experiment_file_is_a_configuration_error(tmp_path: Path, content: str | None, named: str) -> None:
    path = tmp_path / "experiment.yaml"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ConfigError, match=named) as info:
        read_config({"output": str(tmp_path / "bag"), "experiment": str(path)})
    assert "\n" not in str(info.value)
