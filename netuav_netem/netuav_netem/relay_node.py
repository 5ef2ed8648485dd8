"""ROS 2 delay relay: forwards every UAV's topics after per-link delays and losses.

For every UAV ``i`` in ``1..n_uav`` and both directions the relay
subscribes to the route's input topic (parameters ``routes.<direction>.input``,
default ``ground/uav{i}/control`` and ``uav{i}/state``, relative to the relay's
namespace) *raw* (serialized bytes; it never deserializes),
asks that (UAV, direction)'s seeded :class:`~netuav_netem.link.LinkModel` for
the packet's fate and, unless it is dropped, republishes the same bytes on the
route's output topic at ``arrival + sampled delay``.  One :class:`DelayRecord` per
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
status for the relay (queue depth, released, dropped, the overload drops per
reason, held; the ns-3 channel's counts, late deliveries included; WARN while
a link is overloaded) and one per link (hardware_id ``uav<i>``: packets,
drops, drops per overload reason, held, mean and last realized delay).

Parameters: :data:`~netuav_netem.relay_config.RELAY_PARAMETERS` plus every
link key given (declared as given, see
:func:`~netuav_netem.relay_config.relay_extra_parameter`). Link keys change
live: the new value is validated by building the whole configuration again,
and the changed links take it from the next packet on.

An invalid configuration prints one line ``delay_relay: invalid
configuration: ...`` and exits with code 2 before any topic is created.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node

from netuav_common.errors import ConfigError
from netuav_common.ros.clock import watch_clock_jumps
from netuav_common.ros.lifecycle import run_node
from netuav_common.ros.qos import DATA_QOS, reliable_qos
from netuav_common.stamps import set_stamp
from netuav_common.topics import DIAGNOSTICS_TOPIC
from netuav_msgs.msg import ControlSequence, DelayRecord, UavState

from .link import REASON_SHUTDOWN, LinkModel
from .ns3_links import Ns3Links
from .ns3_pump import Ns3Pump
from .overload import OVERLOAD_REASONS, LinkGuard, OverloadLimits
from .relay_config import RELAY_PARAMETERS, RelayConfig, relay_config_from_parameters, relay_extra_parameter
from .scheduler import ReleaseScheduler

__all__ = ["ROUTE_TYPES", "RECORDS_TOPIC", "DelayRelay", "params_file_dir", "main"]

NODE_NAME = "delay_relay"
RECORDS_TOPIC = "netem/records"
GROUND_TRUTH_TOPIC = "uav{i}/ground_truth"
DIAGNOSTICS_PERIOD_S = 1.0
#: An ns-3 run with more late deliveries than this fraction is reported as not keeping real time.
LATE_WARN_FRACTION = 0.01

#: Message type per direction, only needed for type support of the raw subscription/publisher.
ROUTE_TYPES: dict[str, type] = {"uplink": ControlSequence, "downlink": UavState}

_DIRECTION_CODE = {"uplink": DelayRecord.DIRECTION_UPLINK, "downlink": DelayRecord.DIRECTION_DOWNLINK}

# The relay's own input queues: deeper than the publishers' keep-last 10 (the
# QoS stays compatible), so a scheduling stall of the relay process on a busy
# machine delays packets instead of overwriting them in its reader history.
INPUT_QOS = reliable_qos(1000)
RECORDS_QOS = reliable_qos(200)

# Longest single wait of the release thread, s: bounds the effect of a jump of
# the ROS clock (e.g. sim time) on a pending release; not a polling period.
_MAX_WAIT_S = 0.5
_GIL_SWITCH_INTERVAL_S = 0.0002
# Messages taken per subscription callback before yielding to the executor.
_DRAIN_MAX = 1000
# Longest wait at shutdown until the readers acknowledged every record, s.
# Fast DDS asks for acknowledgements with its periodic heartbeat (3 s).
_RECORDS_FLUSH_S = 5.0


def params_file_dir(argv: Sequence[str]) -> Path | None:
    """Directory of the last ``--params-file`` in ``argv`` (for relative trace paths), or None."""
    found: Path | None = None
    for i, arg in enumerate(argv):
        if arg == "--params-file" and i + 1 < len(argv):
            found = Path(argv[i + 1]).resolve().parent
    return found


@dataclass(eq=False)
class _Channel:
    """One (UAV, direction): input topic -> link -> output topic."""

    uav_id: int
    direction: str
    topic: str
    output_topic: str
    link: LinkModel | None  # None: an ns3 link
    publisher: Any = None
    next_seq: int = 0
    record: Any = None  # DelayRecord template with this channel's constant fields
    released: int = 0
    dropped: int = 0
    delay_sum_s: float = 0.0
    last_delay_s: float = math.nan
    guard: LinkGuard = field(default_factory=lambda: LinkGuard(OverloadLimits()))

    def __post_init__(self) -> None:
        rec = DelayRecord()
        rec.topic = self.topic
        rec.output_topic = self.output_topic
        rec.uav_id = self.uav_id
        rec.direction = _DIRECTION_CODE[self.direction]
        self.record = rec


@dataclass(eq=False)
class _Packet:
    channel: _Channel
    data: bytes
    seq: int
    sent_ns: int
    delay_s: float
    scheduled_ns: int = field(default=0)


def _move_in_ns3(pump: Ns3Pump, uav: int, truth: UavState) -> None:
    """A UAV's ground truth moves its node in the ns-3 channel."""
    pump.move(uav, (truth.position.x, truth.position.y, truth.position.z))


class DelayRelay:
    """The relay's topics, link models and release thread, attached to ``node``."""

    def __init__(self, node: Node, config: RelayConfig) -> None:
        self.node = node
        self.config = config
        self._clock = node.get_clock()
        # The ROS clock is the system clock unless sim time is on: read it
        # directly (rclpy's Clock.now() builds two objects per call).
        sim = node.has_parameter("use_sim_time") and bool(node.get_parameter("use_sim_time").value)
        self._now_ns = (lambda: self._clock.now().nanoseconds) if sim else time.time_ns
        # Link models run on time since the relay started: cut windows and delay
        # schedules in a scenario are seconds from the start of the run.
        self._t0_ns = self._now_ns()
        self._cond = threading.Condition()
        self._queue: ReleaseScheduler[_Packet] = ReleaseScheduler()
        self._running = True
        self._record_lock = threading.Lock()
        self._count_lock = threading.Lock()
        self.released = 0
        self.dropped = 0
        self.discarded = 0  # held when the relay stopped
        self._records = node.create_publisher(DelayRecord, RECORDS_TOPIC, RECORDS_QOS,
                                              event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))
        self.channels: list[_Channel] = []
        self._takers: list[tuple[_Channel, Any, type]] = []
        self._pump = Ns3Pump(lambda: Ns3Links(config, config.seed), self._now_ns, self._t0_ns) \
            if config.ns3 is not None else None
        if self._pump is not None:
            self._pump.start()  # imports ns-3 (seconds), before any packet can arrive
        for uav in range(1, config.n_uav + 1):
            for direction, (src, dst) in config.routes.items():
                msg_type = ROUTE_TYPES[direction]
                link = None if config.uses_ns3(uav, direction) else config.link(uav, direction)
                ch = _Channel(uav, direction, node.resolve_topic_name(src.format(i=uav)),
                              node.resolve_topic_name(dst.format(i=uav)), link, guard=LinkGuard(config.limits))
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

    # ------------------------------------------------------------ arrival
    def _make_callback(self, ch: _Channel):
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

    def _on_packet(self, ch: _Channel, data: bytes) -> None:
        sent_ns = self._now_ns()
        seq = ch.next_seq
        ch.next_seq += 1
        with self._cond:  # held is also counted down by the release thread
            overload = ch.guard.admit(sent_ns * 1e-9)
        if overload is not None:
            self._overloaded(ch, overload)
            return
        if ch.link is None:
            self._ns3_submit(ch, data, seq, sent_ns)
            return
        transit = ch.link.transmit((sent_ns - self._t0_ns) * 1e-9)
        if transit.dropped:
            self.dropped += 1
            ch.dropped += 1
            self._publish_record(ch, seq, sent_ns, transit.delay_s, sent_ns + round(transit.delay_s * 1e9), 0,
                                 len(data), transit.reason)
            return
        packet = _Packet(ch, data, seq, sent_ns, transit.delay_s)
        packet.scheduled_ns = sent_ns + round(transit.delay_s * 1e9)
        release_s = packet.scheduled_ns * 1e-9
        with self._cond:
            head = self._queue.next_release_time()
            # Zero delay with nothing else due: release right here, sparing
            # the hand-over to the release thread (pass-through throughput).
            direct = packet.scheduled_ns <= sent_ns and (head is None or head > release_s)
            if not direct:
                ch.guard.held += 1
                self._queue.push(release_s, packet)
                if head is None or release_s < head:
                    self._cond.notify()
        if direct:
            self._release([packet])

    # ------------------------------------------------------------ ns-3
    def _ns3_submit(self, ch: _Channel, data: bytes, seq: int, sent_ns: int) -> None:
        assert self._pump is not None

        def delivered(release_ns: int, delay_s: float, late: bool) -> None:
            packet = _Packet(ch, data, seq, sent_ns, delay_s, scheduled_ns=release_ns)
            with self._cond:
                head = self._queue.next_release_time()
                ch.guard.held += 1
                self._queue.push(release_ns * 1e-9, packet)
                if head is None or release_ns * 1e-9 < head:
                    self._cond.notify()

        def lost() -> None:
            self.dropped += 1
            ch.dropped += 1
            self._publish_record(ch, seq, sent_ns, math.nan, sent_ns, 0, len(data), "ns3_loss")

        self._pump.submit(ch.uav_id, ch.direction, sent_ns, len(data), delivered, lost)

    def _overloaded(self, ch: _Channel, reason: str) -> None:
        """A packet the link's guard refused: counted (no record per packet: a flood stays off the records)."""
        self.dropped += 1
        ch.dropped += 1
        if ch.guard.dropped[reason] == 1:
            self.node.get_logger().warning(
                f"{ch.topic}: overloaded, dropping packets ({reason}; limits {self.config.limits.max_rate:g}/s, "
                f"{self.config.limits.max_held} held); counts on /diagnostics")

    def _publish_diagnostics(self) -> None:
        name = self.node.get_fully_qualified_name().lstrip("/")
        relay = DiagnosticStatus(name=name, hardware_id="netem", level=DiagnosticStatus.OK, message="ok")
        overloaded = {reason: sum(ch.guard.dropped[reason] for ch in self.channels) for reason in OVERLOAD_REASONS}
        values: list[tuple[str, object]] = [
            ("queue_depth", self.pending), ("released", self.released), ("dropped", self.dropped),
            *((f"dropped.{reason}", n) for reason, n in overloaded.items()), ("held_at_shutdown", self.discarded)]
        if any(overloaded.values()):
            relay.level = DiagnosticStatus.WARN
            relay.message = "overloaded: " + ", ".join(f"{n} {r}" for r, n in overloaded.items() if n)
        if self._pump is not None:
            s = self._pump.stats
            keeping_up = s.late_fraction <= LATE_WARN_FRACTION
            if not keeping_up:
                relay.level = DiagnosticStatus.WARN
                relay.message = f"ns-3 not keeping real time: {s.late} of {s.delivered} deliveries late"
                self.node.get_logger().warning(relay.message, throttle_duration_sec=10.0)
            values += [("ns3.sent", s.sent), ("ns3.delivered", s.delivered), ("ns3.lost", s.lost),
                       ("ns3.late", s.late), ("ns3.late_fraction", f"{s.late_fraction:.4f}"),
                       ("ns3.max_lag_ms", f"{s.max_lag_s * 1e3:.3f}"),
                       ("ns3.time_s", f"{self._pump.links.channel.now_s:.3f}")]
        relay.values = [KeyValue(key=k, value=str(v)) for k, v in values]
        statuses = [relay]
        for ch in self.channels:
            with self._count_lock:
                released, delay_sum, last = ch.released, ch.delay_sum_s, ch.last_delay_s
            mean = delay_sum / released if released else math.nan
            over = sum(ch.guard.dropped.values())
            statuses.append(DiagnosticStatus(
                name=f"{name}: uav{ch.uav_id} {ch.direction}", hardware_id=f"uav{ch.uav_id}",
                level=DiagnosticStatus.WARN if over else DiagnosticStatus.OK,
                message=f"{ch.topic} -> {ch.output_topic}" + (f"; overloaded ({over} dropped)" if over else ""),
                values=[KeyValue(key=k, value=str(v)) for k, v in (
                    ("released", released), ("dropped", ch.dropped),
                    *((f"dropped.{r}", n) for r, n in ch.guard.dropped.items()), ("held", ch.guard.held),
                    ("mean_delay_s", f"{mean:.4f}"), ("last_delay_s", f"{last:.4f}"))]))
        msg = DiagnosticArray(status=statuses)
        set_stamp(msg.header.stamp, self._now_ns())
        self._diagnostics.publish(msg)

    def retune(self, config: RelayConfig, _changed: set[str]) -> None:
        """Take a validated live change: every link whose spec changed gets a new model for the next packet."""
        for ch in self.channels:
            key = (ch.uav_id, ch.direction)
            if config.specs[key] == self.config.specs[key]:
                continue
            if config.uses_ns3(*key) or ch.link is None:
                raise ConfigError(f"uav{ch.uav_id}.{ch.direction}: a link cannot move to or from ns3 while running")
        links = {(ch.uav_id, ch.direction): config.link(ch.uav_id, ch.direction) for ch in self.channels
                 if config.specs[(ch.uav_id, ch.direction)] != self.config.specs[(ch.uav_id, ch.direction)]}
        for ch in self.channels:
            if (ch.uav_id, ch.direction) in links:
                ch.link = links[(ch.uav_id, ch.direction)]
        self.config = config

    def on_clock_jump(self, delta_s: float) -> str:
        """ROS time jumped: back, every held packet keeps the delay it had left and link time goes on; forward, a gap.

        Without it a jump back by J seconds would hold every pending packet J
        seconds longer, and cut windows and delay schedules would replay.
        """
        if delta_s >= 0.0:
            return "treated as a gap (held packets now due are released)"
        delta_ns = round(delta_s * 1e9)
        with self._cond:
            held = self._queue.shift(delta_s)
            for packet in held:
                packet.scheduled_ns += delta_ns
                packet.sent_ns += delta_ns
            self._t0_ns += delta_ns
            self._cond.notify()
        return f"{len(held)} held packets rescheduled on the new timeline"

    # ------------------------------------------------------------ release
    def _release_loop(self) -> None:
        cond, queue = self._cond, self._queue
        while True:
            with cond:
                while self._running:
                    head = queue.next_release_time()
                    if head is None:
                        cond.wait()
                        continue
                    now_ns = self._now_ns()
                    wait = head - now_ns * 1e-9
                    if wait > 0.0:
                        cond.wait(min(wait, _MAX_WAIT_S))
                        continue
                    due = queue.pop_due(now_ns * 1e-9)
                    for packet in due:
                        packet.channel.guard.held -= 1
                    break
                else:
                    return
            self._release(due)

    def _release(self, due: list[_Packet]) -> None:
        # Publish every due packet first, then their records, so a batch is
        # not delayed by the bookkeeping.
        released: list[tuple[_Packet, int]] = []
        for packet in due:
            try:
                packet.channel.publisher.publish(packet.data)
            except Exception as exc:  # noqa: BLE001 - a failed publish must not kill the thread
                self.node.get_logger().error(f"publish on {packet.channel.output_topic} failed: {exc}")
                continue
            released.append((packet, self._now_ns()))
        with self._count_lock:
            self.released += len(released)
            for packet, actual_ns in released:  # the realized delay: actual release - arrival
                ch = packet.channel
                ch.released += 1
                ch.last_delay_s = (actual_ns - packet.sent_ns) * 1e-9
                ch.delay_sum_s += ch.last_delay_s
        for packet, actual_ns in released:
            self._publish_record(packet.channel, packet.seq, packet.sent_ns, packet.delay_s,
                                 packet.scheduled_ns, actual_ns, len(packet.data), "")

    def _publish_record(self, ch: _Channel, seq: int, sent_ns: int, delay_s: float, scheduled_ns: int,
                        actual_ns: int, size: int, reason: str) -> None:
        # One message per channel, refilled: building a DelayRecord from
        # scratch costs three times as much as publishing it.
        with self._record_lock:
            rec = ch.record
            set_stamp(rec.header.stamp, self._now_ns())
            rec.seq = seq
            set_stamp(rec.sent, sent_ns)
            rec.sampled_delay = float(delay_s)
            set_stamp(rec.scheduled_release, scheduled_ns)
            set_stamp(rec.actual_release, actual_ns)
            rec.dropped = bool(reason)
            rec.reason = reason
            rec.size = size
            try:
                self._records.publish(rec)
            except Exception as exc:  # noqa: BLE001 - a failed publish must not kill the thread
                self.node.get_logger().error(f"publish on {RECORDS_TOPIC} failed: {exc}")

    # ------------------------------------------------------------ shutdown
    def stop(self) -> None:
        """Stop the ns-3 pump and the release thread, then record every packet still held as discarded.

        Runs while the node and its context are still up (the executor no
        longer takes packets in): a batch the thread is releasing goes out,
        the rest get a record with reason ``shutdown`` and are not released.
        Then waits (at most ``_RECORDS_FLUSH_S``) until the readers of
        ``/netem/records`` acknowledged every record.
        """
        if self._pump is not None:
            self._pump.stop()
        with self._cond:
            self._running = False
            self._cond.notify_all()
        self._thread.join(timeout=5.0)
        with self._cond:
            held = self._queue.pop_due(math.inf)
        for packet in held:
            self._publish_record(packet.channel, packet.seq, packet.sent_ns, packet.delay_s, packet.scheduled_ns, 0,
                                 len(packet.data), REASON_SHUTDOWN)
        self.discarded += len(held)
        # Before the node goes: without this wait the bag lacked some or all
        # of these records in 3 of 10 runs on a loaded machine (the writer
        # was gone before the recorder had them).
        if not self._records.wait_for_all_acked(Duration(seconds=_RECORDS_FLUSH_S)):
            self.node.get_logger().warning(f"{RECORDS_TOPIC}: not every reader acknowledged the last records "
                                           f"within {_RECORDS_FLUSH_S:g} s")

    def ns3_summary(self) -> str:
        """Counts of the ns-3 channel, or "" without one."""
        if self._pump is None:
            return ""
        s = self._pump.stats
        return (f"{s.sent} sent, {s.delivered} delivered ({s.late} late, max lag {s.max_lag_s * 1e3:.1f} ms), "
                f"{s.lost} lost")

    @property
    def pending(self) -> int:
        with self._cond:
            return len(self._queue)


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``delay_relay``."""
    argv = list(sys.argv if args is None else args)
    # Hand the GIL over quickly, so the release thread is not held up by the
    # executor thread for the default 5 ms switch interval.
    sys.setswitchinterval(_GIL_SWITCH_INTERVAL_S)

    def stop(relay: DelayRelay) -> str:
        relay.stop()
        late = f", ns-3: {relay.ns3_summary()}" if relay.ns3_summary() else ""
        return (f"{relay.released} released, {relay.dropped} dropped, "
                f"{relay.discarded} held at shutdown, recorded as discarded{late}")

    return run_node(NODE_NAME, argv, lambda params: relay_config_from_parameters(params, params_file_dir(argv)),
                    DelayRelay, stop, RELAY_PARAMETERS, relay_extra_parameter, live=DelayRelay.retune)


if __name__ == "__main__":
    sys.exit(main())
