"""The in-process closed loop against its specification."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from netuav_sim.scenario import Scenario
from netuav_sim.simulator import Simulator

STEP = Path(__file__).resolve().parents[1] / "config" / "step.yaml"
NO_DELAY = {"uplink.delay.type": "constant", "uplink.delay.value": 0.0,
            "downlink.delay.type": "constant", "downlink.delay.value": 0.0}


def _scenario(**overrides) -> Scenario:
    return Scenario.from_file(STEP).with_overrides(**overrides)


def test_no_delay_closed_loop_reaches_step_reference():
    """Tracking their smoothed references (the default), both profiles reach the step at zero delay."""
    sim = Simulator(_scenario(relay=NO_DELAY, ground={"compensation": "none"}))
    result = sim.run_episode(30.0)
    # The reference (2, -2) is in the stored series, independent of the MPC.
    assert np.allclose(result.reference[-1], [2.0, -2.0])
    final = np.linalg.norm(result.positions[-1, :, :2] - np.array([2.0, -2.0]), axis=1)
    assert np.all(final < 0.05), final
    # With no delay the first sequence arrives at once: no failsafe after tick 0.
    assert not result.failsafe[1:].any()
    assert np.all(np.abs(result.applied_inputs) <= 1.0 + 1e-6)


def test_paper_delays_linear_compensation_settles_within_0_2_m():
    sim = Simulator(_scenario(ground={"compensation": "linear"}))
    result = sim.run_episode(60.0)
    assert np.all(result.final_distance() < 0.2), result.final_distance()
    # The realized delays follow the configured N(mean, variance 0.2).
    for delays, mean in ((result.uplink_delays, 0.7), (result.downlink_delays, 2.5)):
        sample = np.concatenate(delays)
        assert abs(sample.mean() - mean) < 5 * np.sqrt(0.2 / sample.size) + 0.01
        assert abs(sample.std() - np.sqrt(0.2)) < 0.06


def test_same_seed_same_run_and_other_seed_differs():
    def run(seed: int):
        return Simulator(_scenario(shared={"seed": seed})).run_episode(8.0)

    a, b, c = run(3), run(3), run(4)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.applied_inputs, b.applied_inputs)
    assert not np.array_equal(np.concatenate(a.downlink_delays), np.concatenate(c.downlink_delays))


def test_uplink_delay_selects_later_buffer_elements():
    relay = dict(NO_DELAY, **{"uplink.delay.value": 0.5})
    result = Simulator(_scenario(relay=relay, ground={"compensation": "none"})).run_episode(5.0)
    # tau_u = 0.5 s at 10 Hz: element round(5) + 1 = 6 once sequences flow.
    used = result.buffer_index[10:]
    assert np.all(used == 6), np.unique(used)


def test_invalid_scenario_is_rejected_before_running(tmp_path):
    with pytest.raises(ValueError, match="compensation"):
        Simulator(_scenario(ground={"compensation": "magic"}))
    with pytest.raises(ValueError, match="std"):
        Simulator(_scenario(relay={"uplink.delay.type": "gaussian", "uplink.delay.mean": 0.7,
                                   "uplink.delay.std": -0.1}))
    with pytest.raises(ValueError, match="not found"):
        Scenario.from_file(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("/ground_station:\n  ros__parameters:\n    mpc: {horizon: 0}\n")
    with pytest.raises(ValueError, match="horizon"):
        Simulator(Scenario.from_file(bad))
    with pytest.raises(ValueError, match="control_period differs between ground"):
        Simulator(_scenario(vehicle={"control_period": 0.05}))


def test_oracle_estimates_and_ages():
    """Oracle estimates are the true planner states (the references, by default) from the first tick; ages recorded."""
    result = Simulator(_scenario(ground={"compensation": "oracle"})).run_episode(20.0)
    started = np.isfinite(result.estimates[:, 0, 0])
    assert started.all()  # the station plans from the known start, before the first delayed observation
    np.testing.assert_allclose(result.estimates, result.references, atol=1e-12)
    assert np.abs(result.references - result.positions[:, :, :2]).max() > 0.01  # not the positions
    ages = result.observation_ages()
    # Keep-newest under N(2.5, 0.2) per packet: the observation used is younger than the packets' mean delay.
    assert ages.size == 2 * started.sum() and 1.5 < ages.mean() < np.concatenate(result.downlink_delays).mean()


def test_tracking_and_wind_reach_the_vehicles():
    """Mismatched vehicles lag more than smoothed ones; a gusty wind moves the fleet, the same way for the same seed."""
    smoothed = Simulator(_scenario(relay=NO_DELAY)).run_episode(10.0)
    mismatched = Simulator(_scenario(relay=NO_DELAY, vehicle={"tracking": "mismatched"})).run_episode(10.0)
    assert mismatched.tracking_error() > smoothed.tracking_error() + 0.01
    hold = {"compensation": "none", "reference.type": "step", "reference.target": [0.0, 0.0]}
    calm = Simulator(_scenario(relay=NO_DELAY, ground=hold)).run_episode(5.0)
    wind = {"wind.mean": [1.0, 0.0], "wind.gust_std": 1.0}
    windy = Simulator(_scenario(relay=NO_DELAY, ground=hold, vehicle=wind)).run_episode(5.0)
    again = Simulator(_scenario(relay=NO_DELAY, ground=hold, vehicle=wind)).run_episode(5.0)
    assert np.abs(windy.positions - calm.positions).max() > 0.01  # the hold point is disturbed
    np.testing.assert_array_equal(windy.positions, again.positions)  # gusts seeded from the scenario


def test_planner_state_position_feeds_back_the_positions():
    """With ``planner_state: position`` the oracle is handed, and estimates, the measured positions."""
    result = Simulator(_scenario(ground={"compensation": "oracle", "planner_state": "position"})).run_episode(3.0)
    np.testing.assert_allclose(result.estimates, result.positions[:, :, :2], atol=1e-12)
    assert result.planner_tracking_error() == pytest.approx(result.tracking_error(), abs=1e-12)
