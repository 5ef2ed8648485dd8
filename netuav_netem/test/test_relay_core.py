"""The relay core: what a packet goes through (admit, delay, hold, release in order, count), on hand-worked cases."""

from __future__ import annotations

import numpy as np
import pytest

from netuav_netem.delay_models import ConstantDelay, GaussianDelay
from netuav_netem.link import LinkModel
from netuav_netem.overload import OverloadLimits
from netuav_netem.relay_core import Fate, LinkCounts, Packet, RelayCore
from netuav_netem.trace_delay import TraceDelay


def accounted(c: LinkCounts) -> int:
    """Every packet sent is in exactly one of these."""
    return c.released + c.dropped_total + c.discarded + c.held + c.in_flight + c.due


def test_packet_is_released_at_sent_plus_delay() -> None:
    core: RelayCore[str] = RelayCore()
    link = core.add_link(1, "uplink", LinkModel(ConstantDelay(0.5), rng=0))
    packet = core.send(link, "a", 1.0)
    assert packet.fate is Fate.HELD and packet.delay_s == 0.5 and packet.release_s == 1.5
    assert core.next_release_time() == 1.5
    assert core.pop_due(1.4999) == []
    assert core.pop_due(1.5) == [packet] and packet.fate is Fate.DUE
    core.released(packet, 1.5)
    assert packet.fate is Fate.RELEASED
    assert (link.counts.released, link.counts.last_delay_s, link.counts.mean_delay_s) == (1, 0.5, 0.5)


def test_fifo_never_releases_out_of_order() -> None:
    # Delays 1.0, 0.2, 1.5, 0.1 s sent at 0, 0.1, 0.2, 0.3 s would arrive at 1.0, 0.3, 1.7, 0.4 s;
    # a FIFO link holds each behind the one before it: 1.0, 1.0, 1.7, 1.7 s.
    core: RelayCore[int] = RelayCore()
    link = core.add_link(1, "downlink", LinkModel(TraceDelay([1.0, 0.2, 1.5, 0.1]), rng=0, order="fifo"))
    packets = [core.send(link, i, 0.1 * i) for i in range(4)]
    assert [p.release_s for p in packets] == pytest.approx([1.0, 1.0, 1.7, 1.7])
    assert [p.delay_s for p in packets] == pytest.approx([1.0, 0.9, 1.5, 1.4])
    assert core.pop_due(0.999) == []
    assert [p.payload for p in core.pop_due(1.0)] == [0, 1]
    assert [p.payload for p in core.pop_due(1.7)] == [2, 3]


def test_independent_order_lets_packets_overtake() -> None:
    core: RelayCore[int] = RelayCore()
    link = core.add_link(1, "downlink", LinkModel(TraceDelay([1.0, 0.2, 1.5, 0.1]), rng=0))
    for i in range(4):
        core.send(link, i, 0.1 * i)
    assert [p.payload for p in core.pop_due(2.0)] == [1, 3, 0, 2]  # by release time 0.3, 0.4, 1.0, 1.7 s


def test_fifo_keeps_send_order_under_random_delays() -> None:
    core: RelayCore[int] = RelayCore()
    link = core.add_link(1, "uplink", LinkModel(GaussianDelay(0.5, 0.4), rng=7, order="fifo"))
    out: list[int] = []
    for i in range(500):
        core.send(link, i, 0.01 * i)
        out += [p.payload for p in core.pop_due(0.01 * i)]
    out += [p.payload for p in core.pop_due(float("inf"))]
    assert out == list(range(500))


def test_cut_window_drops_with_reason_link_cut() -> None:
    core: RelayCore[str] = RelayCore()
    link = core.add_link(2, "uplink", LinkModel(ConstantDelay(0.1), cut_windows=[(2.0, 3.0)], rng=0))
    fates = [core.send(link, "x", t) for t in (1.9, 2.0, 2.5, 3.0)]
    assert [p.fate for p in fates] == [Fate.HELD, Fate.DROPPED, Fate.DROPPED, Fate.HELD]
    assert [p.reason for p in fates] == ["", "link_cut", "link_cut", ""]
    assert fates[1].delay_s == 0.1  # the delay it would have had, for the record
    assert link.counts.dropped == {"link_cut": 2} and link.counts.held == 2
    assert [p.seq for p in core.pop_due(10.0)] == [0, 3]


def test_counts_add_up_through_every_fate() -> None:
    core: RelayCore[int] = RelayCore()
    # Burst and rate 2 packets/s, at most 2 held; every packet is held 1 s.
    guarded = core.add_link(1, "uplink", LinkModel(ConstantDelay(1.0), rng=0), OverloadLimits(2.0, 2))
    ns3 = core.add_link(1, "downlink", None)  # fate decided outside (the ns-3 channel)
    sent = [core.send(guarded, i, 0.0) for i in range(3)]
    assert [p.fate for p in sent] == [Fate.HELD, Fate.HELD, Fate.DROPPED] and sent[2].reason == "rate_limit"
    # 0.5 s later one token is back, but two packets are held: tail drop.
    assert core.send(guarded, 3, 0.5).reason == "queue_full"
    c = guarded.counts
    assert (c.sent, c.held, c.dropped) == (4, 2, {"rate_limit": 1, "queue_full": 1})
    first, second = core.pop_due(1.0)
    core.released(first, 1.25)  # the second is due, not yet handed on
    assert (c.released, c.due, c.held, c.last_delay_s) == (1, 1, 0, 1.25)
    assert core.send(guarded, 4, 1.0).fate is Fate.HELD  # the token spent at 0.5 s is back at 1.0 s
    flying = [core.send(ns3, 10 + i, 0.0) for i in range(3)]
    assert all(p.fate is Fate.IN_FLIGHT for p in flying) and ns3.counts.in_flight == 3
    core.deliver(flying[0], 0.3, late=True)
    core.lose(flying[1], "ns3_loss")
    assert flying[0].release_s == 0.3 and ns3.counts.late == 1 and ns3.counts.dropped == {"ns3_loss": 1}
    discarded = core.discard_held()
    assert sorted(p.payload for p in discarded) == [4, 10] and all(p.fate is Fate.DISCARDED for p in discarded)
    assert (c.sent, c.released, c.dropped_total, c.due, c.discarded, c.held) == (5, 1, 2, 1, 1, 0)
    n = ns3.counts
    assert (n.sent, n.in_flight, n.dropped_total, n.discarded) == (3, 1, 1, 1)
    assert accounted(c) == c.sent and accounted(n) == n.sent and len(core) == 0


def test_zero_delay_released_at_once_only_with_nothing_due_before_it() -> None:
    core: RelayCore[str] = RelayCore()
    zero = core.add_link(1, "uplink", LinkModel(ConstantDelay(0.0), rng=0))
    now = core.send(zero, "a", 1.0, release_if_due=True)
    assert now.fate is Fate.DUE and len(core) == 0 and zero.counts.due == 1
    late = core.add_link(2, "uplink", LinkModel(ConstantDelay(0.5), rng=0))
    core.send(late, "b", 0.5)  # due at 1.0 s, like the next zero-delay packet: it waits its turn
    assert core.send(zero, "c", 1.0, release_if_due=True).fate is Fate.HELD
    assert [p.payload for p in core.pop_due(1.0)] == ["b", "c"]


def test_held_packets_reported_in_the_order_they_are_held() -> None:
    seen: list[tuple[str, float]] = []

    def on_held(p: Packet[str]) -> None:
        seen.append((p.payload, p.delay_s))

    core: RelayCore[str] = RelayCore(on_held=on_held)
    link = core.add_link(1, "downlink", LinkModel(TraceDelay([0.2, 0.1]), rng=0))
    ns3 = core.add_link(2, "downlink", None)
    flying = core.send(ns3, "n", 0.0)
    core.send(link, "a", 0.0)
    core.deliver(flying, 0.05)
    core.send(link, "b", 0.0)
    assert seen == [("a", 0.2), ("n", 0.05), ("b", 0.1)]


def test_a_packet_moves_only_forward() -> None:
    core: RelayCore[str] = RelayCore()
    link = core.add_link(1, "uplink", LinkModel(ConstantDelay(0.5), rng=np.random.default_rng(0)))
    packet = core.send(link, "a", 0.0)
    with pytest.raises(ValueError, match="is held, not due"):
        core.released(packet, 1.0)
    with pytest.raises(ValueError, match="is held, not in_flight"):
        core.deliver(packet, 0.1)
