"""The relay's ``/diagnostics`` statuses, built from the relay core's counts (no rclpy).

One status for the relay (queue depth, released, dropped, the overload drops
per reason, held at shutdown; the ns-3 channel's counts, late deliveries
included; WARN while a link is overloaded or ns-3 does not keep real time)
and one per link (hardware_id ``uav<i>``: packets, drops, drops per overload
reason, held, mean and last realized delay).
"""

from __future__ import annotations

from collections.abc import Sequence

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from .ns3_pump import PumpStats
from .overload import OVERLOAD_REASONS
from .relay_core import LinkCounts

__all__ = ["LATE_WARN_FRACTION", "link_status", "ns3_keeping_up", "relay_status"]

#: An ns-3 run with more late deliveries than this fraction is reported as not keeping real time.
LATE_WARN_FRACTION = 0.01


def ns3_keeping_up(stats: PumpStats) -> bool:
    """True while at most :data:`LATE_WARN_FRACTION` of the ns-3 deliveries were late."""
    return stats.late_fraction <= LATE_WARN_FRACTION


def _key_values(values: Sequence[tuple[str, object]]) -> list[KeyValue]:
    return [KeyValue(key=k, value=str(v)) for k, v in values]


def relay_status(name: str, counts: Sequence[LinkCounts], pending: int, ns3: PumpStats | None = None,
                 ns3_time_s: float = 0.0) -> DiagnosticStatus:
    """The relay's status: totals over ``counts`` (one per link), ``pending`` held, and the ns-3 channel's."""
    relay = DiagnosticStatus(name=name, hardware_id="netem", level=DiagnosticStatus.OK, message="ok")
    overloaded = {reason: sum(c.dropped.get(reason, 0) for c in counts) for reason in OVERLOAD_REASONS}
    values: list[tuple[str, object]] = [
        ("queue_depth", pending), ("released", sum(c.released for c in counts)),
        ("dropped", sum(c.dropped_total for c in counts)),
        *((f"dropped.{reason}", n) for reason, n in overloaded.items()),
        ("held_at_shutdown", sum(c.discarded for c in counts))]
    if any(overloaded.values()):
        relay.level = DiagnosticStatus.WARN
        relay.message = "overloaded: " + ", ".join(f"{n} {r}" for r, n in overloaded.items() if n)
    if ns3 is not None:
        if not ns3_keeping_up(ns3):
            relay.level = DiagnosticStatus.WARN
            relay.message = f"ns-3 not keeping real time: {ns3.late} of {ns3.delivered} deliveries late"
        values += [("ns3.sent", ns3.sent), ("ns3.delivered", ns3.delivered), ("ns3.lost", ns3.lost),
                   ("ns3.late", ns3.late), ("ns3.late_fraction", f"{ns3.late_fraction:.4f}"),
                   ("ns3.max_lag_ms", f"{ns3.max_lag_s * 1e3:.3f}"), ("ns3.time_s", f"{ns3_time_s:.3f}")]
    relay.values = _key_values(values)
    return relay


def link_status(name: str, uav_id: int, direction: str, topic: str, output_topic: str,
                counts: LinkCounts) -> DiagnosticStatus:
    """One link's status (WARN once its guard dropped a packet)."""
    over = sum(counts.dropped.get(r, 0) for r in OVERLOAD_REASONS)
    return DiagnosticStatus(
        name=f"{name}: uav{uav_id} {direction}", hardware_id=f"uav{uav_id}",
        level=DiagnosticStatus.WARN if over else DiagnosticStatus.OK,
        message=f"{topic} -> {output_topic}" + (f"; overloaded ({over} dropped)" if over else ""),
        values=_key_values((
            ("released", counts.released), ("dropped", counts.dropped_total),
            *((f"dropped.{r}", counts.dropped.get(r, 0)) for r in OVERLOAD_REASONS), ("held", counts.held),
            ("mean_delay_s", f"{counts.mean_delay_s:.4f}"), ("last_delay_s", f"{counts.last_delay_s:.4f}"))))
