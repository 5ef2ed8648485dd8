"""check_scenario lists the installed compensation methods and validates a method's own parameters."""

from __future__ import annotations

from pathlib import Path

from netuav_ground.estimators import BUILTIN_ESTIMATORS
from netuav_sim.scenario_check import main

STEP = Path(__file__).resolve().parents[1] / "config" / "step.yaml"


def test_lists_every_installed_method_with_its_origin(capsys):
    assert main(["--list-estimators"]) == 0
    rows = [line.split("\t") for line in capsys.readouterr().out.splitlines()]
    assert [name for name, _ in rows][:len(BUILTIN_ESTIMATORS)] == list(BUILTIN_ESTIMATORS)
    assert all(where == "shipped" for _, where in rows[:len(BUILTIN_ESTIMATORS)])
    assert all(where.startswith("plugin ") for _, where in rows[len(BUILTIN_ESTIMATORS):])


def test_a_method_parameter_out_of_range_is_one_line_naming_it(tmp_path, capsys):
    scenario = tmp_path / "gp.yaml"
    scenario.write_text(STEP.read_text().replace("    compensation: online\n",
                                                 "    compensation: gp_residual\n    estimator:\n      budget: 0\n"))
    assert main([str(scenario)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "estimator.budget must be an integer >= 1" in err[0]
    assert main([str(STEP), "--mode", "model_predictor"]) == 0
