"""ROS 2 delay relay: forwards every UAV's topics after per-link delays and losses.

For every UAV ``i`` in ``1..n_uav`` and both directions the relay
subscribes to the route's input topic (parameters ``routes.<direction>.input``,
default ``ground/uav{i}/control`` and ``uav{i}/state``, relative to the relay's
namespace) *raw* (serialized bytes; it never deserializes),
hands the packet to the ROS-free :class:`~netuav_netem.relay_core.RelayCore`
(that (UAV, direction)'s overload guard and seeded
:class:`~netuav_netem.link.LinkModel` decide its fate) and, unless it is
dropped, republishes the same bytes on the route's output topic at
``arrival + sampled delay``.  One :class:`DelayRecord` per
packet goes to ``netem/records`` (at release, or at arrival when dropped), with
the fully qualified topic names.
A packet still held when the relay stops is not released: its record has
``dropped`` set and reason ``shutdown``.

Release timing: a single release thread waits on a condition variable until
the earliest pending release time (woken early when a packet with an earlier
release time arrives) and publishes every due packet; no timer or sleep per
message and no polling.

Usage::

    ros2 run netuav_netem delay_relay --ros-args --params-file scenario.yaml

Links of ``delay.type: ns3`` go through one ns-3 802.11 channel instead
(:mod:`netuav_netem.ns3_pump`): positions from ``uav<i>/ground_truth``.

Overload: each link takes at most ``overload.max_rate`` packets/s and holds
at most ``overload.max_held`` for release (:mod:`netuav_netem.overload`); the
excess is dropped, counted per reason (``rate_limit``, ``queue_full``) and
not recorded per packet, so a flood on one UAV's topic costs the relay
bounded memory and leaves the other links alone.

Once a second a diagnostic_msgs/DiagnosticArray goes to ``/diagnostics``: one
status for the relay and one per link, from the core's counts
(:mod:`netuav_netem.relay_diagnostics`).

Parameters: :data:`~netuav_netem.relay_config.RELAY_PARAMETERS` plus every
link key given (declared as given, see
:func:`~netuav_netem.relay_config.relay_extra_parameter`). Link keys change
live: the new value is validated by building the whole configuration again,
and the changed links take it from the next packet on.

In lockstep (``lockstep:=true``, with ``use_sim_time``) the relay is
:class:`~netuav_netem.relay_lockstep.LockstepRelay` instead: packets are sent
and released at the lockstep clock's ticks, ns-3 inside the barrier.

An invalid configuration prints one line ``delay_relay: invalid
configuration: ...`` and exits with code 2 before any topic is created.
"""

from __future__ import annotations

import dataclasses
import sys
import threading
import time
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node

from netuav_common.errors import ConfigError
from netuav_common.ros.clock import watch_clock_jumps
from netuav_common.ros.lifecycle import run_node
from netuav_common.ros.lockstep import lockstep_enabled
from netuav_common.ros.qos import DATA_QOS, reliable_qos
from netuav_common.stamps import set_stamp
from netuav_common.topics import DIAGNOSTICS_TOPIC
from netuav_msgs.msg import DelayRecord, UavState

from .link import REASON_NS3_LOSS
from .ns3_links import Ns3Links
from .ns3_pump import Ns3Pump
from .overload import OVERLOAD_REASONS
from .relay_channels import INPUT_QOS, RECORDS_TOPIC, ROUTE_TYPES, Channel, Datagram, fill_record, flush_records
from .relay_config import RELAY_PARAMETERS, RelayConfig, relay_config_from_parameters, relay_extra_parameter
from .relay_core import Fate, Packet, RelayCore
from .relay_diagnostics import link_status, ns3_keeping_up, relay_status
from .relay_lockstep import LockstepRelay

__all__ = ["ROUTE_TYPES", "RECORDS_TOPIC", "DelayRelay", "params_file_dir", "main"]

NODE_NAME = "delay_relay"
GROUND_TRUTH_TOPIC = "uav{i}/ground_truth"
DIAGNOSTICS_PERIOD_S = 1.0


RECORDS_QOS = reliable_qos(200)

# Longest single wait of the release thread, s: bounds the effect of a jump of
# the ROS clock (e.g. sim time) on a pending release; not a polling period.
_MAX_WAIT_S = 0.5
_GIL_SWITCH_INTERVAL_S = 0.0002
# Messages taken per subscription callback before yielding to the executor.
_DRAIN_MAX = 1000


def params_file_dir(argv: Sequence[str]) -> Path | None:
    """Directory of the last ``--params-file`` in ``argv`` (for relative trace paths), or None."""
    found: Path | None = None
    for i, arg in enumerate(argv):
        if arg == "--params-file" and i + 1 < len(argv):
            found = Path(argv[i + 1]).resolve().parent
    return found


_Packet = Packet[Datagram]


def _move_in_ns3(pump: Ns3Pump, uav: int, truth: UavState) -> None:
    """A UAV's ground truth moves its node in the ns-3 channel."""
    pump.move(uav, (truth.position.x, truth.position.y, truth.position.z))


class DelayRelay:
    """The relay's topics, release thread and diagnostics around one :class:`RelayCore`, attached to ``node``.

    The core decides every packet's fate; it is guarded by ``_cond``, which
    the executor thread (arrivals), the release thread and the ns-3 pump's
    thread (deliveries) all take.
    """

    def __init__(self, node: Node, config: RelayConfig) -> None:
        self.node = node
        self.config = config
        self._clock = node.get_clock()
        # The ROS clock is the system clock unless sim time is on: read it
        # directly (rclpy's Clock.now() builds two objects per call).
        sim = node.has_parameter("use_sim_time") and bool(node.get_parameter("use_sim_time").value)
        self._now_ns = (lambda: self._clock.now().nanoseconds) if sim else time.time_ns
        # The core runs on time since the relay started: cut windows and delay
        # schedules in a scenario are seconds from the start of the run.
        self._t0_ns = self._now_ns()
        self._cond = threading.Condition()
        self._core: RelayCore[Datagram] = RelayCore()
        self._running = True
        self._record_lock = threading.Lock()
        self._records = node.create_publisher(DelayRecord, RECORDS_TOPIC, RECORDS_QOS,
                                              event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))
        self.channels: list[Channel] = []
        self._takers: list[tuple[Channel, Any, type]] = []
        self._pump = Ns3Pump(lambda: Ns3Links(config, config.seed), self._now_ns, self._t0_ns) \
            if config.ns3 is not None else None
        if self._pump is not None:
            self._pump.start()  # imports ns-3 (seconds), before any packet can arrive
        for uav in range(1, config.n_uav + 1):
            for direction, (src, dst) in config.routes.items():
                msg_type = ROUTE_TYPES[direction]
                model = None if config.uses_ns3(uav, direction) else config.link(uav, direction)
                ch = Channel(self._core.add_link(uav, direction, model, config.limits),
                              node.resolve_topic_name(src.format(i=uav)), node.resolve_topic_name(dst.format(i=uav)))
                # No QoS event handlers: each adds wait-set entries that the
                # executor rebuilds on every wake-up (a measurable per-message cost).
                ch.publisher = node.create_publisher(msg_type, ch.output_topic, DATA_QOS,
                                                     event_callbacks=PublisherEventCallbacks(
                                                         use_default_callbacks=False))
                sub = node.create_subscription(msg_type, ch.topic, self._make_callback(ch), INPUT_QOS, raw=True,
                                               event_callbacks=SubscriptionEventCallbacks(
                                                   use_default_callbacks=False))
                self._takers.append((ch, sub, msg_type))
                self.channels.append(ch)
        self._thread = threading.Thread(target=self._release_loop, name="delay_relay_release", daemon=True)
        self._thread.start()
        if self._pump is not None:
            pump = self._pump
            for uav in range(1, config.n_uav + 1):
                node.create_subscription(UavState, GROUND_TRUTH_TOPIC.format(i=uav),
                                         partial(_move_in_ns3, pump, uav), DATA_QOS)
        self._diagnostics = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DATA_QOS)
        node.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics)
        self._clock_jumps = watch_clock_jumps(node, self.on_clock_jump)
        node.get_logger().info(
            f"relaying {config.n_uav} UAV(s), seed {config.seed}, link time 0 at {self._t0_ns * 1e-9:.6f} s: "
            + "; ".join(f"{k}: {v['delay']}" for k, v in config.describe().items()))

    def _link_time_s(self, t_ns: int) -> float:
        """``t_ns`` on the ROS clock as seconds of link time (call with ``_cond`` held)."""
        return (t_ns - self._t0_ns) * 1e-9

    # ------------------------------------------------------------ arrival
    def _make_callback(self, ch: Channel):
        on_packet_ = self._on_packet
        drain = self._drain

        def on_packet(data: bytes) -> None:
            on_packet_(ch, data)
            drain()
        return on_packet

    def _drain(self) -> None:
        """Take what else is queued on every input, without a round trip through the executor.

        With many input topics consecutive packets arrive on different
        subscriptions; taking them all per wake-up spares the executor's
        wait-set rebuild (its main cost) for all but the first.
        """
        on_packet_ = self._on_packet
        left = _DRAIN_MAX
        try:
            while left > 0:
                got = 0
                for ch, sub, msg_type in self._takers:
                    with sub.handle:
                        taken = sub.handle.take_message(msg_type, True)
                    if taken is not None:
                        on_packet_(ch, taken[0])
                        got += 1
                if not got:
                    return
                left -= got
        except Exception:  # noqa: BLE001 - handle destroyed at shutdown, or an rclpy without take_message
            return

    def _on_packet(self, ch: Channel, data: bytes) -> None:
        sent_ns = self._now_ns()
        with self._cond:
            head = self._core.next_release_time()
            # A zero delay with nothing else due comes back DUE: released right
            # here, sparing the hand-over to the release thread (pass-through throughput).
            packet = self._core.send(ch.link, Datagram(ch, data, sent_ns), self._link_time_s(sent_ns),
                                     release_if_due=True)
            if packet.fate is Fate.HELD and (head is None or packet.release_s < head):
                self._cond.notify()
        if packet.fate is Fate.DUE:
            self._release([packet])
        elif packet.fate is Fate.IN_FLIGHT:
            self._ns3_submit(packet)
        elif packet.fate is Fate.DROPPED:
            if packet.reason in OVERLOAD_REASONS:
                self._overloaded(ch, packet.reason)
            else:
                self._publish_record(packet, 0)

    # ------------------------------------------------------------ ns-3
    def _ns3_submit(self, packet: _Packet) -> None:
        assert self._pump is not None
        datagram = packet.payload

        def delivered(_release_ns: int, delay_s: float, late: bool) -> None:
            with self._cond:
                head = self._core.next_release_time()
                self._core.deliver(packet, delay_s, late)
                if head is None or packet.release_s < head:
                    self._cond.notify()

        def lost() -> None:
            with self._cond:
                self._core.lose(packet, REASON_NS3_LOSS)
            self._publish_record(packet, 0)

        self._pump.submit(packet.link.uav_id, packet.link.direction, datagram.sent_ns, len(datagram.data),
                          delivered, lost)

    def _overloaded(self, ch: Channel, reason: str) -> None:
        """A packet the link's guard refused: counted (no record per packet: a flood stays off the records)."""
        if ch.link.counts.dropped[reason] == 1:
            self.node.get_logger().warning(
                f"{ch.topic}: overloaded, dropping packets ({reason}; limits {self.config.limits.max_rate:g}/s, "
                f"{self.config.limits.max_held} held); counts on /diagnostics")

    def _publish_diagnostics(self) -> None:
        name = self.node.get_fully_qualified_name().lstrip("/")
        with self._cond:  # one consistent snapshot of the counts
            counts = [dataclasses.replace(ch.link.counts, dropped=dict(ch.link.counts.dropped))
                      for ch in self.channels]
            pending = len(self._core)
        pump = self._pump
        relay = relay_status(name, counts, pending, pump.stats if pump else None,
                             pump.links.channel.now_s if pump else 0.0)
        if pump is not None and not ns3_keeping_up(pump.stats):
            self.node.get_logger().warning(relay.message, throttle_duration_sec=10.0)
        statuses = [relay] + [link_status(name, ch.link.uav_id, ch.link.direction, ch.topic, ch.output_topic, c)
                              for ch, c in zip(self.channels, counts)]
        msg = DiagnosticArray(status=statuses)
        set_stamp(msg.header.stamp, self._now_ns())
        self._diagnostics.publish(msg)

    def retune(self, config: RelayConfig, _changed: set[str]) -> None:
        """Take a validated live change: every link whose spec changed gets a new model for the next packet."""
        for ch in self.channels:
            key = (ch.link.uav_id, ch.link.direction)
            if config.specs[key] == self.config.specs[key]:
                continue
            if config.uses_ns3(*key) or ch.link.model is None:
                raise ConfigError(f"uav{key[0]}.{key[1]}: a link cannot move to or from ns3 while running")
        models = {key: config.link(*key) for key in ((ch.link.uav_id, ch.link.direction) for ch in self.channels)
                  if config.specs[key] != self.config.specs[key]}
        with self._cond:
            for ch in self.channels:
                ch.link.model = models.get((ch.link.uav_id, ch.link.direction), ch.link.model)
        self.config = config

    def on_clock_jump(self, delta_s: float) -> str:
        """ROS time jumped: back, every held packet keeps the delay it had left and link time goes on; forward, a gap.

        Without it a jump back by J seconds would hold every pending packet J
        seconds longer, and cut windows and delay schedules would replay. The
        core's times are link time, which the moved origin keeps going; only
        the packets' stamps on the ROS clock move.
        """
        if delta_s >= 0.0:
            return "treated as a gap (held packets now due are released)"
        delta_ns = round(delta_s * 1e9)
        with self._cond:
            held = list(self._core.held_packets())
            for packet in held:
                packet.payload.sent_ns += delta_ns
            self._t0_ns += delta_ns
            self._cond.notify()
        return f"{len(held)} held packets rescheduled on the new timeline"

    # ------------------------------------------------------------ release
    def _release_loop(self) -> None:
        cond, core = self._cond, self._core
        while True:
            with cond:
                while self._running:
                    head = core.next_release_time()
                    if head is None:
                        cond.wait()
                        continue
                    now_s = self._link_time_s(self._now_ns())
                    wait = head - now_s
                    if wait > 0.0:
                        cond.wait(min(wait, _MAX_WAIT_S))
                        continue
                    due = core.pop_due(now_s)
                    break
                else:
                    return
            self._release(due)

    def _release(self, due: list[_Packet]) -> None:
        # Publish every due packet first, then their records, so a batch is
        # not delayed by the bookkeeping.
        released: list[tuple[_Packet, int]] = []
        for packet in due:
            ch = packet.payload.channel
            try:
                ch.publisher.publish(packet.payload.data)
            except Exception as exc:  # noqa: BLE001 - a failed publish must not kill the thread
                self.node.get_logger().error(f"publish on {ch.output_topic} failed: {exc}")
                continue
            released.append((packet, self._now_ns()))
        with self._cond:
            for packet, actual_ns in released:
                self._core.released(packet, self._link_time_s(actual_ns))
        for packet, actual_ns in released:
            self._publish_record(packet, actual_ns)

    def _publish_record(self, packet: _Packet, actual_ns: int) -> None:
        """The packet's DelayRecord: released (at ``actual_ns``), dropped, or held at shutdown."""
        with self._record_lock:
            try:
                self._records.publish(fill_record(packet, actual_ns, self._now_ns()))
            except Exception as exc:  # noqa: BLE001 - a failed publish must not kill the thread
                self.node.get_logger().error(f"publish on {RECORDS_TOPIC} failed: {exc}")

    # ------------------------------------------------------------ shutdown
    def stop(self) -> None:
        """Stop the ns-3 pump and the release thread, then record every packet still held as discarded.

        Runs while the node and its context are still up (the executor no
        longer takes packets in): a batch the thread is releasing goes out,
        the rest get a record with reason ``shutdown`` and are not released.
        Then waits until the readers of ``/netem/records`` acknowledged every
        record (:func:`~netuav_netem.relay_channels.flush_records`).
        """
        if self._pump is not None:
            self._pump.stop()
        with self._cond:
            self._running = False
            self._cond.notify_all()
        self._thread.join(timeout=5.0)
        with self._cond:
            held = self._core.discard_held()
        for packet in held:
            self._publish_record(packet, 0)
        flush_records(self._records, self.node.get_logger())

    def ns3_summary(self) -> str:
        """Counts of the ns-3 channel, or "" without one."""
        if self._pump is None:
            return ""
        s = self._pump.stats
        return (f"{s.sent} sent, {s.delivered} delivered ({s.late} late, max lag {s.max_lag_s * 1e3:.1f} ms), "
                f"{s.lost} lost")

    def totals(self) -> tuple[int, int, int]:
        """Packets released, dropped and held at shutdown (discarded), over every link."""
        with self._cond:
            counts = [link.counts for link in self._core.links]
            return (sum(c.released for c in counts), sum(c.dropped_total for c in counts),
                    sum(c.discarded for c in counts))


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``delay_relay``."""
    argv = list(sys.argv if args is None else args)
    # Hand the GIL over quickly, so the release thread is not held up by the
    # executor thread for the default 5 ms switch interval.
    sys.setswitchinterval(_GIL_SWITCH_INTERVAL_S)

    def start(node: Node, config: RelayConfig) -> DelayRelay | LockstepRelay:
        return LockstepRelay(node, config) if lockstep_enabled(node) else DelayRelay(node, config)

    def stop(relay: DelayRelay | LockstepRelay) -> str:
        if isinstance(relay, LockstepRelay):
            return relay.stop()
        relay.stop()
        late = f", ns-3: {relay.ns3_summary()}" if relay.ns3_summary() else ""
        released, dropped, discarded = relay.totals()
        return f"{released} released, {dropped} dropped, {discarded} held at shutdown, recorded as discarded{late}"

    def retune(relay: DelayRelay | LockstepRelay, config: RelayConfig, changed: set[str]) -> None:
        relay.retune(config, changed)

    return run_node(NODE_NAME, argv, lambda params: relay_config_from_parameters(params, params_file_dir(argv)),
                    start, stop, RELAY_PARAMETERS, relay_extra_parameter, live=retune, lockstep=True)


if __name__ == "__main__":
    sys.exit(main())
