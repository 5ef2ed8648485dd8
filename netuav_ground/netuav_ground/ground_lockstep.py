"""The ground station's lockstep participant: phase ``PLANS`` of every tick.

The command lists the observations the relay released in the tick, one UAV
id per message in release order. Once they (and, for the oracle, every UAV's
ground truth stamped ``t_k``) have arrived, they are offered to the core in
that order, as the in-process simulator hands them over, and the control
step runs at ``t_k = k T``; the acknowledgement lists the UAVs a plan went
to, in publishing order (the relay waits for exactly those).
"""

from __future__ import annotations

from collections import Counter, deque
from typing import Any, Protocol

import numpy as np

from netuav_common.ros.lockstep import LockstepParticipant, matched
from netuav_common.stamps import stamp_ns
from netuav_msgs.msg import LockstepAck, LockstepCommand

from .ground_config import GroundConfig
from .ground_core import GroundStationCore

__all__ = ["GroundLockstep", "LockstepStation"]


class LockstepStation(Protocol):
    """What the participant needs of the station (:class:`~netuav_ground.ground_station_node.GroundStation` has it)."""

    node: Any
    config: GroundConfig
    core: GroundStationCore
    arrived: list[deque[Any]]  # per UAV, states received and not yet offered
    truth_arrived: list[dict[int, np.ndarray]]
    on_arrival: Any
    control_pubs: list[Any]
    state_subs: list[Any]
    truth_subs: list[Any]

    def take_truth(self, stamp: int) -> bool: ...

    def take_state(self, q: int, msg: Any, now_s: float) -> None: ...

    def control_step(self, now: float) -> list[int]: ...


class GroundLockstep:
    """Runs ``station``'s control steps in the lockstep clock's ticks."""

    def __init__(self, station: LockstepStation) -> None:
        self.station = station
        n = station.config.n_uav
        self.participant = LockstepParticipant(station.node, LockstepAck.ROLE_GROUND, range(1, n + 1), self.run,
                                               self.ready, lambda: station.control_pubs)
        station.on_arrival = self.participant.poke
        # The simulator's episode starts from the known start states (Simulator.run_episode).
        station.core.reset_observations(from_start=True)

    def ready(self) -> str | None:
        """Every state (and the oracle's truth) topic has a writer."""
        s = self.station
        return matched(subscriptions=[*s.state_subs, *s.truth_subs])

    def run(self, command: LockstepCommand) -> list[int] | None:
        """Phase ``PLANS`` (the participant hands this role no other)."""
        s = self.station
        expected = Counter(command.expect_uav_ids)
        if any(len(s.arrived[u - 1]) < n for u, n in expected.items()):
            return None  # a released observation is still on its way
        if s.core.needs_truth and not s.take_truth(stamp_ns(command.stamp)):
            return None  # the oracle's truth of this tick is still on its way
        t = command.time
        for uav in command.expect_uav_ids:
            s.take_state(uav - 1, s.arrived[uav - 1].popleft(), t)
        return s.control_step(t)
