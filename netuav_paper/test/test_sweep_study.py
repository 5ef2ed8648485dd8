"""Study files: parsing, validation errors, task expansion and keys (ROS-free, nothing is simulated)."""

from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import replace
from pathlib import Path

import pytest

from netuav_paper.config import ExperimentConfig
from netuav_paper.runners import make_tasks
from netuav_paper.sweep.study import StudyError, load_study, parse_study
from netuav_paper.sweep.tasks import GridRun, flat_metrics, task_key

STUDIES = Path(__file__).resolve().parents[2] / "studies"
GRID = {
    "name": "t",
    "base": {"paper": "step"},
    "grid": {"relay.downlink.delay.mean": [0.5, 1.5], "vehicle.profiles": [["crazyflie_agile"] * 2,
                                                                            ["crazyflie_sluggish"] * 2]},
    "points": [{"relay.downlink.delay.mean": 3.0, "ground.estimator.budget": 100}],
    "modes": ["linear", "online"],
    "seeds": [3, 7],
    "protocol": {"episodes": 1, "duration": 5.0},
    "metrics": ["tracking_error_m"],
}


def _grid(**changes):
    doc = copy.deepcopy(GRID)
    for key, value in changes.items():
        if value is None:
            doc.pop(key)
        else:
            doc[key] = value
    return doc


def test_grid_expands_to_points_times_modes_times_seeds():
    study = parse_study(_grid(), "sha256:abc")
    assert study.kind == "grid" and len(study.tasks) == (4 + 1) * 2 * 2
    assert study.parameters == ("relay.downlink.delay.mean", "vehicle.profiles", "ground.estimator.budget")
    first = study.tasks[0]
    assert dict(first.params) == {"relay.downlink.delay.mean": 0.5, "vehicle.profiles": ["crazyflie_agile"] * 2,
                                  "ground.estimator.budget": None, "mode": "linear", "seed": 3}
    assert first.label == "linear seed 3 mean=0.5 profiles=agile"
    assert study.tasks[-1].label == "online seed 7 mean=3.0 budget=100"
    run = study.tasks[-1].payload
    assert isinstance(run, GridRun) and run.episodes == 1 and run.duration_s == 5.0
    # The point, the mode and the seed are in the resolved scenario; the rest is the paper's step.
    assert run.scenario.relay["downlink.delay.mean"] == 3.0 and run.scenario.ground["estimator.budget"] == 100
    assert run.scenario.ground["compensation"] == "online" and run.scenario.shared["seed"] == 7
    assert run.scenario.relay["downlink.delay.type"] == "gaussian" and run.scenario.ground["reference.type"] == "step"
    assert len({t.key for t in study.tasks}) == len(study.tasks)
    # The budget is online's own: the same point under linear flies without it.
    linear = next(t for t in study.tasks if t.params["mode"] == "linear" and t.label.endswith("budget=100"))
    assert "estimator.budget" not in linear.payload.scenario.ground


def test_task_key_is_a_content_hash():
    """Task key is the sha256 of the resolved task and the code digest."""
    resolved = {"b": [1, 2.5], "a": {"x": "y"}}
    expected = hashlib.sha256(b'{"a":{"x":"y"},"b":[1,2.5]}' + b"\0" + b"sha256:d").hexdigest()
    assert task_key(resolved, "sha256:d") == expected
    one, again = parse_study(_grid(), "sha256:abc"), parse_study(_grid(), "sha256:abc")
    assert [t.key for t in one.tasks] == [t.key for t in again.tasks]
    other_code = parse_study(_grid(), "sha256:def")
    assert not {t.key for t in one.tasks} & {t.key for t in other_code.tasks}
    # A renamed study with other metrics runs the same tasks: the key is what decides the result.
    renamed = parse_study(_grid(name="u", metrics=["input_chattering"]), "sha256:abc")
    assert [t.key for t in renamed.tasks] == [t.key for t in one.tasks]
    longer = parse_study(_grid(protocol={"episodes": 1, "duration": 6.0}), "sha256:abc")
    assert not {t.key for t in one.tasks} & {t.key for t in longer.tasks}


@pytest.mark.parametrize("changes, needle", [
    ({"grid": {"radio.power": [1]}}, "unknown section 'radio'"),
    ({"grid": {"shared.seed": [1, 2]}}, "set by the study's 'seeds'"),
    ({"grid": {"ground.compensation": ["none"]}}, "set by the study's 'modes'"),
    ({"grid": {"relay.downlink.delay.mean": []}}, "non-empty list"),
    ({"grid": {"relay.downlink.delay.mean": [float("nan")]}}, "finite numbers"),
    ({"modes": ["linear", "telepathy"]}, "unknown method(s) ['telepathy']"),
    ({"modes": []}, "modes must be a non-empty list"),
    ({"metrics": ["happiness"]}, "metrics: unknown ['happiness']"),
    ({"seeds": 0}, "seeds must be >= 1"),
    ({"seeds": [1, 1]}, "distinct integers"),
    ({"seeds": True}, "seeds must be a count"),
    ({"protocol": {"episodes": -1, "duration": 5.0}}, "protocol.episodes must be an integer >= 0"),
    ({"protocol": {"episodes": 1}}, "missing required key(s) ['duration']"),
    ({"protocol": {"episodes": 1, "duration": 0}}, "protocol.duration must be a number of seconds > 0"),
    ({"base": {"paper": "circle"}}, "base.paper must be one of step, waypoints"),
    ({"base": "no_such_file.yaml"}, "scenario file not found"),
    ({"name": "two words"}, "name must be a non-empty word"),
    ({"modes": None}, "missing required key(s) ['modes']"),
    ({"colour": "blue"}, "unknown key(s) ['colour']"),
    ({"points": [{"relay.downlink.delay.mean": 0.5, "vehicle.profiles": ["crazyflie_agile"] * 2}]},
     "repeat a point"),
    # Values only the nodes' configuration builders know are wrong: caught when the study loads.
    ({"grid": {"ground.mpc.horizon": [20, 0]}}, "point 1 (ground.mpc.horizon=0), mode linear: mpc.horizon"),
    ({"grid": {"ground.mpc.no_such_parameter": [1]}}, "no_such_parameter"),
])
def test_invalid_studies_are_rejected_with_the_entry_named(changes, needle):
    with pytest.raises(StudyError) as err:
        parse_study(_grid(**changes), "sha256:abc", where="s.yaml")
    assert needle in str(err.value) and str(err.value).startswith("s.yaml"), str(err.value)


def test_experiment_study_tasks_are_the_experiments_tasks():
    doc = {"name": "f", "experiment": ["fig1", "fig4"], "config": "quick", "seeds": 2,
           "overrides": {"fig1_delays": [0.0, 0.5], "fig4_duration_s": 10}}
    study = parse_study(doc, "sha256:abc")
    config = replace(ExperimentConfig.quick(2), fig1_delays=(0.0, 0.5), fig4_duration_s=10.0)
    assert study.config == config
    assert [t.payload for t in study.tasks] == make_tasks(config, ("fig1", "fig4"))
    assert study.tasks[0].label == study.tasks[0].payload.label
    assert {t.params["experiment"] for t in study.tasks} == {"fig1", "fig4"}


@pytest.mark.parametrize("changes, needle", [
    ({"experiment": "fig9"}, "experiment: unknown ['fig9']"),
    ({"config": "huge"}, "config must be full or quick"),
    ({"overrides": {"budget": "big"}}, "overrides.budget must be of type int"),
    ({"overrides": {"seeds": [1]}}, "unknown ExperimentConfig field(s) ['seeds']"),
    ({"modes": ["linear"]}, "unknown key(s) ['modes']"),
])
def test_invalid_experiment_studies_are_rejected(changes, needle):
    doc = {"name": "f", "experiment": "fig1", "config": "quick", "seeds": 1, **changes}
    with pytest.raises(StudyError) as err:
        parse_study(doc, "sha256:abc")
    assert needle in str(err.value), str(err.value)


def test_shipped_studies_load():
    smoke = load_study(STUDIES / "smoke.yaml", "sha256:abc")
    assert len(smoke.tasks) >= 18 and smoke.kind == "grid"
    for name in ("fig1", "fig2", "fig3", "fig4", "map"):
        study = load_study(STUDIES / f"{name}.yaml", "sha256:abc")
        assert study.config == ExperimentConfig.full(5)
        assert [t.payload for t in study.tasks] == make_tasks(ExperimentConfig.full(5), (name,))


def test_a_study_file_that_is_not_yaml_names_the_file(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: [unclosed\n")
    with pytest.raises(StudyError, match=r"bad.yaml: line \d+ column \d+: not valid YAML"):
        load_study(path, "sha256:abc")
    with pytest.raises(StudyError, match="study file not found"):
        load_study(tmp_path / "none.yaml", "sha256:abc")


def test_a_scenario_file_base_resolves_against_the_study_file(tmp_path):
    (tmp_path / "base.yaml").write_text((STUDIES.parent / "netuav_sim" / "config" / "step.yaml").read_text())
    (tmp_path / "study.yaml").write_text(json.dumps(_grid(base="base.yaml", points=None)))
    study = load_study(tmp_path / "study.yaml", "sha256:abc")
    assert len(study.tasks) == 4 * 2 * 2
    assert study.tasks[0].payload.scenario.path == (tmp_path / "base.yaml").resolve()


def test_flat_metrics_keeps_scalars_and_flattens_mappings():
    result = {"experiment": "map", "seed": 1, "variant": "v", "series": {"x": [1]}, "series.delay_1": [2],
              "tracking_error_m": {"linear": 1.5, "online": 1.25}, "train_error_m": [1.0, 0.5], "settled": True,
              "wall_s": 0.5, "note": None}
    assert flat_metrics(result) == {"tracking_error_m.linear": 1.5, "tracking_error_m.online": 1.25,
                                    "settled": True, "wall_s": 0.5, "note": None}
