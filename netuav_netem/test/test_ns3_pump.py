"""Ns3Pump: ns-3 behind a clock, late deliveries counted (stepped by hand, on a fake clock)."""

from __future__ import annotations

import pytest

from netuav_netem.ns3_links import Ns3Links
from netuav_netem.ns3_pump import Ns3Pump
from netuav_netem.relay_config import relay_config_from_parameters

MS = 1_000_000


@pytest.fixture(scope="module")
def ns3() -> None:
    from netuav_netem.ns3_channel import _fleet

    _fleet()


def _pump(clock: list[int]) -> Ns3Pump:
    config = relay_config_from_parameters({"n_uav": 1, "uplink.delay.type": "ns3", "downlink.delay.type": "ns3",
                                           "ns3.propagation": "friis", "ns3.fading": "none"})
    pump = Ns3Pump(lambda: Ns3Links(config, 1), lambda: clock[0], t0_ns=1000 * MS)
    pump.links = pump.open_links()
    return pump


def test_delivery_on_time_and_late_after_a_stall(ns3) -> None:
    clock = [2000 * MS]  # link time 1 s: the devices are up (ns-3 starts them at 0)
    pump = _pump(clock)
    got: list[tuple[int, float, bool]] = []
    try:
        pump.move(1, (10.0, 0.0, 1.0))
        pump.submit(1, "downlink", clock[0], 141, lambda r, d, late: got.append((r, d, late)))
        pump.step()  # injects it; ns-3 is at the clock, nothing delivered yet
        assert got == [] and pump.stats.sent == 1
        clock[0] += 2 * MS
        pump.step()
        assert len(got) == 1 and not got[0][2]
        release_ns, delay_s, _ = got[0]
        assert 0.0 < delay_s < 0.002 and release_ns == 2000 * MS + round(delay_s * 1e9)
        # The pump stalls for 50 ms after a packet arrives: ns-3 sends and delivers it in the
        # next step, some 40 ms after its release time: late.
        sent_ns = clock[0]
        pump.submit(1, "uplink", sent_ns, 716, lambda r, d, late: got.append((r, d, late)))
        clock[0] += 50 * MS
        pump.step()
        assert len(got) == 2 and got[1][2] and got[1][0] == sent_ns + round(got[1][1] * 1e9)
        assert pump.stats.delivered == 2 and pump.stats.late == 1 and pump.stats.late_fraction == 0.5
        assert pump.stats.max_lag_s == pytest.approx(0.050 - got[1][1], abs=1e-6)  # the stall less its delay
    finally:
        pump.links.close()
