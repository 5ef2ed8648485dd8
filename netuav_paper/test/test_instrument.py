"""The instrument's bound: the oracle is the run without downlink delay, and delays are paired across links."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from netuav_paper.config import ExperimentConfig
from netuav_paper.scenarios import base_scenario
from netuav_sim.simulator import EpisodeResult, Simulator

CONFIG = replace(ExperimentConfig.quick(1), uplink_mean_s=0.7, downlink_mean_s=2.5)
DURATION_S = 20.0


def _run(mode: str, config: ExperimentConfig):
    return Simulator(base_scenario(3, "waypoints", mode, config)).run_episode(DURATION_S)


@pytest.mark.parametrize("planner_state", ["reference", "position"])
def test_oracle_equals_the_run_without_downlink_delay(planner_state):
    """Handed the true planner state, the oracle plans exactly as any method does when the downlink is instant.

    The control is linear compensation with a zero downlink delay on the same seed (its observation is then
    the state itself, and gamma is empty); the uplink delays are the same draws in both runs.
    """
    config = replace(CONFIG, planner_state=planner_state)
    oracle = _run("oracle", config)
    instant = _run("linear", replace(config, downlink_mean_s=0.0))
    assert oracle.uplink_delays == instant.uplink_delays
    assert max(oracle.downlink_delays[0]) > 1.0  # the oracle's downlink was really delayed
    for field in ("positions", "references", "applied_inputs", "estimates"):
        assert np.max(np.abs(getattr(oracle, field) - getattr(instant, field))) <= 1e-9, field
    # And it is a different run from linear compensation under the same delayed downlink.
    delayed = _run("linear", config)
    assert np.max(np.abs(delayed.references - oracle.references)) > 1e-3


def test_every_mode_plans_from_the_start():
    """No mode waits for the first delayed packet: each plans from tick 0, from the known start state."""
    for mode in ("none", "linear", "oracle"):
        result = _run(mode, CONFIG)
        assert np.all(np.isfinite(result.estimates[0])), mode
        assert result.mpc_status[0] != "waiting", mode


def test_uplink_draws_do_not_depend_on_the_downlink():
    """Common random numbers: a seed's uplink delays are the same whatever the downlink's parameters."""
    a = _run("linear", replace(CONFIG, downlink_mean_s=1.5))
    b = _run("linear", replace(CONFIG, downlink_mean_s=3.0))
    assert a.uplink_delays == b.uplink_delays
    assert a.downlink_delays != b.downlink_delays


def test_planner_state_selects_what_is_estimated():
    """With planner_state reference the estimates track x*, with position the measured position."""
    for planner_state in ("reference", "position"):
        result = _run("oracle", replace(CONFIG, planner_state=planner_state))
        truth = result.references if planner_state == "reference" else result.positions[:, :, :2]
        assert np.array_equal(result.estimates, truth), planner_state
    # The two quantities differ in flight (the vehicles track x* with a small error), so the test can fail.
    assert np.max(np.abs(result.references - result.positions[:, :, :2])) > 1e-3


def test_vehicles_and_ground_station_must_agree_on_the_start():
    """initial_positions set only for the vehicles would have the ground station plan from (0, 0): refused."""
    scenario = base_scenario(1, "waypoints", "linear", CONFIG)
    scenario.shared.pop("initial_positions")
    moved = scenario.with_overrides(vehicle={"initial_positions": [0.5, -0.5, 0.0, 0.0]})
    with pytest.raises(ValueError, match="initial_positions"):
        Simulator(moved)


def test_estimate_lead_is_zero_for_the_oracle_and_negative_for_a_stale_observation():
    """The lead along the motion: the oracle's estimate is the state (0); no compensation's trails it."""
    assert _run("oracle", CONFIG).estimate_lead() == 0.0
    stale = _run("none", CONFIG)
    # The stale observation is the state about 2 s ago: behind it by roughly speed x age along the motion.
    assert stale.estimate_lead() < -0.05


def _hand_made(states: np.ndarray, estimates: np.ndarray) -> EpisodeResult:
    """An episode of one UAV at 10 Hz from its planner states and estimates alone (the lead needs no more)."""
    k = states.shape[0]
    return EpisodeResult(times=np.arange(k) * 0.1, reference=np.zeros((k, 2)), positions=np.zeros((k, 1, 3)),
                         estimates=estimates[:, None, :], applied_inputs=np.zeros((k, 1, 2)),
                         buffer_index=np.ones((k, 1)), failsafe=np.zeros((k, 1), bool), solve_time_s=np.zeros(k),
                         mpc_status=["solved"] * k, learner_samples=np.zeros(k), observation_age_s=np.zeros((k, 1)),
                         uplink_delays=[[]], downlink_delays=[[]], references=states[:, None, :])


def test_estimate_lead_by_phase_against_a_hand_made_motion():
    """x moves along +x at speed t up to 3.05 s, then 6.1 - t (the peak between two ticks, so every tick
    clearly speeds up or slows down); the estimate is 2 cm behind while it speeds up and 1 cm ahead while it
    slows down: the phases give -0.02 and +0.01 m, all of them something between."""
    t = np.arange(61) * 0.1
    peak = 3.05
    x = np.where(t <= peak, 0.5 * t**2, peak**2 - 0.5 * (2 * peak - t) ** 2)
    states = np.column_stack([x, np.zeros_like(x)])
    offset = np.where(t < peak, -0.02, 0.01)
    result = _hand_made(states, states + np.column_stack([offset, np.zeros_like(x)]))
    assert result.estimate_lead(phase="accelerating") == pytest.approx(-0.02)
    assert result.estimate_lead(phase="decelerating") == pytest.approx(0.01)
    assert -0.02 < result.estimate_lead() < 0.01
    with pytest.raises(ValueError, match="phase"):
        result.estimate_lead(phase="cruising")
