"""A node's part in the lockstep barrier: the clock's commands taken in order, run, acknowledged.

The lockstep clock (``netuav_sim lockstep_clock``) publishes
``/lockstep/command`` (netuav_msgs/LockstepCommand) and reads
``/lockstep/ack`` (netuav_msgs/LockstepAck); both are global names, so one
ROS domain runs one lockstep graph. A :class:`LockstepParticipant` is one
process's side of it (a vehicle, a fleet's vehicles, the relay, the ground
station):

* until the first command it says hello (an ack of phase ``READY``) every
  :data:`HELLO_PERIOD_S` of wall time, once its ``ready`` check passes, with
  the readers its loop writers have matched (the clock starts when every
  message of tick 0 has its readers);
* each command is run by ``run(command)``, which returns the UAV ids to
  acknowledge, or None while a message it needs has not arrived yet; the
  node calls :meth:`LockstepParticipant.poke` when one arrives. Commands
  run one at a time, in the order they came.

``lockstep`` is a declared parameter of every participant
(:data:`LOCKSTEP_PARAMETER`; ``run_node(..., lockstep=True)`` declares it and,
with :func:`without_lockstep`, keeps it out of the node's own configuration
builder).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from typing import Any, TypeVar

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from netuav_common.lockstep import Phase
from netuav_common.param_specs import ParamSpec
from netuav_common.ros.parameters import Specs
from netuav_common.ros.qos import KEEP_ALL_QOS
from netuav_msgs.msg import LockstepAck, LockstepCommand

__all__ = ["ACK_TOPIC", "COMMAND_TOPIC", "HELLO_PERIOD_S", "LOCKSTEP_PARAMETER", "LOCKSTEP_QOS", "ROLE_PHASES",
           "LockstepParticipant", "lockstep_enabled", "matched", "with_lockstep_parameter", "without_lockstep"]

COMMAND_TOPIC = "/lockstep/command"
ACK_TOPIC = "/lockstep/ack"
#: Reliable and keep-all: a command or an acknowledgement lost would stop the run.
LOCKSTEP_QOS = KEEP_ALL_QOS
#: Wall seconds between hellos until the first command.
HELLO_PERIOD_S = 0.25
_WAITING_LOG_S = 5.0

LOCKSTEP_PARAMETER = ParamSpec(
    "lockstep", False, "run in lockstep on simulated time: every tick is ordered by the lockstep clock "
    "(netuav_sim lockstep_clock, scripts/run_graph.sh --lockstep); set use_sim_time too")

ConfigT = TypeVar("ConfigT")

#: The phases each role runs (``LockstepAck.ROLE_*``); the others' commands it ignores. ``DONE`` is everyone's.
ROLE_PHASES = {LockstepAck.ROLE_VEHICLES: (Phase.STATES, Phase.APPLY),
               LockstepAck.ROLE_RELAY: (Phase.DOWNLINK, Phase.UPLINK),
               LockstepAck.ROLE_GROUND: (Phase.PLANS,)}


def with_lockstep_parameter(specs: Specs) -> Specs:
    """``specs`` and :data:`LOCKSTEP_PARAMETER` (``specs`` may be ``specs(given) -> specs``, as the recorder's)."""
    if callable(specs):
        return lambda given: (*specs(given), LOCKSTEP_PARAMETER)
    return (*specs, LOCKSTEP_PARAMETER)


def without_lockstep(configure: Callable[[dict[str, Any]], ConfigT]) -> Callable[[dict[str, Any]], ConfigT]:
    """``configure`` run on the declared values without ``lockstep`` (the node reads it, its config does not)."""
    def build(params: dict[str, Any]) -> ConfigT:
        return configure({k: v for k, v in params.items() if k != LOCKSTEP_PARAMETER.name})
    return build


def lockstep_enabled(node: Node) -> bool:
    """True if ``node`` was started with ``lockstep:=true``."""
    return node.has_parameter(LOCKSTEP_PARAMETER.name) and bool(node.get_parameter(LOCKSTEP_PARAMETER.name).value)


def matched(publishers: Iterable[Any] = (), subscriptions: Iterable[Any] = ()) -> str | None:
    """None if every publisher has a reader and every subscription a writer; else the first topic that has not."""
    for pub in publishers:
        if pub.get_subscription_count() < 1:
            return f"a reader of {pub.topic_name}"
    for sub in subscriptions:
        if sub.get_publisher_count() < 1:
            return f"a writer of {sub.topic_name}"
    return None


class LockstepParticipant:
    """One process's side of the barrier, on ``node``.

    Parameters
    ----------
    node : Node
        Hosts the command subscription, the ack publisher and the hello timer.
    role : int
        ``LockstepAck.ROLE_*``.
    uav_ids : sequence of int
        The UAVs this participant runs (vehicles), or every UAV (relay, ground station).
    run : callable
        ``run(command) -> uav ids | None``, see the module's docstring.
    ready : callable
        ``ready() -> None | what it waits for``: gates the hellos (its subscriptions have writers).
    loop_writers : callable
        ``loop_writers() -> publishers`` on the loop (vehicles: state; relay: outputs; ground station:
        control): the hello reports the fewest readers any of them has matched, and the clock waits
        for the next node and every recorder (a writer that has not matched a reader drops what it
        publishes for it; the reader seeing the writer is not enough).
    """

    def __init__(self, node: Node, role: int, uav_ids: Sequence[int],
                 run: Callable[[LockstepCommand], list[int] | None], ready: Callable[[], str | None],
                 loop_writers: Callable[[], Sequence[Any]]) -> None:
        self.node = node
        self.role = role
        self.uav_ids = [int(u) for u in uav_ids]
        self._run = run
        self._ready = ready
        self._loop_writers = loop_writers
        self._name = node.get_fully_qualified_name()
        self._phases = {*ROLE_PHASES[role], Phase.DONE}
        self._pending: deque[LockstepCommand] = deque()
        self._running = False
        self.started = False
        self.phases_run = 0
        self._acks = node.create_publisher(LockstepAck, ACK_TOPIC, LOCKSTEP_QOS)
        self._commands = node.create_subscription(LockstepCommand, COMMAND_TOPIC, self._on_command, LOCKSTEP_QOS)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)  # sim time does not move before the first tick
        self._last_wait_log = -_WAITING_LOG_S
        self._hello = node.create_timer(HELLO_PERIOD_S, self._say_hello, clock=self._wall)

    def _say_hello(self) -> None:
        if self.started:
            self.node.destroy_timer(self._hello)
            return
        missing = self._ready() or matched([self._acks], [self._commands])
        if missing is not None:
            now = time.monotonic()
            if now - self._last_wait_log >= _WAITING_LOG_S:
                self._last_wait_log = now
                self.node.get_logger().info(f"lockstep: waiting for {missing}")
            return
        readers = min((pub.get_subscription_count() for pub in self._loop_writers()), default=0)
        self._ack(0, Phase.READY, self.uav_ids, 0.0, readers)

    def _on_command(self, command: LockstepCommand) -> None:
        self.started = True
        if command.phase not in self._phases:
            return
        self._pending.append(command)
        self.poke()

    def poke(self) -> None:
        """Run what is pending, as far as the messages that arrived allow (call when one arrives)."""
        if self._running:  # a publish inside run() can deliver to this process at once: no re-entry
            return
        self._running = True
        try:
            while self._pending:
                command = self._pending[0]
                if command.phase == Phase.DONE:  # the run is over: nothing more to run
                    self._pending.clear()
                    return
                start = time.perf_counter()
                ids = self._run(command)
                if ids is None:
                    return
                self._pending.popleft()
                self.phases_run += 1
                self._ack(command.tick, command.phase, ids, time.perf_counter() - start)
        finally:
            self._running = False

    def _ack(self, tick: int, phase: int, uav_ids: Sequence[int], work_s: float, readers: int = 0) -> None:
        self._acks.publish(LockstepAck(node=self._name, role=self.role, tick=int(tick), phase=int(phase),
                                       uav_ids=[int(u) for u in uav_ids], work_s=float(work_s),
                                       readers=int(readers)))
