"""Metrics of the reproduce experiments against hand-made series."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from netuav_paper.config import ExperimentConfig, extra_methods
from netuav_paper.metrics import back_under_level, overshoot, recovery_iterations, settling_time
from netuav_paper.reproduce import ProgressBar, parse_args
from netuav_paper.runners import make_tasks, run_task
from netuav_paper.scenarios import base_scenario, gaussian_delay
from netuav_paper.statistics import gap_closed, mean_ci, mean_std
from netuav_paper.summary import summarize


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


def test_recovery_iterations():
    """Recovery counts post switch iterations above the pre switch level."""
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
    # per seed: fig1 2 delays x 2 (default and mismatched vehicles), fig2 5 modes + 2 feature variants + the
    # run without delay, fig3 4 modes, both also every other installed method; fig4 2 variants, ages 2 link
    # orders; map 2 planner states x 3 vehicles x 1 delay on the first map_seeds (2) seeds; profiles once; no
    # ns-3 cells in a quick run.
    extra = extra_methods()
    assert {"model_predictor", "gp_residual"} <= set(extra) and not set(extra) & {"linear", "online", "oracle"}
    assert len(tasks) == 3 * (4 + 8 + len(extra) + 4 + len(extra) + 2 + 2) + 2 * 6 + 2
    assert {(t.experiment, t.variant) for t in tasks} >= {
        ("fig1", "0"), ("fig1", "1"), ("fig1", "mismatched1"), ("fig2", "online"), ("fig2", "oracle"),
        ("fig2", "nodelay"),
        ("fig2", "online_extended"), ("fig2", "gp_residual"), ("fig3", "model_predictor"),
        ("fig3", "batch"), ("fig3", "oracle"), ("fig4", "online"), ("fig4", "linear"),
        ("map", "reference/crazyflie_sluggish/1"), ("map", "position/mismatched/1"), ("ages", "fifo"),
        ("profiles", "crazyflie_agile")}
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


def test_mean_ci_is_the_student_t_interval():
    values = [1.0, 2.0, 4.0, 5.0]
    stat = mean_ci(values)
    # Closed form: mean 3, sample std sqrt(10/3), t(0.975, 3) = 3.182446305284263.
    half = 3.182446305284263 * math.sqrt(10 / 3) / 2
    assert stat["mean"] == 3.0 and stat["n"] == 4
    assert stat["ci95"] == pytest.approx([3.0 - half, 3.0 + half])
    undefined = mean_ci([1.0, math.nan, 3.0])
    assert undefined["n"] == 2 and undefined["n_undefined"] == 1 and undefined["mean"] == 2.0
    assert mean_ci([0.5])["ci95"] == [0.5, 0.5]


def test_gap_closed_bounds():
    """Gap closed is zero for linear one for the oracle and undefined without a gap."""
    assert gap_closed(0.5, 0.5, 0.3) == 0.0
    assert gap_closed(0.5, 0.3, 0.3) == 1.0
    assert gap_closed(0.5, 0.45, 0.3) == pytest.approx(0.25)
    assert gap_closed(0.5, 0.6, 0.3) == pytest.approx(-0.5)  # worse than linear
    assert math.isnan(gap_closed(0.5, 0.5, 0.4995))  # under 1 mm: nothing to close


def test_back_under_level_needs_to_stay_under():
    errors = [0.3, 0.3, 0.5, 0.38, 0.45, 0.39, 0.35]  # switch at index 2
    assert back_under_level(errors, 2) == (3, True)  # from post-switch iteration 3 on it stays under 0.4
    assert back_under_level([0.3, 0.35, 0.3], 1) == (0, True)
    assert back_under_level([0.3, 0.39, 0.41], 1) == (2, False)  # censored: the last one is above


def test_online_pair_by_pair_and_the_map_are_deterministic():
    from dataclasses import replace

    config = replace(ExperimentConfig.quick(1), fig2_duration_s=8.0, fig2_train_episodes=1, map_duration_s=6.0,
                     budget=20)
    tasks = [t for t in make_tasks(config, ("fig2", "map")) if t.variant in ("online", "reference/crazyflie_agile/1")
             and t.seed == 1]
    assert len(tasks) == 2
    first, second = [run_task(t) for t in tasks], [run_task(t) for t in tasks]
    for a, b in zip(first, second, strict=True):
        for timing in ("wall_s", "learner_update_s", "episode_update_s", "step_ms"):  # wall-clock, not results
            a.pop(timing, None), b.pop(timing, None)
        assert json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


def test_fig3_online_is_fig4s_reference_learner():
    """Fig. 4's learner trained at the post-switch delay only, run on its own, is Fig. 3's online run."""
    from dataclasses import replace

    from netuav_netem.relay_config import relay_config_from_parameters
    from netuav_paper.config import fig4_reference_is_fig3
    from netuav_paper.protocol import run_test_episode, train
    from netuav_paper.runners import run_fig3
    from netuav_sim.simulator import Simulator

    config = replace(ExperimentConfig.quick(1), fig3_duration_s=6.0, fig4_duration_s=6.0, fig3_iterations=3,
                     fig4_iterations_before=2, fig4_iterations_after=1, budget=20)
    assert fig4_reference_is_fig3(config)
    assert not fig4_reference_is_fig3(replace(config, fig3_iterations=4))
    fig3 = run_fig3(1, "online", config)
    # The reference as its own run: Fig. 4's episodes, the delay set to the post-switch one before each.
    after = base_scenario(1, "step", "online", replace(config, downlink_mean_s=config.fig4_means_s[1]))
    before = base_scenario(1, "step", "online", replace(config, downlink_mean_s=config.fig4_means_s[0]))
    sim = Simulator(after)
    relay_after = relay_config_from_parameters(after.node_parameters("relay"))

    def set_delay(s: Simulator, i: int) -> None:
        s.relay_config = relay_after

    training = train(sim, 3, config.fig4_duration_s, set_delay)
    assert training["train_error_m"] == fig3["train_error_m"]
    sim.relay_config = relay_config_from_parameters(before.node_parameters("relay"))
    episode = run_test_episode(sim, config.fig4_duration_s, config)
    assert episode.tracking_error() == fig3["test_tracking_error_m.delay_1.5"]
    sim.relay_config = relay_after
    episode = run_test_episode(sim, config.fig4_duration_s, config)
    assert episode.tracking_error() == fig3["test_tracking_error_m.delay_2.5"]
    summary = summarize([{**fig3, "experiment": "fig3", "seed": 1, "variant": "online"},
                         {**run_task(next(t for t in make_tasks(config, ("fig4",)) if t.variant == "online"))}],
                        config)
    assert summary["fig4.train_error_m.online_2.5.iter_03"]["mean"] == fig3["train_error_m"][2]
    assert "fig4.paired_online_minus_reference_m.iter_03" in summary


def test_every_installed_method_runs_the_harness_with_its_costs():
    """A baseline that does not learn is only tested in Fig. 3; Fig. 2 records cost, samples and fallbacks."""
    from dataclasses import replace

    from netuav_paper.runners import run_fig2, run_fig3

    config = replace(ExperimentConfig.quick(1), fig2_duration_s=6.0, fig2_train_episodes=1, fig3_duration_s=5.0,
                     fig3_iterations=2, budget=20)
    predictor = run_fig3(1, "model_predictor", config)
    assert predictor["train_error_m"] == [] and predictor["final_train_samples"] == 0
    gp = run_fig3(1, "gp_residual", config)
    assert len(gp["train_error_m"]) == 2 and gp["final_train_samples"] > 0
    rows = {m: run_fig2(1, m, config) for m in ("linear", "gp_residual")}
    assert rows["linear"]["samples_kept"] == 0 and rows["gp_residual"]["samples_kept"] > 0
    for row in rows.values():
        assert 0.0 < row["step_ms"] < 1e3 and row["fallbacks"] == 0
    summary = summarize([{**r, "experiment": "fig2", "seed": 1, "variant": m} for m, r in rows.items()], config)
    assert summary["fig2.samples_kept.gp_residual"]["mean"] == rows["gp_residual"]["samples_kept"]
    assert summary["fig2.step_ms.linear"]["mean"] == rows["linear"]["step_ms"]
