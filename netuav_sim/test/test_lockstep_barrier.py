"""The lockstep clock's bookkeeping (ROS-free) and the seeds a lockstep run shares with the simulator."""

from __future__ import annotations

from pathlib import Path

import pytest

from netuav_common.lockstep import Phase, episode_seed
from netuav_sim.lockstep_barrier import ROLE_GROUND, ROLE_RELAY, ROLE_VEHICLES, Barrier, TickCost
from netuav_sim.lockstep_clock import clock_config_from_parameters
from netuav_sim.scenario import Scenario
from netuav_sim.simulator import Simulator

STEP = Path(__file__).resolve().parents[1] / "config" / "step.yaml"


def _full(barrier: Barrier, readers: int = 1) -> None:
    barrier.hello("/delay_relay", ROLE_RELAY, (1, 2, 3), readers)
    barrier.hello("/ground_station", ROLE_GROUND, (1, 2, 3), readers)
    barrier.hello("/uav1/vehicle", ROLE_VEHICLES, (1,), readers)
    barrier.hello("/fleet", ROLE_VEHICLES, (2, 3), readers)


def test_the_run_starts_when_every_role_and_uav_is_there() -> None:
    barrier = Barrier(3)
    assert barrier.missing() == "the relay and the ground station and the vehicle(s) of uav1, uav2, uav3"
    barrier.hello("/uav1/vehicle", ROLE_VEHICLES, (1,))
    barrier.hello("/delay_relay", ROLE_RELAY, (1, 2, 3))
    assert barrier.missing() == "the ground station and the vehicle(s) of uav2, uav3"
    _full(barrier)
    assert barrier.missing() is None
    with pytest.raises(ValueError, match="unknown lockstep role"):
        barrier.hello("/x", 7, ())


def test_an_observer_holds_the_start_until_it_has_verified_everyone() -> None:
    barrier = Barrier(3, observers=("/recorder",))
    _full(barrier, readers=2)
    assert barrier.missing() == "/recorder to record the participants"
    barrier.observed("/recorder", ["/delay_relay", "/fleet"])
    assert barrier.missing() == "/recorder to record /ground_station, /uav1/vehicle"
    barrier.observed("/someone_else", [])  # not an observer of this run: ignored
    barrier.observed("/recorder", ["/delay_relay", "/fleet", "/ground_station", "/uav1/vehicle"])
    assert barrier.missing() is None


def test_the_start_waits_until_every_loop_writer_has_matched_the_next_node_and_every_recorder() -> None:
    """A writer whose only matched reader is the recorder would drop what it sends the next node."""
    barrier = Barrier(3, observers=("/recorder",))
    _full(barrier, readers=2)
    barrier.hello("/delay_relay", ROLE_RELAY, (1, 2, 3), 1)  # its /uav1/control: the recorder only, so far
    barrier.observed("/recorder", ["/delay_relay", "/fleet", "/ground_station", "/uav1/vehicle"])
    assert barrier.missing() == "the readers of /delay_relay to match (2 per loop topic)"
    barrier.hello("/delay_relay", ROLE_RELAY, (1, 2, 3), 2)  # a later hello: the vehicle matched too
    assert barrier.missing() is None


def test_a_phase_waits_for_every_participant_of_its_role_and_passes_on_what_they_sent() -> None:
    barrier = Barrier(3)
    _full(barrier)
    barrier.begin(4, 0)  # STATES
    assert barrier.phase is Phase.STATES and barrier.waiting_for() == ["/fleet", "/uav1/vehicle"]
    assert not barrier.ack("/fleet", 4, Phase.STATES, [3, 2], 0.002)
    assert not barrier.ack("/fleet", 4, Phase.STATES, [3, 2], 0.002)  # twice: still waiting for uav1
    assert not barrier.ack("/uav1/vehicle", 3, Phase.STATES, [1], 0.001)  # an old tick's
    assert not barrier.ack("/delay_relay", 4, Phase.STATES, [], 0.0)  # not its phase
    assert barrier.ack("/uav1/vehicle", 4, Phase.STATES, [1], 0.001)
    assert barrier.expect() == [1, 2, 3]  # the vehicles' UAVs, sorted
    barrier.begin(4, 1)  # DOWNLINK
    assert barrier.waiting_for() == ["/delay_relay"]
    assert barrier.ack("/delay_relay", 4, Phase.DOWNLINK, [2, 1, 2], 0.004)
    assert barrier.expect() == [2, 1, 2]  # the relay's release order, kept
    assert barrier.tick_work_s == {"STATES": 0.002, "DOWNLINK": 0.004}


def test_the_barrier_cost_is_the_tick_minus_the_work() -> None:
    cost = TickCost()
    cost.add(0.010, {"STATES": 0.002, "PLANS": 0.005})
    cost.add(0.020, {"STATES": 0.004, "PLANS": 0.006})
    assert cost.barrier_s == pytest.approx([0.003, 0.010])
    assert cost.median_barrier_ms() == pytest.approx(6.5)
    assert cost.phase_work_ms() == pytest.approx({"STATES": 3.0, "PLANS": 5.5})


def test_the_clock_refuses_a_run_shorter_than_a_tick() -> None:
    from netuav_common.errors import ConfigError
    from netuav_common.param_specs import defaults_of
    from netuav_sim.lockstep_clock import CLOCK_PARAMETERS

    params = defaults_of(CLOCK_PARAMETERS)
    assert clock_config_from_parameters({**params, "duration": 1.0}).ticks == 10
    assert clock_config_from_parameters(params).observers == ()  # [''] is none
    with pytest.raises(ConfigError, match="less than one control period"):
        clock_config_from_parameters({**params, "duration": 0.04})


def test_the_episode_seed_is_the_simulators() -> None:
    """A lockstep relay and vehicles draw from the simulator's episode seed: its own draw is the oracle."""
    for seed in (0, 1, 12345):
        simulator = Simulator(Scenario.from_file(STEP).with_overrides(shared={"seed": seed}))
        assert episode_seed(seed) == simulator._episode_seed()
        simulator.episode = 3
        assert episode_seed(seed, 3) == simulator._episode_seed()
