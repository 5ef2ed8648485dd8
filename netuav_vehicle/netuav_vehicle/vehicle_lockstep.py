"""The lockstep participant of one process's vehicles (a ``vehicle`` node, or every node of a ``fleet``).

Phase ``STATES`` of tick k: every vehicle measures at ``t_k = k T`` and
publishes, stamped ``t_k``. Phase ``APPLY``: once every sequence the relay
released to these UAVs in the tick has arrived (the command lists them),
each vehicle offers them to its buffer in that order, picks ``u(t_k)`` and
steps its physics one period. Both acknowledge the UAVs they ran.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Callable, Sequence
from typing import Any, Protocol

from rclpy.node import Node

from netuav_common.lockstep import Phase
from netuav_common.ros.lockstep import LockstepParticipant, matched
from netuav_common.stamps import stamp_ns
from netuav_msgs.msg import LockstepAck, LockstepCommand

from .parameters import VehicleConfig

__all__ = ["LockstepVehicle", "VehicleLockstep"]


class LockstepVehicle(Protocol):
    """What the participant needs of a vehicle (:class:`~netuav_vehicle.vehicle_node.VehicleNode` has it)."""

    config: VehicleConfig
    arrived: deque[Any]  # sequences received, not yet offered
    on_arrival: Callable[[], None]
    state_pub: Any
    control_sub: Any

    def measure(self, now_ns: int, t: float) -> None: ...

    def take_arrived(self, count: int, now_s: float) -> None: ...

    def apply_and_step(self, t: float) -> None: ...


class VehicleLockstep:
    """Runs ``vehicles`` (one process's) in the lockstep clock's ticks; the participant lives on ``node``."""

    def __init__(self, node: Node, vehicles: Sequence[LockstepVehicle]) -> None:
        self.vehicles = {v.config.uav_id: v for v in vehicles}
        self.participant = LockstepParticipant(node, LockstepAck.ROLE_VEHICLES, sorted(self.vehicles), self.run,
                                               self.ready, lambda: [v.state_pub for v in self.vehicles.values()])
        for vehicle in vehicles:
            vehicle.on_arrival = self.participant.poke

    def ready(self) -> str | None:
        """Each vehicle's control topic has a writer (the relay)."""
        return matched(subscriptions=[v.control_sub for v in self.vehicles.values()])

    def run(self, command: LockstepCommand) -> list[int] | None:
        """Phase ``STATES`` or ``APPLY`` (the participant hands this role no other)."""
        t = command.time
        ids = sorted(self.vehicles)
        if command.phase == Phase.STATES:
            stamp = stamp_ns(command.stamp)
            for uav in ids:
                self.vehicles[uav].measure(stamp, t)
            return ids
        expected = Counter(u for u in command.expect_uav_ids if u in self.vehicles)
        if any(len(self.vehicles[u].arrived) < n for u, n in expected.items()):
            return None  # a released sequence is still on its way
        for uav in ids:
            vehicle = self.vehicles[uav]
            vehicle.take_arrived(expected.get(uav, 0), t)
            vehicle.apply_and_step(t)
        return ids
