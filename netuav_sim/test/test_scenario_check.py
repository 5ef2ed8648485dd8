"""check_scenario lists the installed compensation methods and validates a method's own parameters."""

from __future__ import annotations

from pathlib import Path

from netuav_ground.estimators import BUILTIN_ESTIMATORS
from netuav_sim.scenario import Scenario
from netuav_sim.scenario_check import main

STEP = Path(__file__).resolve().parents[1] / "config" / "step.yaml"


def test_lists_every_installed_method_with_its_origin(capsys):
    assert main(["--list-estimators"]) == 0
    rows = [line.split("\t") for line in capsys.readouterr().out.splitlines()]
    assert [name for name, _ in rows][:len(BUILTIN_ESTIMATORS)] == list(BUILTIN_ESTIMATORS)
    assert all(where == "shipped" for _, where in rows[:len(BUILTIN_ESTIMATORS)])
    assert all(where.startswith("plugin ") for _, where in rows[len(BUILTIN_ESTIMATORS):])


def test_a_method_parameter_out_of_range_is_one_line_naming_it(tmp_path, capsys):
    scenario = tmp_path / "gp.yaml"  # the step scenario with gp_residual (online's estimator keys dropped)
    scenario.write_text(Scenario.from_file(STEP).with_overrides(
        ground={"compensation": "gp_residual", "estimator.budget": 0}).to_yaml())
    assert main([str(scenario)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "estimator.budget must be an integer >= 1" in err[0]
    assert main([str(STEP), "--mode", "model_predictor"]) == 0


def test_another_compensation_drops_the_old_methods_estimator_keys():
    """estimator.* keys are the scenario's method's own; the same method keeps them, another starts at its defaults."""
    step = Scenario.from_file(STEP)  # online, with the LS-SVR's settings
    assert step.ground["compensation"] == "online" and step.ground["estimator.budget"] == 3000
    assert step.with_overrides(ground={"compensation": "online"}).ground["estimator.budget"] == 3000
    linear = step.with_overrides(ground={"compensation": "linear"}).ground
    assert not [k for k in linear if k.startswith("estimator.")]
    assert linear["learner.episode_length"] == step.ground["learner.episode_length"]  # the station's own stays
    gp = step.with_overrides(ground={"compensation": "gp_residual", "estimator.budget": 5}).ground
    assert {k: v for k, v in gp.items() if k.startswith("estimator.")} == {"estimator.budget": 5}
