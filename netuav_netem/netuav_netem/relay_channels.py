"""The relay's ROS side of one (UAV, direction), and the DelayRecord of a packet: shared by both relays.

The real-time relay (:class:`~netuav_netem.relay_node.DelayRelay`) and the
lockstep one (:class:`~netuav_netem.relay_lockstep.LockstepRelay`) forward
raw bytes through :class:`Channel` s and record every packet the same way
(:func:`fill_record`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from rclpy.duration import Duration

from netuav_common.ros.qos import reliable_qos
from netuav_common.stamps import set_stamp
from netuav_msgs.msg import ControlSequence, DelayRecord, UavState

from .link import REASON_SHUTDOWN
from .relay_core import Fate, Packet, RelayLink

__all__ = ["INPUT_QOS", "Channel", "Datagram", "RECORDS_TOPIC", "ROUTE_TYPES", "fill_record", "flush_records"]

RECORDS_TOPIC = "netem/records"

# The relay's own input queues: deeper than the publishers' keep-last 10 (the
# QoS stays compatible), so a scheduling stall of the relay process on a busy
# machine delays packets instead of overwriting them in its reader history.
INPUT_QOS = reliable_qos(1000)

# Longest wait at shutdown until the readers acknowledged every record, s.
# Fast DDS asks for acknowledgements with its periodic heartbeat (3 s).
_RECORDS_FLUSH_S = 5.0

#: Message type per direction, only needed for type support of the raw subscription/publisher.
ROUTE_TYPES: dict[str, type] = {"uplink": ControlSequence, "downlink": UavState}

_DIRECTION_CODE = {"uplink": DelayRecord.DIRECTION_UPLINK, "downlink": DelayRecord.DIRECTION_DOWNLINK}


@dataclass(eq=False)
class Channel:
    """One (UAV, direction)'s ROS side: input topic -> the core's link -> output topic."""

    link: RelayLink
    topic: str
    output_topic: str
    publisher: Any = None
    record: Any = None  # DelayRecord template with this channel's constant fields

    def __post_init__(self) -> None:
        rec = DelayRecord()
        rec.topic = self.topic
        rec.output_topic = self.output_topic
        rec.uav_id = self.link.uav_id
        rec.direction = _DIRECTION_CODE[self.link.direction]
        self.record = rec


@dataclass(eq=False)
class Datagram:
    """A packet's bytes as they came in, with its arrival on the ROS clock (moved when the clock jumps back)."""

    channel: Channel
    data: bytes
    sent_ns: int


def fill_record(packet: Packet[Datagram], actual_ns: int, now_ns: int) -> DelayRecord:
    """The channel's record refilled for ``packet``: released at ``actual_ns``, dropped, or held at shutdown.

    One message per channel, refilled: building a DelayRecord from scratch
    costs three times as much as publishing it (callers publishing from
    several threads hold one lock around this and the publish).
    """
    datagram = packet.payload
    delay_s = packet.delay_s  # NaN when ns-3 lost it: scheduled at its send time then
    scheduled_ns = datagram.sent_ns + round(delay_s * 1e9) if math.isfinite(delay_s) else datagram.sent_ns
    reason = {Fate.DROPPED: packet.reason, Fate.DISCARDED: REASON_SHUTDOWN}.get(packet.fate, "")
    rec = datagram.channel.record
    set_stamp(rec.header.stamp, now_ns)
    rec.seq = packet.seq
    set_stamp(rec.sent, datagram.sent_ns)
    rec.sampled_delay = float(delay_s)
    set_stamp(rec.scheduled_release, scheduled_ns)
    set_stamp(rec.actual_release, actual_ns)
    rec.dropped = bool(reason)
    rec.reason = reason
    rec.size = len(datagram.data)
    return rec


def flush_records(records: Any, log: Any) -> None:
    """Wait (at most ``_RECORDS_FLUSH_S``) until the readers of ``records`` acknowledged every record; warn if not.

    Before the node goes: without this wait the bag lacked some or all of
    the last records in 3 of 10 runs on a loaded machine (the writer was gone
    before the recorder had them).
    """
    if not records.wait_for_all_acked(Duration(seconds=_RECORDS_FLUSH_S)):
        log.warning(f"{RECORDS_TOPIC}: not every reader acknowledged the last records within {_RECORDS_FLUSH_S:g} s")
