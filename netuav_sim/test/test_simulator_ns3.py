"""The in-process simulator with ns-3 links (ns3_step.yaml), and the packet sizes it injects."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from netuav_sim.scenario import Scenario
from netuav_sim.simulator import Simulator
from netuav_sim.wire_size import control_sequence_size, uav_state_size

CONFIG = Path(__file__).resolve().parents[1] / "config" / "ns3_step.yaml"


def test_wire_sizes_match_rclpy_serialization() -> None:
    """The sizes come from mcap's serializer; rclpy's (the graph's) is the oracle.

    Fast DDS sends the payload padded to a multiple of 4 bytes (a raw subscription,
    the relay's, receives a 168-byte UavState where serialize_message gives 165), so
    the oracle is rclpy's size rounded up to 4; the lockstep equivalence test
    (tests/test_lockstep.py) checks the sizes end to end through ns-3.
    """
    from rclpy.serialization import serialize_message

    from netuav_msgs.msg import ControlSequence, UavState

    def on_wire(msg: object) -> int:
        return -(-len(serialize_message(msg)) // 4) * 4

    state = UavState()
    state.header.frame_id = "world"
    assert uav_state_size() == on_wire(state) == 168
    for inputs, refs in ((20, 20), (5, 20), (1, 1)):
        msg = ControlSequence()
        msg.header.frame_id = "world"
        msg.inputs_x = msg.inputs_y = [0.5] * inputs
        msg.reference_x = msg.reference_y = [1.5] * refs
        assert control_sequence_size(inputs, refs) == on_wire(msg)


def _episode(ground_x: float = -30.0, seed: int = 1, duration: float = 10.0):
    scenario = Scenario.from_file(CONFIG).with_overrides(
        shared={"seed": seed}, relay={"ns3.ground_position": [ground_x, 0.0, 1.5]})
    return Simulator(scenario).run_episode(duration)


def test_ns3_step_runs_deterministically_with_millisecond_delays() -> None:
    a, b = _episode(), _episode()
    for q in range(2):
        assert a.uplink_delays[q] == b.uplink_delays[q] and a.downlink_delays[q] == b.downlink_delays[q]
    assert np.array_equal(a.positions, b.positions)
    delays = np.concatenate(a.uplink_delays + a.downlink_delays)
    # 10 s at 10 Hz, 2 UAVs, both directions; a little loss at 30 m.
    assert 300 < len(delays) <= 400
    assert 0.0 < delays.min() and np.median(delays) < 0.01
    c = _episode(seed=2)
    assert c.downlink_delays[0] != a.downlink_delays[0]
    # The loop closes over the channel: both UAVs head for (2, -2).
    assert np.all(np.linalg.norm(a.positions[-1, :, :2] - [2.0, -2.0], axis=1) < 2.0)


def test_ns3_link_delivers_less_from_farther_away() -> None:
    near, far = _episode(-20.0), _episode(-60.0)
    count = lambda r: sum(len(d) for d in r.uplink_delays + r.downlink_delays)  # noqa: E731
    assert count(far) < 0.9 * count(near)
    mean = lambda r: float(np.mean(np.concatenate(r.uplink_delays + r.downlink_delays)))  # noqa: E731
    assert mean(far) > mean(near)


def test_mixed_links_only_ns3_ones_use_the_channel() -> None:
    """A Gaussian downlink beside an ns-3 uplink keeps its drawn delays."""
    scenario = Scenario.from_file(CONFIG).with_overrides(
        relay={"downlink.delay.type": "constant", "downlink.delay.value": 0.3})
    r = Simulator(scenario).run_episode(3.0)
    assert all(d == pytest.approx(0.3) for d in r.downlink_delays[0])
    assert r.uplink_delays[0] and max(r.uplink_delays[0]) < 0.1

