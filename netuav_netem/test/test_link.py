"""Tests for netuav_netem.link."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from netuav_netem.delay_models import PAPER_DOWNLINK, ConstantDelay, GaussianDelay
from netuav_netem.link import LinkModel, Transit, link_from_spec, link_rng
from netuav_netem.loss_models import BernoulliLoss, NoLoss

Z = 5.0
C0 = {"type": "constant", "value": 0}


def test_transit_delivered_constant_delay() -> None:
    link = LinkModel(ConstantDelay(0.5), rng=np.random.default_rng(0))
    tr = link.transmit(10.0)
    assert tr == Transit(send_time_s=10.0, delay_s=0.5, release_time_s=10.5, dropped=False, reason="")
    assert tr.delivered


def test_cut_window_half_open_and_precedence() -> None:
    link = LinkModel(ConstantDelay(0.1), BernoulliLoss(1.0), cut_windows=[(5.0, 7.0)], rng=np.random.default_rng(0))
    assert link.transmit(4.99).reason == "loss"
    assert link.transmit(5.0).reason == "link_cut"  # start is inside
    assert link.transmit(6.5).reason == "link_cut"
    assert link.transmit(7.0).reason == "loss"  # end is outside
    nol = LinkModel(ConstantDelay(0.1), NoLoss(), [(5.0, 7.0), (6.0, math.inf)], rng=1)
    assert nol.transmit(4.0).reason == ""
    cut = nol.transmit(1e9)
    assert cut.dropped and cut.reason == "link_cut"
    assert cut.delay_s == 0.1 and cut.release_time_s == pytest.approx(1e9 + 0.1)


def test_bernoulli_loss_rate_through_link() -> None:
    n, p = 20_000, 0.2
    link = LinkModel(ConstantDelay(0.0), BernoulliLoss(p), rng=link_rng(3, 0, "uplink"))
    reasons = [link.transmit(i * 0.1).reason for i in range(n)]
    rate = reasons.count("loss") / n
    assert set(reasons) <= {"", "loss"}
    assert abs(rate - p) <= Z * math.sqrt(p * (1 - p) / n)


def test_link_delay_distribution() -> None:
    n = 20_000
    link = link_from_spec({"delay": {"type": "gaussian", "mean": 2.5, "variance": 0.2}}, 1, 0, "downlink")
    d = np.array([link.transmit(0.1 * i).delay_s for i in range(n)])
    dist = stats.truncnorm(-2.5 / math.sqrt(0.2), np.inf, loc=2.5, scale=math.sqrt(0.2))
    assert abs(d.mean() - dist.mean()) < Z * dist.std() / math.sqrt(n)
    assert stats.kstest(d, dist.cdf).pvalue > 1e-4


def test_link_rng_reproducible_and_independent() -> None:
    def draws(seed: int, uav: int, direction: str) -> np.ndarray:
        return link_rng(seed, uav, direction).standard_normal(5000)

    a = draws(7, 1, "uplink")
    assert np.array_equal(a, draws(7, 1, "uplink"))
    others = [draws(7, 1, "downlink"), draws(7, 2, "uplink"), draws(8, 1, "uplink")]
    for o in others:
        assert not np.array_equal(a, o)
        # Independent streams: correlation within 5 standard errors of 0.
        assert abs(np.corrcoef(a, o)[0, 1]) < Z / math.sqrt(len(a))
    # Not the same stream as a plain child of SeedSequence(seed).
    plain = np.random.default_rng(np.random.SeedSequence(7).spawn(2)[1]).standard_normal(5000)
    assert not np.array_equal(a, plain)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((1, 0, "sideways"), r"direction must be one of \['uplink', 'downlink'\]"),
        ((-1, 0, "uplink"), r"seed must be a non-negative integer"),
        ((1, 1.5, "uplink"), r"uav_id must be a non-negative integer"),
    ],
)
def test_link_rng_validation(args: tuple[object, object, str], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        link_rng(*args)  # type: ignore[arg-type]


def test_same_seed_same_transits_and_common_random_numbers() -> None:
    spec = {"delay": {"type": "gaussian", "mean": 0.7, "variance": 0.2}}
    lossy = dict(spec, loss={"type": "bernoulli", "p": 0.3}, cut_windows=[[2.0, 4.0]])
    times = [0.05 * i for i in range(200)]
    link_a = link_from_spec(spec, 5, 0, "uplink")
    link_b = link_from_spec(spec, 5, 0, "uplink")
    a = [link_a.transmit(t) for t in times]
    b = [link_b.transmit(t) for t in times]
    assert a == b
    other = link_from_spec(spec, 5, 1, "uplink")
    assert [other.transmit(t).delay_s for t in times] != [x.delay_s for x in b]
    # Adding loss and a cut must not change any packet's sampled delay.
    link_lossy = link_from_spec(lossy, 5, 0, "uplink")
    c = [link_lossy.transmit(t) for t in times]
    assert [x.delay_s for x in c] == [x.delay_s for x in b]
    assert {x.reason for x in c} == {"", "loss", "link_cut"}
    assert all(x.reason == "link_cut" for x in c if 2.0 <= x.send_time_s < 4.0)


def test_gaussian_delays_reorder_packets() -> None:
    # Documented behaviour: not FIFO. At 10 Hz with std 0.447 s, overtaking is common.
    link = LinkModel(PAPER_DOWNLINK, rng=link_rng(0, 0, "downlink"))
    rel = [link.transmit(0.1 * i).release_time_s for i in range(500)]
    assert rel != sorted(rel)


def test_link_model_validation() -> None:
    with pytest.raises(ValueError, match="rng is required"):
        LinkModel(ConstantDelay(0.0))
    with pytest.raises(ValueError, match="delay must be a DelayModel"):
        LinkModel(0.5, rng=0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="loss must be a LossModel"):
        LinkModel(ConstantDelay(0.0), 0.1, rng=0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"cut_windows\[0\]\.end must be > start"):
        LinkModel(ConstantDelay(0.0), cut_windows=[(3.0, 3.0)], rng=0)
    with pytest.raises(ValueError, match="send_time_s must be finite"):
        LinkModel(ConstantDelay(0.0), rng=0).transmit(math.nan)


def test_link_from_spec_full_and_describe(tmp_path: Path) -> None:
    (tmp_path / "t.csv").write_text("delay_s\n0.2\n0.4\n", encoding="utf-8")
    spec = {
        "delay": {"type": "trace", "file": "t.csv"},
        "loss": {"type": "gilbert_elliott", "p_good_to_bad": 0.1, "p_bad_to_good": 0.5},
        "cut_windows": [[10.0, 20.0], [30.0, math.inf]],
    }
    link = link_from_spec(spec, 0, 2, "downlink", base_dir=tmp_path)
    assert link.cut_windows == [(10.0, 20.0), (30.0, math.inf)]
    assert link.is_cut(15.0) and not link.is_cut(25.0) and link.is_cut(1e6)
    assert [link.transmit(t).delay_s for t in (0.0, 0.1, 0.2)] == [0.2, 0.4, 0.2]
    desc = link.describe()
    assert desc["delay"]["type"] == "trace" and desc["loss"]["type"] == "gilbert_elliott"
    json.dumps(LinkModel(GaussianDelay(1.0, 0.1), cut_windows=[(0.0, 1.0)], rng=0).describe())


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"loss": {"type": "none"}}, r"uav3\.uplink: missing required key\(s\) \['delay'\]"),
        ({"delay": C0, "jitter": 1}, r"uav3\.uplink: unknown key\(s\) \['jitter'\]"),
        ({"delay": {"type": "gaussian", "mean": 1, "std": -0.1}}, r"uav3\.uplink\.delay\.std must be >= 0, got -0\.1"),
        ({"delay": C0, "loss": {"type": "x"}}, r"uav3\.uplink\.loss\.type must be one of"),
        ({"delay": C0, "cut_windows": [[1.0]]}, r"uav3\.uplink\.cut_windows\[0\] must be a \[start, end\] pair"),
        ({"delay": C0, "cut_windows": [[2.0, 1.0]]}, r"uav3\.uplink\.cut_windows\[0\]\.end must be > start"),
        ({"delay": C0, "cut_windows": [["a", 1.0]]}, r"uav3\.uplink\.cut_windows\[0\]\.start must be a number"),
        ({"delay": C0, "cut_windows": {"a": 1}}, r"uav3\.uplink\.cut_windows must be a list"),
    ],
)
def test_link_from_spec_errors(spec: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        link_from_spec(spec, 0, 3, "uplink")


def test_link_from_spec_custom_where_and_direction() -> None:
    with pytest.raises(ValueError, match=r"cfg\.links\[0\]: unknown key"):
        link_from_spec({"delay": {"type": "constant", "value": 0}, "x": 0}, 0, 0, "uplink", where="cfg.links[0]")
    with pytest.raises(ValueError, match="direction must be one of"):
        link_from_spec({"delay": {"type": "constant", "value": 0}}, 0, 0, "up")


def test_fifo_link_never_reorders_and_only_delays_overtakers() -> None:
    """Against the same draws on an independent link: release = running max of send + delay."""
    spec = {"delay": {"type": "gaussian", "mean": 2.5, "variance": 0.2}}
    fifo = link_from_spec({**spec, "order": "fifo"}, seed=3, uav_id=1, direction="downlink")
    free = link_from_spec(spec, seed=3, uav_id=1, direction="downlink")
    sends = [0.1 * k for k in range(500)]
    free_release = np.array([free.transmit(t).release_time_s for t in sends])
    fifo_transits = [fifo.transmit(t) for t in sends]
    fifo_release = np.array([tr.release_time_s for tr in fifo_transits])
    assert np.any(np.diff(free_release) < 0)  # the independent link does reorder at this spread
    assert np.all(np.diff(fifo_release) >= 0)
    np.testing.assert_allclose(fifo_release, np.maximum.accumulate(free_release), atol=1e-12)
    for tr, t in zip(fifo_transits, sends, strict=True):
        assert tr.delay_s == pytest.approx(tr.release_time_s - t)
    assert fifo.describe()["order"] == "fifo"


def test_unknown_link_order_is_refused() -> None:
    with pytest.raises(ValueError, match=r"uav1\.uplink\.order must be one of independent, fifo"):
        link_from_spec({"delay": {"type": "constant", "value": 0.0}, "order": "lifo"}, 0, 1, "uplink")
