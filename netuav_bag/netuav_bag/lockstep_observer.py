"""The recorder in a lockstep run: the first tick waits until it records every participant's topics.

A lockstep run is fast and starts as soon as its participants are up; a
recorder that found a node's topics a moment later would miss its first
ticks. So the recorder says hello too (role ``OBSERVER`` on
``/lockstep/ack``), naming the participants it has *verified*: every topic
the participant publishes that the recorder's filter selects is subscribed,
with as many matched writers as the graph shows. The lockstep clock starts
once the observer has verified every participant. It runs no phase.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from netuav_common.lockstep import Phase
from netuav_common.ros.lockstep import ACK_TOPIC, COMMAND_TOPIC, HELLO_PERIOD_S, LOCKSTEP_QOS
from netuav_msgs.msg import LockstepAck, LockstepCommand

__all__ = ["LockstepObserver"]


class LockstepObserver:
    """Hellos of a recorder on ``node`` whose subscriptions are ``subscriptions`` (topic -> subscription)."""

    def __init__(self, node: Node, subscriptions: dict[str, Any], selected: Callable[[str], bool],
                 discover: Callable[[], None]) -> None:
        self.node = node
        self._subscriptions = subscriptions
        self._selected = selected
        self._discover = discover
        self.participants: set[str] = set()
        self.started = False
        self._acks = node.create_publisher(LockstepAck, ACK_TOPIC, LOCKSTEP_QOS)
        node.create_subscription(LockstepAck, ACK_TOPIC, self._on_ack, LOCKSTEP_QOS)
        node.create_subscription(LockstepCommand, COMMAND_TOPIC, self._on_command, LOCKSTEP_QOS)
        self._timer = node.create_timer(HELLO_PERIOD_S, self._say_hello, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_ack(self, msg: LockstepAck) -> None:
        if msg.phase == Phase.READY and msg.role != LockstepAck.ROLE_OBSERVER:
            self.participants.add(msg.node)

    def _on_command(self, _msg: LockstepCommand) -> None:
        if not self.started:
            self.started = True
            self.node.destroy_timer(self._timer)

    def verified(self, name: str) -> bool:
        """Every selected topic ``name`` publishes is subscribed, with every writer the graph shows matched."""
        namespace, _, base = name.rpartition("/")
        try:
            topics = self.node.get_publisher_names_and_types_by_node(base, namespace or "/")
        except Exception:  # noqa: BLE001 - the node is not (yet) in this participant's graph
            return False
        for topic, _types in topics:
            if not self._selected(topic):
                continue
            sub = self._subscriptions.get(topic)
            if sub is None or sub.get_publisher_count() < self.node.count_publishers(topic):
                return False
        return True

    def _say_hello(self) -> None:
        if self.started or not self.participants:
            return
        self._discover()  # a topic found now is subscribed before it is checked
        verified = sorted(name for name in self.participants if self.verified(name))
        self._acks.publish(LockstepAck(node=self.node.get_fully_qualified_name(), role=LockstepAck.ROLE_OBSERVER,
                                       phase=int(Phase.READY), verified=verified))
