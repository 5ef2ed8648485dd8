"""The experiment a graph run carries in its bag: what rebuilds the run from the bag alone.

The launcher writes ``<out>/experiment.yaml`` (:func:`write_experiment`)
before it starts the nodes and hands it to the recorder, which keeps the
text in the bag: metadata.yaml ``custom_data`` ``netuav.experiment`` and an
MCAP metadata record of the same name, written first so that a killed
recorder's bag keeps it (:mod:`netuav_bag.rosbag2`).
:func:`experiment_of_bag` reads it back, ready for the in-process simulator
(``Simulator(experiment.scenario)``). ``python3 -m netuav_sim.experiment BAG``
prints a bag's experiment.

The document::

    netuav_experiment: 1          # format version
    clock: realtime               # realtime (the wall clock) | lockstep (simulated time)
    seed: 0                       # the scenario seed: every random stream derives from it
    duration: 30.0                # s the graph ran (null: until stopped, as a launch file runs)
    source_digest: sha256:...     # the code the graph ran (netuav_sim.code_digest.graph_digest)
    scenario_file: /abs/step.yaml # where the scenario came from (its relative files resolve there)
    scenario: {...}               # the scenario every node read, with the run's overrides applied

What it does not hold: the files a scenario names (a delay trace, a
reference CSV) are referenced by path, not copied.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from netuav_bag.rosbag2 import Rosbag2McapReader
from netuav_common.errors import BagError, ConfigError, NetuavError
from netuav_common.errors import report as report_error

from .code_digest import graph_digest
from .scenario import Scenario

__all__ = ["CLOCKS", "FORMAT_VERSION", "Experiment", "experiment_for_run", "experiment_of_bag", "write_experiment"]

FORMAT_VERSION = 1
CLOCKS = ("realtime", "lockstep")
_KEYS = ("netuav_experiment", "clock", "seed", "duration", "source_digest", "scenario_file", "scenario")


@dataclass(frozen=True)
class Experiment:
    """One run's experiment: the resolved scenario, its seed, the clock and the code."""

    scenario: Scenario
    clock: str
    duration_s: float | None
    source_digest: str

    @property
    def seed(self) -> int:
        return int(self.scenario.shared.get("seed", 0))

    def to_yaml(self) -> str:
        doc = {"netuav_experiment": FORMAT_VERSION, "clock": self.clock, "seed": self.seed,
               "duration": self.duration_s, "source_digest": self.source_digest,
               "scenario_file": str(self.scenario.path) if self.scenario.path else "",
               "scenario": yaml.safe_load(self.scenario.to_yaml())}
        return yaml.safe_dump(doc, sort_keys=False)

    @classmethod
    def from_yaml(cls, text: str, where: str | Path | None = None) -> Experiment:
        """Parse :meth:`to_yaml`'s document.

        Raises
        ------
        ConfigError
            Naming ``where`` and the key that is missing or wrong.
        """
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ConfigError(f"experiment is not valid YAML ({exc})", where) from exc
        if not isinstance(doc, dict):
            raise ConfigError("experiment: expected a YAML mapping", where)
        missing = [k for k in _KEYS if k not in doc]
        if missing:
            raise ConfigError(f"experiment lacks {', '.join(missing)}", where)
        if doc["netuav_experiment"] != FORMAT_VERSION:
            raise ConfigError(f"experiment format {doc['netuav_experiment']!r}; this netuav reads {FORMAT_VERSION}",
                              where, "key netuav_experiment")
        if doc["clock"] not in CLOCKS:
            raise ConfigError(f"clock must be one of {', '.join(CLOCKS)}, got {doc['clock']!r}", where, "key clock")
        duration = doc["duration"]
        if duration is not None and (isinstance(duration, bool) or not isinstance(duration, (int, float))
                                     or not duration > 0):
            raise ConfigError(f"duration must be a number > 0 or null, got {duration!r}", where, "key duration")
        scenario_file = doc["scenario_file"]
        scenario = Scenario.from_document(doc["scenario"], Path(scenario_file) if scenario_file else None)
        if scenario.shared.get("seed", 0) != doc["seed"]:
            raise ConfigError(f"seed {doc['seed']!r} is not the scenario's ({scenario.shared.get('seed', 0)!r})",
                              where, "key seed")
        return cls(scenario, str(doc["clock"]), None if duration is None else float(duration),
                   str(doc["source_digest"]))


def experiment_for_run(config: str | Path, n_uav: int | None, compensation: str | None, duration_s: float | None,
                       source_digest: str, clock: str = "realtime") -> Experiment:
    """The experiment of a graph run of scenario file ``config`` with the launcher's overrides.

    ``n_uav`` and ``compensation`` (None: the file's) are what the launcher
    passes every node and the ground station on the command line.
    """
    if clock not in CLOCKS:
        raise ConfigError(f"clock must be one of {', '.join(CLOCKS)}, got {clock!r}")
    scenario = Scenario.from_file(Path(config).resolve())
    overrides: dict[str, Any] = {}
    if n_uav is not None:
        overrides["shared"] = {"n_uav": int(n_uav)}
    if compensation:
        overrides["ground"] = {"compensation": compensation}
    return Experiment(scenario.with_overrides(**overrides), clock, None if duration_s is None else float(duration_s),
                      source_digest)


def write_experiment(config: str | Path, out: Path, n_uav: int | None, compensation: str | None,
                     duration_s: float | None, clock: str = "realtime") -> Path:
    """Write ``<out>/experiment.yaml``: the run's experiment, which the recorder keeps in the bag."""
    experiment = experiment_for_run(config, n_uav, compensation, duration_s, graph_digest(), clock)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "experiment.yaml"
    path.write_text(experiment.to_yaml())
    return path


def experiment_of_bag(bag: str | Path) -> Experiment:
    """The experiment a graph run's bag carries.

    Raises
    ------
    BagError
        The bag cannot be read, or it carries no experiment (recorded without
        the launcher, or by a netuav before bags carried one), or one that
        cannot be read.
    """
    text = Rosbag2McapReader(bag).experiment()
    if text is None:
        raise BagError("the bag carries no experiment (metadata.yaml custom_data netuav.experiment, or the MCAP "
                       "metadata record of that name): record it with scripts/run_graph.sh", bag)
    try:
        return Experiment.from_yaml(text, bag)
    except ConfigError as exc:
        raise BagError(exc.what, bag, exc.place) from exc


def main(argv: list[str] | None = None) -> int:
    """``python3 -m netuav_sim.experiment BAG``: print the bag's experiment (one line and exit 2 if it has none)."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1 or args[0].startswith("-"):
        print("usage: python3 -m netuav_sim.experiment BAG", file=sys.stderr)
        return 2
    try:
        print(experiment_of_bag(args[0]).to_yaml(), end="")
    except NetuavError as exc:
        return report_error("netuav_sim.experiment", exc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
