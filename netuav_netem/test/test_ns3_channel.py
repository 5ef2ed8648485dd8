"""Tests for netuav_netem.ns3_channel: the ns-3 802.11 channel against hand-computed 802.11 timing.

ns-3 is imported once for the whole module (the ``ns3`` fixture); every test
opens and closes its own channel.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from netuav_netem.ns3_channel import Ns3Channel, Ns3ChannelConfig, ns3_config_from_parameters

# 802.11a (OFDM, 20 MHz), IEEE 802.11-2016 Sec. 17.4: slot 9 us, SIFS 16 us,
# DIFS = SIFS + 2 slots, CWmin 15; PPDU = 16 us preamble + 4 us SIGNAL +
# 4 us per symbol of 4 * rate data bits (16 SERVICE bits + PSDU + 6 tail bits).
SLOT_US, SIFS_US, CW_MIN = 9.0, 16.0, 15
DIFS_US = SIFS_US + 2 * SLOT_US
# Headers around a UDP payload: UDP 8, IPv4 20, LLC/SNAP 8, MAC data header 24, FCS 4.
OVERHEAD_BYTES = 8 + 20 + 8 + 24 + 4
ACK_BYTES = 14
C_M_PER_US = 299.792458


def ofdm_airtime_us(psdu_bytes: int, rate_mbps: int) -> float:
    symbols = math.ceil((16 + 8 * psdu_bytes + 6) / (4 * rate_mbps))
    return 20.0 + 4.0 * symbols


@pytest.fixture(scope="module")
def ns3() -> None:
    """Import ns-3 once for the module (11-17 s), not once per test."""
    from netuav_netem.ns3_channel import _fleet

    _fleet()


def _config(**kw) -> Ns3ChannelConfig:
    return ns3_config_from_parameters(kw)


def _run(config: Ns3ChannelConfig, distance: float, n_uav: int = 1, ticks: int = 200, seed: int = 1,
         sizes: tuple[int, int] = (141, 716)) -> tuple[np.ndarray, float]:
    """Every UAV sends a state down and receives a plan every 0.1 s, as the control loop does.

    Returns the delays of the delivered packets (s) and the lost fraction.
    """
    delays: list[float] = []
    lost = 0
    with Ns3Channel(config, n_uav, seed) as ch:
        for q in range(1, n_uav + 1):
            ch.set_position(q, (distance + 0.5 * q, 0.3 * q, 1.0))
        for k in range(ticks):
            t = 0.5 + 0.1 * k
            for q in range(1, n_uav + 1):
                ch.send(t, q, 0, sizes[0])
                ch.send(t, 0, q, sizes[1])
            for o in ch.advance(t + 0.1):
                lost += o.lost
                if not o.lost:
                    delays.append(o.delay_s)
        for o in ch.advance(0.5 + 0.1 * ticks + config.lost_after):
            lost += o.lost
            if not o.lost:
                delays.append(o.delay_s)
    return np.array(delays), lost / (2 * n_uav * ticks)


def test_config_defaults_and_validation_without_importing_ns3() -> None:
    """Validating a configuration must not pay for the ns-3 import."""
    code = ("import sys; from netuav_netem.ns3_channel import ns3_config_from_parameters as f; "
            "c = f({'standard': '80211a', 'rate_control': 'constant'}); "
            "print(c.data_mode, 'ns' in sys.modules or 'cppyy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["OfdmRate6Mbps", "False"]
    assert ns3_config_from_parameters({}) == Ns3ChannelConfig(data_mode="ErpOfdmRate6Mbps",
                                                              control_mode="ErpOfdmRate6Mbps")
    with pytest.raises(ValueError, match=r"ns3\.standard"):
        ns3_config_from_parameters({"standard": "80211ax"})
    with pytest.raises(ValueError, match=r"ns3\.data_mode"):
        ns3_config_from_parameters({"standard": "80211a", "data_mode": "ErpOfdmRate6Mbps"})
    with pytest.raises(ValueError, match=r"ns3\.bogus"):
        ns3_config_from_parameters({"bogus": 1})
    with pytest.raises(ValueError, match=r"ns3\.ground_position"):
        ns3_config_from_parameters({"ground_position": [0.0, 1.0]})
    with pytest.raises(ValueError, match=r"ns3\.lost_after"):
        ns3_config_from_parameters({"lost_after": 0.0})


@pytest.mark.parametrize("payload,rate", [(141, 6), (716, 6), (716, 54)])
def test_uncontended_packet_takes_difs_plus_airtime(ns3, payload: int, rate: int) -> None:
    """An idle medium: DIFS, no backoff (idle longer than DIFS), the frame, the propagation.

    Tolerance 0.01 us: ns-3's clock is in ns and nothing else is on the channel.
    """
    mode = f"OfdmRate{rate}Mbps"
    config = _config(standard="80211a", rate_control="constant", data_mode=mode, control_mode="OfdmRate6Mbps",
                     propagation="friis", fading="none")
    distance = 20.0
    expected_us = DIFS_US + ofdm_airtime_us(payload + OVERHEAD_BYTES, rate) + distance / C_M_PER_US
    with Ns3Channel(config, 1, seed=3) as ch:
        ch.set_position(1, (distance, 0.0, 0.0))
        ids = [ch.send(1.0 + 0.05 * k, 1, 0, payload) for k in range(20)]
        out = ch.advance(3.0)
    assert [o.packet_id for o in out] == ids
    assert np.allclose([o.delay_s * 1e6 for o in out], expected_us, atol=0.01)


def test_back_to_back_packet_timing(ns3) -> None:
    """The second of two packets queued together waits SIFS + ACK + DIFS + b slots, b uniform in 0..CWmin."""
    config = _config(standard="80211a", rate_control="constant", propagation="friis", fading="none")
    payload, distance = 300, 10.0
    prop_us = distance / C_M_PER_US
    airtime = ofdm_airtime_us(payload + OVERHEAD_BYTES, 6)
    base_us = SIFS_US + ofdm_airtime_us(ACK_BYTES, 6) + DIFS_US + airtime + 2 * prop_us
    slots = []
    with Ns3Channel(config, 1, seed=5) as ch:
        ch.set_position(1, (distance, 0.0, 0.0))
        for k in range(300):
            t = 1.0 + 0.02 * k
            first, second = ch.send(t, 1, 0, payload), ch.send(t, 1, 0, payload)
            got = {o.packet_id: o.send_time_s + o.delay_s for o in ch.advance(t + 0.02)}
            slots.append((got[second] - got[first]) * 1e6 - base_us)
    b = np.array(slots) / SLOT_US
    assert np.allclose(b, np.round(b), atol=0.01), "the extra wait is a whole number of slots"
    assert b.min() >= -0.01 and b.max() <= CW_MIN + 0.01
    # Uniform on 0..15: mean 7.5, std 4.6; 300 pairs give a standard error of 0.27 slots.
    assert b.mean() == pytest.approx(CW_MIN / 2, abs=1.2)
    assert len(np.unique(np.round(b))) >= 12


def test_delay_and_loss_grow_with_distance(ns3) -> None:
    """Default channel (802.11g, ideal rate control, log-distance + Rayleigh fading): a UAV flying away."""
    config = _config()
    results = [_run(config, d) for d in (10.0, 30.0, 50.0, 70.0)]
    means = [float(d.mean()) for d, _ in results]
    losses = [loss for _, loss in results]
    assert all(a < b for a, b in zip(means, means[1:])), means
    assert all(a <= b for a, b in zip(losses, losses[1:])), losses
    assert losses[0] < 0.01 and losses[-1] > 0.2, losses


def test_delay_grows_with_the_number_of_uavs_sharing_the_channel(ns3) -> None:
    config = _config()
    means = [float(_run(config, 20.0, n_uav=n, ticks=100)[0].mean()) for n in (1, 4, 10)]
    assert means[0] < means[1] < means[2], means
    assert means[2] > 3 * means[0], means


def test_same_seed_same_delays_other_seed_other_delays(ns3) -> None:
    config = _config()
    a, la = _run(config, 40.0, n_uav=2, ticks=50, seed=7)
    b, lb = _run(config, 40.0, n_uav=2, ticks=50, seed=7)
    c, _ = _run(config, 40.0, n_uav=2, ticks=50, seed=8)
    assert np.array_equal(a, b) and la == lb
    assert not (len(a) == len(c) and np.array_equal(a, c))


def test_out_of_range_packets_are_counted_lost_after_lost_after(ns3) -> None:
    config = _config(propagation="range", max_range=50.0, fading="none", lost_after=0.5)
    with Ns3Channel(config, 1, seed=1) as ch:
        ch.set_position(1, (80.0, 0.0, 0.0))
        pid = ch.send(1.0, 1, 0, 141)
        assert ch.advance(1.49) == [] and ch.pending == 1
        out = ch.advance(1.5)
    assert [(o.packet_id, o.lost) for o in out] == [(pid, True)] and math.isnan(out[0].delay_s)


def test_access_point_mode_delivers_after_association(ns3) -> None:
    config = _config(ground_role="ap")
    with Ns3Channel(config, 2, seed=1) as ch:
        for q in (1, 2):
            ch.set_position(q, (5.0 * q, 0.0, 1.0))
        ids = [ch.send(2.0, q, 0, 141) for q in (1, 2)] + [ch.send(2.0, 0, q, 716) for q in (1, 2)]
        out = ch.advance(3.0)
    assert sorted(o.packet_id for o in out if not o.lost) == ids
    assert all(0.0 < o.delay_s < 0.05 for o in out)  # four packets at once, through the AP's queue


def test_one_channel_at_a_time(ns3) -> None:
    with Ns3Channel(_config(), 1, seed=1):
        with pytest.raises(RuntimeError, match="another Ns3Channel"):
            Ns3Channel(_config(), 1, seed=2)
    Ns3Channel(_config(), 1, seed=2).close()
