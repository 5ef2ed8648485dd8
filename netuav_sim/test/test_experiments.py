"""Metrics of the reproduce experiments against hand-made series."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netuav_sim.experiments import (
    ExperimentConfig,
    base_scenario,
    gaussian_delay,
    make_tasks,
    mean_std,
    overshoot,
    recovery_iterations,
    run_task,
    settling_time,
    summarize,
)
from netuav_sim.reproduce import ProgressBar, parse_args


def test_settling_time_is_first_time_after_which_it_stays_inside():
    t = np.arange(10) * 0.5
    d = np.array([3.0, 2.0, 0.05, 0.3, 0.09, 0.08, 0.1, 0.02, 0.01, 0.0])
    # Last sample outside 0.1 is index 3 (0.3); index 6 (0.1) is inside (<=).
    assert settling_time(t, d, 0.1) == pytest.approx(2.0)
    assert settling_time(t, np.zeros(10), 0.1) == 0.0
    assert math.isnan(settling_time(t, np.r_[np.zeros(9), 1.0], 0.1))
    assert math.isnan(settling_time(t, np.r_[np.zeros(9), np.nan], 0.1))
    with pytest.raises(ValueError):
        settling_time(t, d[:5], 0.1)


def test_overshoot_projects_past_the_target_along_the_step():
    start, target = (0.0, 0.0), (2.0, -2.0)
    u = np.array([1.0, -1.0]) / math.sqrt(2)
    xy = np.zeros((4, 2, 2))
    xy[1, 0] = np.array(target) + 0.3 * u  # UAV 1 passes 0.3 m beyond
    xy[2, 1] = np.array(target) + 0.5 * u + 0.4 * np.array([1.0, 1.0]) / math.sqrt(2)  # sideways part ignored
    xy[3, 0] = np.array(target) - 0.2 * u
    assert overshoot(xy, start, target) == pytest.approx(0.5)
    assert overshoot(np.zeros((3, 2)), start, target) == 0.0
    with pytest.raises(ValueError):
        overshoot(xy, target, target)


def test_recovery_counts_post_switch_iterations_above_the_pre_switch_level():
    errors = [0.9, 0.5, 0.42, 0.40, 0.41, 0.8, 0.6, 0.45, 0.39, 0.38]
    count, ok, level = recovery_iterations(errors, switch_index=5, window=3)
    assert level == pytest.approx(0.42) and ok and count == 3
    count, ok, _ = recovery_iterations([0.5, 0.5, 0.4, 0.9, 0.9], switch_index=3, window=2)
    assert (count, ok) == (2, False)  # censored at the post-switch iterations
    assert recovery_iterations([0.5, 0.4, 0.3], 2, 1)[:2] == (0, True)
    with pytest.raises(ValueError):
        recovery_iterations([0.1, 0.2], 2, 1)


def test_mean_std_uses_sample_std():
    assert mean_std([1.0, 2.0, 3.0]) == {"mean": 2.0, "std": 1.0, "n": 3}
    assert mean_std([4.0]) == {"mean": 4.0, "std": 0.0, "n": 1}
    with pytest.raises(ValueError):
        mean_std([])


def test_scenarios_follow_the_paper():
    assert gaussian_delay("uplink", 0.0, 0.2) == {"uplink.delay.type": "constant", "uplink.delay.value": 0.0}
    assert gaussian_delay("downlink", 2.5, 0.2)["downlink.delay.variance"] == 0.2
    s = base_scenario(7, "waypoints", "batch")
    assert s.shared["seed"] == 7 and s.ground["compensation"] == "batch"
    assert s.ground["mpc.q_weight"] == 2.0 and s.ground["mpc.r_weight"] == 10.0 and s.ground["mpc.horizon"] == 20
    assert s.relay["uplink.delay.mean"] == 0.7 and s.relay["downlink.delay.mean"] == 2.5
    with pytest.raises(ValueError):
        base_scenario(1, "circle")


def test_tasks_cover_every_experiment_seed_and_variant():
    config = ExperimentConfig.quick(3)
    tasks = make_tasks(config)
    assert len(tasks) == 3 * (4 + 4 + 2 + 1)
    assert {(t.experiment, t.variant) for t in tasks} >= {("fig1", "0"), ("fig1", "1.5"), ("fig2", "online"),
                                                        ("fig3", "batch"), ("fig4", "online")}
    assert tasks[0].cost() >= tasks[-1].cost()


def test_tiny_run_is_deterministic_and_summarizes():
    config = ExperimentConfig.quick(1)
    from dataclasses import replace

    config = replace(config, fig3_duration_s=6.0, fig3_iterations=2, budget=20)
    tasks = [t for t in make_tasks(config, ("fig3",))]
    a = [run_task(t) for t in tasks]
    b = [run_task(t) for t in tasks]
    for x, y in zip(a, b):
        assert x["train_error_m"] == y["train_error_m"]
        assert x["test_tracking_error_m"] == y["test_tracking_error_m"]
    online = next(r for r in a if r["variant"] == "online")
    assert online["final_train_samples"] <= 20
    summary = summarize(a, config)
    assert summary["fig3.test_tracking_error_m.online"]["n"] == 1
    assert "fig3.train_error_m.batch.iter_02" in summary


def test_progress_bar_and_arguments():
    import io

    stream = io.StringIO()
    bar = ProgressBar(4, stream, width=10)
    bar.update("fig2 online seed 3")
    assert stream.getvalue().startswith("[##--------] 1/4 fig2 online seed 3")
    args = parse_args(["--quick", "--seeds", "3", "--out", "x"])
    assert args.quick and args.seeds == 3 and str(args.out) == "x"
    with pytest.raises(SystemExit):
        parse_args(["--only", "fig7"])
