"""Study files: a declarative parameter sweep, parsed and validated into keyed tasks.

A study is one YAML file of one of two kinds.

A grid over scenario parameters (every point x mode x seed is one task, run
with the train-then-test protocol of Fig. 2 and the learning map)::

    name: smoke
    base: {paper: step}             # paper.scenarios.base_scenario, or a scenario file:
    # base: ../netuav_sim/config/step.yaml   (relative to the study file)
    grid:                           # the product of these lists ...
      relay.downlink.delay.mean: [0.5, 1.5, 3.0]
      vehicle.profiles: [[crazyflie_agile, crazyflie_agile], [crazyflie_sluggish, crazyflie_sluggish]]
    points:                         # ... plus these explicit points (either may be absent)
      - {relay.downlink.delay.mean: 2.5, ground.estimator.budget: 500}
    modes: [linear, online]         # compensation methods (any installed estimator)
    seeds: 3                        # 1..3, or a list [1, 5, 9]
    protocol: {episodes: 1, duration: 10.0}   # training episodes (methods that learn), episode length s
    metrics: [tracking_error_m, input_chattering]

A parameter is ``<section>.<flat name>`` with section ``shared``, ``ground``,
``vehicle`` or ``relay`` (the scenario's sections); ``shared.seed`` and
``ground.compensation`` are set by ``seeds`` and ``modes``. A
``ground.estimator.<key>`` is a method's own: it goes to the modes whose
method declares it (``online``'s ``budget``, ...) and the others fly without it.

The tasks of netuav_paper (so a study reproduces ``scripts/reproduce.sh``'s
numbers for the same seeds, by construction)::

    name: fig1
    experiment: fig1                # or a list: [fig3, fig4]
    config: full                    # ExperimentConfig.full or .quick
    seeds: 5
    overrides: {fig1_duration_s: 30.0}   # optional ExperimentConfig fields

Every error names the file and the entry (:class:`StudyError`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from netuav_common.errors import ConfigError
from netuav_common.validation import check_keys, require_mapping
from netuav_common.yaml_files import load_yaml_file
from netuav_ground.estimator_api import PARAMETER_PREFIX as ESTIMATOR_PREFIX
from netuav_ground.estimators import estimator_parameters, installed_estimators
from netuav_sim.scenario import Scenario
from netuav_sim.simulator import Simulator

from ..config import EXPERIMENTS, ExperimentConfig, Task
from ..runners import make_tasks
from ..scenarios import base_scenario
from .tasks import GRID_METRICS, GridRun, SweepTask, experiment_task, grid_task

__all__ = ["Study", "StudyError", "load_study", "parse_study", "SECTIONS"]

#: Scenario sections a grid parameter may name.
SECTIONS = ("shared", "ground", "vehicle", "relay")
_SET_BY_STUDY = {"shared.seed": "seeds", "ground.compensation": "modes"}
_GRID_KEYS = ("name", "description", "base", "grid", "points", "modes", "seeds", "protocol", "metrics")
_EXPERIMENT_KEYS = ("name", "description", "experiment", "config", "seeds", "overrides")
_PAPER_REFERENCES = ("step", "waypoints")


class StudyError(ConfigError):
    """An invalid study file; the message names the file and the entry (a :class:`ConfigError`: exit 2)."""


@dataclass(frozen=True)
class Study:
    """A parsed study: its name, kind, the swept parameter names and its tasks (in run order).

    ``config`` is the experiments' configuration of an experiment study (None for a grid).
    """

    name: str
    description: str
    kind: str  # "grid" or "experiment"
    parameters: tuple[str, ...]  # the table's parameter columns besides mode/seed (grid) or experiment/variant
    modes: tuple[str, ...]
    metrics: tuple[str, ...]
    tasks: tuple[SweepTask, ...]
    config: ExperimentConfig | None = None


def load_study(path: str | Path, code_digest: str) -> Study:
    """Read and validate a study file; ``code_digest`` (:func:`netuav_paper.source_digest.source_digest`) keys tasks."""
    path = Path(path)
    doc = load_yaml_file(path, StudyError, "study file")
    return parse_study(doc, code_digest, where=str(path), base_dir=path.parent)


def parse_study(doc: Any, code_digest: str, where: str = "study", base_dir: Path | None = None) -> Study:
    """Validate a study document (the YAML's mapping) and expand it into tasks."""
    try:
        spec = require_mapping(doc, where)
        if "experiment" in spec:
            return _experiment_study(spec, code_digest, where)
        return _grid_study(spec, code_digest, where, base_dir or Path.cwd())
    except StudyError:
        raise
    except ValueError as exc:  # from the shared validators
        raise StudyError(str(exc)) from exc


def _name(spec: Mapping[str, Any], where: str) -> tuple[str, str]:
    name = spec.get("name")
    if not isinstance(name, str) or not name or not name.replace("_", "").replace("-", "").isalnum():
        raise StudyError(f"{where}: name must be a non-empty word (letters, digits, - and _), got {name!r}")
    description = spec.get("description", "")
    if not isinstance(description, str):
        raise StudyError(f"{where}: description must be text, got {type(description).__name__}")
    return name, description


def _seeds(value: Any, where: str) -> tuple[int, ...]:
    if isinstance(value, bool):
        raise StudyError(f"{where}: seeds must be a count N (seeds 1..N) or a list of integers, got {value!r}")
    if isinstance(value, int):
        if value < 1:
            raise StudyError(f"{where}: seeds must be >= 1, got {value}")
        return tuple(range(1, value + 1))
    if (isinstance(value, list) and value and all(isinstance(s, int) and not isinstance(s, bool) for s in value)
            and len(set(value)) == len(value)):
        return tuple(value)
    raise StudyError(f"{where}: seeds must be a count N (seeds 1..N) or a list of distinct integers, got {value!r}")


def _experiment_study(spec: Mapping[str, Any], code_digest: str, where: str) -> Study:
    check_keys(spec, where, required=("name", "experiment", "seeds"), optional=_EXPERIMENT_KEYS)
    name, description = _name(spec, where)
    experiments = spec["experiment"] if isinstance(spec["experiment"], list) else [spec["experiment"]]
    unknown = [e for e in experiments if e not in EXPERIMENTS]
    if unknown or not experiments:
        raise StudyError(f"{where}: experiment: unknown {unknown or experiments}; choose from {', '.join(EXPERIMENTS)}")
    size = spec.get("config", "full")
    if size not in ("full", "quick"):
        raise StudyError(f"{where}: config must be full or quick, got {size!r}")
    seeds = _seeds(spec["seeds"], where)
    config = ExperimentConfig.full() if size == "full" else ExperimentConfig.quick()
    config = replace(config, seeds=seeds)
    overrides = require_mapping(spec.get("overrides", {}) or {}, f"{where}: overrides")
    known = {f.name: f for f in fields(ExperimentConfig)}
    bad = sorted(set(overrides) - (set(known) - {"seeds"}))
    if bad:
        raise StudyError(f"{where}: overrides: unknown ExperimentConfig field(s) {bad}; "
                         f"allowed: {', '.join(sorted(set(known) - {'seeds'}))}")
    changes: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    for key, value in changes.items():
        default = getattr(config, key)
        if type(value) is not type(default) and not (isinstance(default, float) and isinstance(value, int)):
            raise StudyError(f"{where}: overrides.{key} must be of type {type(default).__name__}, got {value!r}")
    typed: dict[str, Any] = {k: float(v) if isinstance(getattr(config, k), float) else v for k, v in changes.items()}
    config = replace(config, **typed)
    tasks = tuple(experiment_task(t, code_digest) for t in make_tasks(config, tuple(experiments)))
    if not tasks:
        raise StudyError(f"{where}: the study has no tasks")
    return Study(name=name, description=description, kind="experiment", parameters=("experiment", "variant"),
                 modes=(), metrics=(), tasks=tasks, config=config)


def _base(value: Any, where: str, base_dir: Path) -> tuple[str, Scenario | None]:
    """``("paper:<reference>", None)`` or ``("<file>", scenario)``."""
    if isinstance(value, Mapping):
        check_keys(value, f"{where}: base", required=("paper",))
        if value["paper"] not in _PAPER_REFERENCES:
            raise StudyError(f"{where}: base.paper must be one of {', '.join(_PAPER_REFERENCES)}, "
                             f"got {value['paper']!r}")
        return f"paper:{value['paper']}", None
    if isinstance(value, str):
        file = (base_dir / value).resolve()
        try:
            return str(file), Scenario.from_file(file)
        except ValueError as exc:
            raise StudyError(f"{where}: base: {exc}") from exc
    raise StudyError(f"{where}: base must be a scenario file or {{paper: step|waypoints}}, got {value!r}")


def _parameter_name(name: Any, where: str) -> tuple[str, str]:
    if not isinstance(name, str) or "." not in name:
        raise StudyError(f"{where}: parameter {name!r} must be <section>.<name>, section one of {', '.join(SECTIONS)}")
    section, key = name.split(".", 1)
    if section not in SECTIONS:
        raise StudyError(f"{where}: parameter {name!r}: unknown section {section!r}; choose from {', '.join(SECTIONS)}")
    if name in _SET_BY_STUDY:
        raise StudyError(f"{where}: parameter {name!r} is set by the study's {_SET_BY_STUDY[name]!r}, not swept")
    return section, key


def _scalar_ok(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, (bool, int, str)):
        return True
    return isinstance(value, list) and all(_scalar_ok(v) and not isinstance(v, list) for v in value)


def _points(spec: Mapping[str, Any], where: str) -> list[dict[str, Any]]:
    grid = require_mapping(spec.get("grid", {}) or {}, f"{where}: grid")
    for name, values in grid.items():
        _parameter_name(name, f"{where}: grid")
        if not isinstance(values, list) or not values:
            raise StudyError(f"{where}: grid.{name} must be a non-empty list of values, got {values!r}")
    points = [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())] if grid else []
    explicit = spec.get("points", []) or []
    if not isinstance(explicit, list):
        raise StudyError(f"{where}: points must be a list of mappings, got {type(explicit).__name__}")
    for i, point in enumerate(explicit):
        point = require_mapping(point, f"{where}: points[{i}]")
        for name in point:
            _parameter_name(name, f"{where}: points[{i}]")
        points.append(dict(point))
    if not points:
        points = [{}]  # the base scenario alone
    for point in points:
        for name, value in point.items():
            if not _scalar_ok(value):
                raise StudyError(f"{where}: {name} = {value!r}: values must be finite numbers, booleans, text "
                                 "or flat lists of them")
    unique = {repr(sorted(p.items())) for p in points}
    if len(unique) != len(points):
        raise StudyError(f"{where}: the grid and points repeat a point")
    return points


def _protocol(value: Any, where: str) -> tuple[int, float]:
    spec = require_mapping(value, f"{where}: protocol")
    check_keys(spec, f"{where}: protocol", required=("episodes", "duration"))
    episodes, duration = spec["episodes"], spec["duration"]
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 0:
        raise StudyError(f"{where}: protocol.episodes must be an integer >= 0, got {episodes!r}")
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not 0 < duration < math.inf:
        raise StudyError(f"{where}: protocol.duration must be a number of seconds > 0, got {duration!r}")
    return episodes, float(duration)


def point_scenario(base: str, scenario: Scenario | None, point: Mapping[str, Any], mode: str, seed: int) -> Scenario:
    """The resolved scenario of one task: the base, the point's parameters, the mode and the seed."""
    if scenario is None:
        scenario = base_scenario(seed, base.removeprefix("paper:"), mode)
    sections: dict[str, dict[str, Any]] = {s: {} for s in SECTIONS}
    owned = estimator_parameters(mode)
    for name, value in point.items():
        section, key = name.split(".", 1)
        if section == "ground" and key.startswith(ESTIMATOR_PREFIX) and key[len(ESTIMATOR_PREFIX):] not in owned:
            continue  # another method's own parameter
        sections[section][key] = value
    sections["shared"]["seed"] = int(seed)
    sections["ground"]["compensation"] = mode
    return scenario.with_overrides(**sections)


def _grid_study(spec: Mapping[str, Any], code_digest: str, where: str, base_dir: Path) -> Study:
    check_keys(spec, where, required=("name", "base", "modes", "seeds", "protocol", "metrics"), optional=_GRID_KEYS)
    name, description = _name(spec, where)
    base, scenario = _base(spec["base"], where, base_dir)
    points = _points(spec, where)
    modes = spec["modes"]
    installed = installed_estimators()
    if not isinstance(modes, list) or not modes or len(set(modes)) != len(modes):
        raise StudyError(f"{where}: modes must be a non-empty list of distinct compensation methods, got {modes!r}")
    unknown = [m for m in modes if m not in installed]
    if unknown:
        raise StudyError(f"{where}: modes: unknown method(s) {unknown}; installed: {', '.join(installed)}")
    seeds = _seeds(spec["seeds"], where)
    episodes, duration = _protocol(spec["protocol"], where)
    metrics = spec["metrics"]
    if not isinstance(metrics, list) or not metrics or not set(metrics) <= set(GRID_METRICS):
        bad = sorted(set(metrics) - set(GRID_METRICS)) if isinstance(metrics, list) else metrics
        raise StudyError(f"{where}: metrics: unknown {bad!r}; choose from {', '.join(GRID_METRICS)}")
    parameters = tuple(dict.fromkeys(k for p in points for k in p))
    tasks: list[SweepTask] = []
    for index, point in enumerate(points):
        for mode in modes:
            for seed in seeds:
                resolved = point_scenario(base, scenario, point, mode, seed)
                if seed == seeds[0]:
                    try:  # builds every node's configuration as the nodes would; runs nothing
                        Simulator(resolved)
                    except ValueError as exc:  # a node builder's ConfigError or the simulator's own checks
                        shown = ", ".join(f"{k}={v!r}" for k, v in point.items()) or "the base scenario"
                        raise StudyError(f"{where}: point {index} ({shown}), mode {mode}: {exc}") from exc
                run = GridRun(scenario=resolved, episodes=episodes, duration_s=duration)
                params = {**{p: point.get(p) for p in parameters}, "mode": mode, "seed": seed}
                tasks.append(grid_task(run, params, code_digest))
    return Study(name=name, description=description, kind="grid", parameters=parameters, modes=tuple(modes),
                 metrics=tuple(metrics), tasks=tuple(tasks))


def experiment_tasks(study: Study) -> Sequence[Task]:
    """The netuav_paper tasks of an experiment study (empty for a grid)."""
    return [t.payload for t in study.tasks if isinstance(t.payload, Task)]
