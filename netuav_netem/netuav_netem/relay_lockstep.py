"""The delay relay in lockstep: packets sent and released at ticks of simulated time, as in-process.

The lockstep clock orders two phases of every tick k (``t_k = k T``), and
this relay runs them exactly as the in-process simulator runs its links
(:mod:`netuav_sim.simulator`, steps 1-2 and 3-4), with one
:class:`~netuav_netem.relay_core.RelayCore` per direction:

* ``DOWNLINK``: once the tick's states have arrived (the command lists
  them), ns-3 (if a link uses it) runs to ``t_k`` and delivers what arrived
  by then; each UAV's node moves to the position its state reports; the
  states go down their links in UAV order, and every downlink packet due by
  ``t_k`` is published;
* ``UPLINK``: once the plans the ground station published have arrived,
  they go up their links in that order, and every uplink packet due by
  ``t_k`` is published.

Each acknowledgement lists the packets released, one UAV id each, in
release order. Delays are drawn on the link timeline ``t_k`` from the
scenario's episode-0 seed (``episode_seed(seed)``, the simulator's first
episode), so a packet is never late: ns-3 runs inside the barrier. Records
(``netem/records``) carry the tick stamps: sent ``t_k``, released at the
tick it was published. What is still held when the relay stops is recorded
as discarded (reason ``shutdown``).
"""

from __future__ import annotations

import dataclasses
from collections import Counter, deque
from collections.abc import Set
from functools import partial
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from netuav_common.errors import ConfigError
from netuav_common.lockstep import CLOCK_EPS_S, Phase, episode_seed
from netuav_common.ros.lockstep import LockstepParticipant, matched
from netuav_common.ros.qos import DATA_QOS, KEEP_ALL_QOS
from netuav_common.stamps import set_stamp, stamp_ns
from netuav_common.topics import DIAGNOSTICS_TOPIC
from netuav_msgs.msg import DelayRecord, LockstepAck, LockstepCommand, UavState

from .link import DIRECTIONS
from .ns3_links import open_ns3_links, send_packet
from .relay_channels import INPUT_QOS, RECORDS_TOPIC, ROUTE_TYPES, Channel, Datagram, fill_record, flush_records
from .relay_config import RelayConfig
from .relay_core import Fate, Packet, RelayCore
from .relay_diagnostics import link_status, relay_status

__all__ = ["LockstepRelay"]

_DIAGNOSTICS_PERIOD_S = 1.0


class LockstepRelay:
    """The relay's topics around one core per direction, run by the lockstep clock; on ``node``."""

    def __init__(self, node: Node, config: RelayConfig) -> None:
        self.node = node
        self.config = config
        self.link_config = dataclasses.replace(config, seed=episode_seed(config.seed))
        # Keep-all: a recorder behind by many ticks (100 UAVs: 200 records a tick) slows the relay instead
        # of losing records.
        self._records = node.create_publisher(DelayRecord, RECORDS_TOPIC, KEEP_ALL_QOS)
        self.cores: dict[str, RelayCore[Datagram]] = {d: RelayCore() for d in DIRECTIONS}
        self.channels: dict[str, list[Channel]] = {d: [] for d in DIRECTIONS}
        self.arrived: dict[str, list[deque[bytes]]] = {d: [] for d in DIRECTIONS}
        self._subs: list[Any] = []
        links = self.link_config
        for direction in ("uplink", "downlink"):  # the simulator adds its links in this order
            src, dst = config.routes[direction]
            for uav in range(1, config.n_uav + 1):
                model = None if links.uses_ns3(uav, direction) else links.link(uav, direction)
                ch = Channel(self.cores[direction].add_link(uav, direction, model),
                             node.resolve_topic_name(src.format(i=uav)), node.resolve_topic_name(dst.format(i=uav)))
                ch.publisher = node.create_publisher(ROUTE_TYPES[direction], ch.output_topic, DATA_QOS)
                queue: deque[bytes] = deque()
                self._subs.append(node.create_subscription(ROUTE_TYPES[direction], ch.topic,
                                                           partial(self._arrive, queue), INPUT_QOS, raw=True))
                self.channels[direction].append(ch)
                self.arrived[direction].append(queue)
        self.net = open_ns3_links(links, links.seed)  # imports ns-3 (seconds) before the first tick
        self._in_flight: list[Packet[Datagram]] = []  # on the ns-3 channel: a loss gets its record
        self._last_ns = 0  # the latest tick's stamp
        self._all_channels = [ch for chs in self.channels.values() for ch in chs]
        outputs = [ch.publisher for ch in self._all_channels]
        self.participant = LockstepParticipant(node, LockstepAck.ROLE_RELAY, range(1, config.n_uav + 1), self.run,
                                               self.ready, lambda: outputs)
        self._diagnostics = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DATA_QOS)
        node.create_timer(_DIAGNOSTICS_PERIOD_S, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        node.get_logger().info(
            f"relaying {config.n_uav} UAV(s) in lockstep, link seed {links.seed} (episode 0 of seed {config.seed}): "
            + "; ".join(f"{k}: {v['delay']}" for k, v in config.describe().items()))

    def _arrive(self, queue: deque[bytes], data: bytes) -> None:
        queue.append(data)
        self.participant.poke()

    def ready(self) -> str | None:
        """Every input topic has a writer."""
        return matched(subscriptions=self._subs)

    # ------------------------------------------------------------ the phases
    def run(self, command: LockstepCommand) -> list[int] | None:
        """Phase ``DOWNLINK`` or ``UPLINK`` (the participant hands this role no other)."""
        direction = "downlink" if command.phase == Phase.DOWNLINK else "uplink"
        arrived = self.arrived[direction]
        if any(len(arrived[u - 1]) < n for u, n in Counter(command.expect_uav_ids).items()):
            return None  # a message of the tick is still on its way
        t, t_ns = command.time, stamp_ns(command.stamp)
        self._last_ns = t_ns
        if direction == "downlink" and self.net is not None:
            self.net.advance(t)  # ns-3 catches up to t_k and delivers what arrived by then
            self._record_losses(t_ns)
        for uav in command.expect_uav_ids:
            data = arrived[uav - 1].popleft()
            if direction == "downlink" and self.net is not None:
                p = deserialize_message(data, UavState).position
                self.net.move(uav, (p.x, p.y, p.z))
            self._send(self.channels[direction][uav - 1], data, t, t_ns)
        return self._release(direction, t, t_ns)

    def _send(self, ch: Channel, data: bytes, t: float, t_ns: int) -> None:
        packet = send_packet(self.cores[ch.link.direction], ch.link, self.net, t, len(data), Datagram(ch, data, t_ns))
        if packet.fate is Fate.DROPPED:
            self._records.publish(fill_record(packet, 0, t_ns))
        elif packet.fate is Fate.IN_FLIGHT:
            self._in_flight.append(packet)

    def _record_losses(self, t_ns: int) -> None:
        """A record for each packet the channel lost by now; the rest stay in flight or are held."""
        still = []
        for packet in self._in_flight:
            if packet.fate is Fate.DROPPED:
                self._records.publish(fill_record(packet, 0, t_ns))
            elif packet.fate is Fate.IN_FLIGHT:
                still.append(packet)
        self._in_flight = still

    def _release(self, direction: str, t: float, t_ns: int) -> list[int]:
        core = self.cores[direction]
        due = core.pop_due(t + CLOCK_EPS_S)
        for packet in due:
            packet.payload.channel.publisher.publish(packet.payload.data)
            core.released(packet, t)
            self._records.publish(fill_record(packet, t_ns, t_ns))
        return [packet.link.uav_id for packet in due]

    def _publish_diagnostics(self) -> None:
        """/diagnostics once a wall second: the relay's totals and each link's counts, as the real-time relay's."""
        name = self.node.get_fully_qualified_name().lstrip("/")
        channels = self._all_channels
        held = sum(len(core) for core in self.cores.values())
        statuses = [relay_status(name, [ch.link.counts for ch in channels], held)]
        statuses += [link_status(name, ch.link.uav_id, ch.link.direction, ch.topic, ch.output_topic, ch.link.counts)
                     for ch in channels]
        msg = DiagnosticArray(status=statuses)
        set_stamp(msg.header.stamp, self._last_ns)
        self._diagnostics.publish(msg)

    # ------------------------------------------------------------ shutdown
    def stop(self) -> str:
        """Record what is still held as discarded; wait until the records' readers have them."""
        held = [p for core in self.cores.values() for p in core.discard_held()]
        for packet in held:
            self._records.publish(fill_record(packet, 0, self._last_ns))
        if self.net is not None:
            self.net.close()
        flush_records(self._records, self.node.get_logger())
        counts = [ch.link.counts for ch in self._all_channels]
        return (f"lockstep, {self.participant.phases_run} phases: {sum(c.released for c in counts)} released, "
                f"{sum(c.dropped_total for c in counts)} dropped, {len(held)} held at shutdown, recorded as "
                "discarded")

    def retune(self, config: RelayConfig, _changed: Set[str]) -> None:
        """Lockstep links are the scenario's from the first tick to the last: no live change."""
        raise ConfigError("the links of a lockstep run do not change while it runs")
