"""What the relay does to a packet, without ROS: admit, draw its fate, hold it, release it in order, count.

ROS-free and single-threaded (a caller with several threads guards every
call with one lock).  Both the relay node (ROS clock) and the in-process
simulator (simulated clock) run their packets through a :class:`RelayCore`:

1. :meth:`RelayCore.send`: the link's overload guard (if it has one) admits
   the packet or drops it (``rate_limit``, ``queue_full``); then the link's
   :class:`~netuav_netem.link.LinkModel` draws its delay and loss and applies
   its cut windows and order, and the packet is dropped (``loss``,
   ``link_cut``) or held for release at ``sent + delay``.  A link without a
   model (an ns3 link) leaves the packet in flight until the caller hands in
   what the channel decided: :meth:`RelayCore.deliver` or
   :meth:`RelayCore.lose`.
2. :meth:`RelayCore.pop_due`: the held packets due by a time, in release
   order (ties in the order they were held); the caller hands them on and
   confirms each with :meth:`RelayCore.released`.
3. :meth:`RelayCore.discard_held`: at shutdown, what is still held.

All times are seconds on the *link timeline* (the run's start is 0): cut
windows and delay schedules are read on it, and a caller whose clock can jump
keeps it going on (the relay node moves its origin).  Every packet's
:class:`Fate` is counted per link (:class:`LinkCounts`), so at any time
``sent == released + dropped + discarded + held + in_flight + due``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Generic, TypeVar

from .link import LinkModel
from .overload import LinkGuard, OverloadLimits
from .scheduler import ReleaseScheduler

__all__ = ["Fate", "LinkCounts", "Packet", "RelayCore", "RelayLink"]

P = TypeVar("P")


class Fate(enum.Enum):
    """Where a packet is."""

    IN_FLIGHT = "in_flight"  # on an ns3 link, waiting for the channel's verdict
    HELD = "held"  # scheduled for release at Packet.release_s
    DUE = "due"  # handed to the caller for release, not yet confirmed
    RELEASED = "released"
    DROPPED = "dropped"  # by the guard, the link model or the channel: Packet.reason says which
    DISCARDED = "discarded"  # still held when the relay stopped


@dataclass
class LinkCounts:
    """Packets of one link by fate, and the realized delay of the released ones."""

    sent: int = 0
    in_flight: int = 0
    held: int = 0
    due: int = 0
    released: int = 0
    discarded: int = 0
    #: Deliveries the channel handed in later than it should have (ns-3 behind real time).
    late: int = 0
    dropped: dict[str, int] = field(default_factory=dict)  # reason -> packets
    delay_sum_s: float = 0.0  # realized delays (release - sent) of the released packets
    last_delay_s: float = math.nan

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())

    @property
    def mean_delay_s(self) -> float:
        """Mean realized delay of the released packets, s (NaN before the first)."""
        return self.delay_sum_s / self.released if self.released else math.nan


@dataclass(eq=False)
class RelayLink:
    """One (UAV, direction) of a core: its model (None: an ns3 link), its guard and its counts."""

    uav_id: int
    direction: str
    model: LinkModel | None
    guard: LinkGuard | None = None
    counts: LinkCounts = field(default_factory=LinkCounts)
    next_seq: int = 0


@dataclass(eq=False)
class Packet(Generic[P]):
    """One packet on a link: the caller's ``payload`` and what the core decided for it."""

    link: RelayLink
    payload: P
    seq: int  # per link, from 0, in send order
    sent_s: float
    fate: Fate
    delay_s: float = math.nan  # sampled (or, fifo, waited) delay; also filled for a link model's drops
    release_s: float = math.nan  # sent_s + delay_s, when held
    reason: str = ""  # why it was dropped


class RelayCore(Generic[P]):
    """Links feeding one release queue.

    Parameters
    ----------
    on_held : callable, optional
        Called with each packet when it is held (its delay is then known), in
        that order; the simulator collects the delays with it.
    """

    def __init__(self, on_held: Callable[[Packet[P]], None] | None = None) -> None:
        self._queue: ReleaseScheduler[Packet[P]] = ReleaseScheduler()
        self._on_held = on_held
        self.links: list[RelayLink] = []

    def add_link(self, uav_id: int, direction: str, model: LinkModel | None,
                 limits: OverloadLimits | None = None) -> RelayLink:
        """A link into this core's queue; with ``limits`` its arrivals pass an overload guard."""
        link = RelayLink(uav_id, direction, model, LinkGuard(limits) if limits is not None else None)
        self.links.append(link)
        return link

    # ------------------------------------------------------------ arrival
    def send(self, link: RelayLink, payload: P, now_s: float, release_if_due: bool = False) -> Packet[P]:
        """A packet arrives on ``link`` at ``now_s``: admit it and decide its fate.

        With ``release_if_due`` a packet due at once with nothing held before
        it is not held but returned ``DUE`` (the caller releases it right away
        and confirms it with :meth:`released`).
        """
        counts = link.counts
        packet = Packet(link, payload, link.next_seq, now_s, Fate.IN_FLIGHT)
        link.next_seq += 1
        counts.sent += 1
        if link.guard is not None:
            overload = link.guard.admit(now_s, counts.held)
            if overload is not None:
                return self._drop(packet, overload)
        if link.model is None:
            counts.in_flight += 1
            return packet
        transit = link.model.transmit(now_s)
        packet.delay_s = transit.delay_s
        if transit.dropped:
            return self._drop(packet, transit.reason)
        packet.release_s = transit.release_time_s
        head = self._queue.next_release_time()
        if release_if_due and packet.release_s <= now_s and (head is None or head > packet.release_s):
            packet.fate = Fate.DUE
            counts.due += 1
            return packet
        self._hold(packet)
        return packet

    def deliver(self, packet: Packet[P], delay_s: float, late: bool = False) -> Packet[P]:
        """The channel delivered an in-flight packet after ``delay_s``: hold it for ``sent + delay``."""
        self._expect(packet, Fate.IN_FLIGHT)
        packet.link.counts.in_flight -= 1
        packet.link.counts.late += late
        packet.delay_s = delay_s
        packet.release_s = packet.sent_s + delay_s
        self._hold(packet)
        return packet

    def lose(self, packet: Packet[P], reason: str) -> Packet[P]:
        """The channel lost an in-flight packet."""
        self._expect(packet, Fate.IN_FLIGHT)
        packet.link.counts.in_flight -= 1
        return self._drop(packet, reason)

    # ------------------------------------------------------------ release
    def next_release_time(self) -> float | None:
        """Earliest release time held, or None."""
        return self._queue.next_release_time()

    def pop_due(self, now_s: float) -> list[Packet[P]]:
        """The held packets due by ``now_s``, in release order (ties in the order they were held); now ``DUE``."""
        due = self._queue.pop_due(now_s)
        for packet in due:
            packet.fate = Fate.DUE
            packet.link.counts.held -= 1
            packet.link.counts.due += 1
        return due

    def released(self, packet: Packet[P], at_s: float) -> None:
        """The caller handed a due packet on at ``at_s``: count it with its realized delay."""
        self._expect(packet, Fate.DUE)
        packet.fate = Fate.RELEASED
        counts = packet.link.counts
        counts.due -= 1
        counts.released += 1
        counts.last_delay_s = at_s - packet.sent_s
        counts.delay_sum_s += counts.last_delay_s

    def discard_held(self) -> list[Packet[P]]:
        """Every packet still held (the relay stops): ``DISCARDED``, in release order."""
        held = self._queue.pop_due(math.inf)
        for packet in held:
            packet.fate = Fate.DISCARDED
            packet.link.counts.held -= 1
            packet.link.counts.discarded += 1
        return held

    def held_packets(self) -> Iterator[Packet[P]]:
        """The packets held now, in no particular order."""
        return iter(self._queue.items())

    def __len__(self) -> int:
        """Packets held."""
        return len(self._queue)

    # ------------------------------------------------------------ internals
    def _hold(self, packet: Packet[P]) -> None:
        packet.fate = Fate.HELD
        packet.link.counts.held += 1
        self._queue.push(packet.release_s, packet)
        if self._on_held is not None:
            self._on_held(packet)

    @staticmethod
    def _drop(packet: Packet[P], reason: str) -> Packet[P]:
        packet.fate = Fate.DROPPED
        packet.reason = reason
        dropped = packet.link.counts.dropped
        dropped[reason] = dropped.get(reason, 0) + 1
        return packet

    @staticmethod
    def _expect(packet: Packet[P], fate: Fate) -> None:
        if packet.fate is not fate:
            raise ValueError(f"packet {packet.seq} of uav{packet.link.uav_id}.{packet.link.direction} is "
                             f"{packet.fate.value}, not {fate.value}")
