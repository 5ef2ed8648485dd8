"""The ns3 links of a relay configuration, on one shared ns-3 channel.

Both users, the in-process simulator (simulated clock) and the relay node
(ROS clock), drive it the same way: :meth:`Ns3Links.move` with each UAV's
position, :meth:`Ns3Links.send` for each packet with a callback, and
:meth:`Ns3Links.advance` to a time, which runs ns-3 up to it and calls the
callbacks of the packets delivered by then. :func:`send_packet` sends a
packet through a :class:`~netuav_netem.relay_core.RelayCore` on either kind
of link, so callers need one code path.

Importing this module does not import ns-3; opening :class:`Ns3Links` does
(once per process, see :mod:`netuav_netem.ns3_channel`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

from .link import DIRECTIONS, REASON_NS3_LOSS
from .ns3_channel import Ns3Channel
from .relay_config import RelayConfig
from .relay_core import Fate, Packet, RelayCore, RelayLink

__all__ = ["Deliver", "Ns3Links", "open_ns3_links", "send_packet"]

#: Called for a delivered packet with (release time, delay), both in seconds.
Deliver = Callable[[float, float], None]
P = TypeVar("P")


@dataclass
class Ns3Links:
    """The (UAV, direction) pairs of ``config`` that are ns3 links, on one open channel.

    Parameters
    ----------
    config : RelayConfig
        Its ``ns3`` is the channel; ``uses_ns3`` says which links go through it.
    seed : int
        ns-3's RngRun comes from it.
    """

    config: RelayConfig
    seed: int
    channel: Ns3Channel = field(init=False)
    delivered: int = field(init=False, default=0)
    lost: dict[tuple[int, str], int] = field(init=False, default_factory=dict)
    _handlers: dict[int, Deliver] = field(init=False, default_factory=dict, repr=False)
    _route: dict[int, tuple[int, str]] = field(init=False, default_factory=dict, repr=False)
    _on_lost: dict[int, Callable[[], None]] = field(init=False, default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.config.ns3 is None:
            raise ValueError("the relay configuration has no ns3 link")
        self.channel = Ns3Channel(self.config.ns3, self.config.n_uav, self.seed)

    def uses(self, uav_id: int, direction: str) -> bool:
        """True if (UAV, direction) goes through the channel."""
        return self.config.uses_ns3(uav_id, direction)

    def move(self, uav_id: int, xyz: Any) -> None:
        """UAV ``uav_id``'s antenna is at ``xyz`` (world frame, m) from now on."""
        self.channel.set_position(uav_id, xyz)

    def send(self, send_time_s: float, uav_id: int, direction: str, size_bytes: int, deliver: Deliver,
             on_lost: Callable[[], None] | None = None) -> None:
        """Inject a packet of ``size_bytes`` on (UAV, direction).

        ``deliver`` is called when ns-3 delivers it, ``on_lost`` (if given)
        when it is counted lost (ns3.lost_after after its send time).
        """
        if direction not in DIRECTIONS:
            raise ValueError(f"direction must be one of {list(DIRECTIONS)}, got {direction!r}")
        src, dst = (0, uav_id) if direction == "uplink" else (uav_id, 0)
        pid = self.channel.send(send_time_s, src, dst, size_bytes)
        self._handlers[pid] = deliver
        self._route[pid] = (uav_id, direction)
        if on_lost is not None:
            self._on_lost[pid] = on_lost

    def advance(self, t: float) -> None:
        """Run ns-3 to ``t`` s and call the callbacks of the packets delivered by then."""
        for outcome in self.channel.advance(t):
            deliver = self._handlers.pop(outcome.packet_id)
            route = self._route.pop(outcome.packet_id)
            on_lost = self._on_lost.pop(outcome.packet_id, None)
            if outcome.lost:
                self.lost[route] = self.lost.get(route, 0) + 1
                if on_lost is not None:
                    on_lost()
            else:
                self.delivered += 1
                deliver(outcome.send_time_s + outcome.delay_s, outcome.delay_s)

    def close(self) -> None:
        """Close the ns-3 channel (pending packets are discarded)."""
        self.channel.close()

    def __enter__(self) -> Ns3Links:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_ns3_links(config: RelayConfig, seed: int) -> Ns3Links | None:
    """The channel for ``config``'s ns3 links, or None (and no ns-3 import) if it has none."""
    return Ns3Links(config, seed) if config.ns3 is not None else None


def send_packet(core: RelayCore[P], link: RelayLink, ns3: Ns3Links | None, send_time_s: float, size_bytes: int,
                payload: P) -> Packet[P]:
    """Send ``payload`` through ``core`` on ``link``; on the ns-3 channel when the link has no model.

    A link model decides at once; the channel decides in a later
    :meth:`Ns3Links.advance`, which hands the packet back to ``core``
    (delivered, or lost with reason ``ns3_loss``).
    """
    packet = core.send(link, payload, send_time_s)
    if packet.fate is not Fate.IN_FLIGHT:
        return packet
    if ns3 is None:
        raise ValueError(f"uav{link.uav_id}.{link.direction}: neither a link model nor an ns-3 channel")

    def delivered(_release_s: float, delay_s: float) -> None:
        core.deliver(packet, delay_s)

    def lost() -> None:
        core.lose(packet, REASON_NS3_LOSS)

    ns3.send(send_time_s, link.uav_id, link.direction, size_bytes, delivered, lost)
    return packet
