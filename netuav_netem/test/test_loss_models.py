"""Tests for netuav_netem.loss_models against closed-form oracles.

Tolerances are 5 standard errors computed from the sample size (and, for the
Markov chain, from its autocorrelation); seeds are fixed.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from netuav_netem.loss_models import (
    BernoulliLoss,
    GilbertElliottLoss,
    LossModel,
    NoLoss,
    loss_model_from_spec,
)

Z = 5.0


def run(model: LossModel, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.array([model.drop(rng) for _ in range(n)], dtype=bool)


def burst_lengths(lost: np.ndarray) -> np.ndarray:
    """Lengths of maximal runs of True."""
    padded = np.concatenate(([False], lost, [False])).astype(np.int8)
    edges = np.diff(padded)
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


def test_no_loss() -> None:
    assert not run(NoLoss(), 1000, 0).any()
    assert NoLoss().loss_rate() == 0.0 and NoLoss().describe() == {"type": "none"}


@pytest.mark.parametrize("p", [0.0, 0.05, 0.5, 1.0])
def test_bernoulli_rate(p: float) -> None:
    n = 50_000
    x = run(BernoulliLoss(p), n, 1)
    se = math.sqrt(p * (1 - p) / n)
    assert abs(x.mean() - p) <= Z * se


@pytest.mark.parametrize("bad", [-0.01, 1.01, math.nan, "0.1"])
def test_bernoulli_validation(bad: object) -> None:
    with pytest.raises(ValueError, match=r"p must"):
        BernoulliLoss(bad)  # type: ignore[arg-type]


def ge_rate_se(m: GilbertElliottLoss, n: int) -> float:
    """Asymptotic standard error of the sample loss rate of the chain.

    The state indicator has lag-k autocorrelation rho**k with
    rho = 1 - p_gb - p_bg, so Var(mean) ~ [r(1-r) + 2 (lb-lg)^2 pi(1-pi) rho/(1-rho)] / n.
    """
    r = m.loss_rate()
    pi = m.pi_bad
    rho = 1.0 - m.p_good_to_bad - m.p_bad_to_good
    dl = m.loss_in_bad - m.loss_in_good
    return math.sqrt((r * (1 - r) + 2 * dl * dl * pi * (1 - pi) * rho / (1 - rho)) / n)


@pytest.mark.parametrize(
    ("pgb", "pbg", "lg", "lb", "init"),
    [
        (0.02, 0.25, 0.0, 1.0, "good"),  # classic Gilbert
        (0.1, 0.5, 0.0, 1.0, "stationary"),
        (0.05, 0.2, 0.01, 0.6, "bad"),  # Gilbert-Elliott with partial loss
    ],
)
def test_gilbert_elliott_long_run_rate(pgb: float, pbg: float, lg: float, lb: float, init: str) -> None:
    n = 200_000
    m = GilbertElliottLoss(pgb, pbg, lg, lb, initial_state=init)
    pi_bad = pgb / (pgb + pbg)
    expected = pi_bad * lb + (1 - pi_bad) * lg
    assert m.loss_rate() == pytest.approx(expected)
    x = run(m, n, 7)
    assert abs(x.mean() - expected) <= Z * ge_rate_se(m, n)


def test_gilbert_mean_burst_length() -> None:
    pbg = 0.25
    m = GilbertElliottLoss(0.02, pbg)
    bursts = burst_lengths(run(m, 200_000, 3))
    assert m.mean_bad_sojourn == pytest.approx(1 / pbg)
    # Bursts are bad-state sojourns: i.i.d. geometric, mean 1/p, var (1-p)/p^2.
    se = math.sqrt((1 - pbg) / pbg**2 / len(bursts))
    assert abs(bursts.mean() - 1 / pbg) <= Z * se
    assert len(bursts) > 1000


def test_gilbert_elliott_is_bursty_and_reproducible() -> None:
    m = GilbertElliottLoss(0.02, 0.25)
    a = run(m, 5000, 11)
    m.reset()
    b = run(m, 5000, 11)
    assert (a == b).all()
    # A Bernoulli stream with the same rate would have mean burst ~1/(1-r) ~ 1.08.
    assert burst_lengths(a).mean() > 2.0


def test_gilbert_elliott_validation() -> None:
    with pytest.raises(ValueError, match=r"p_good_to_bad must be in \[0, 1\], got 1\.5"):
        GilbertElliottLoss(1.5, 0.1)
    with pytest.raises(ValueError, match="p_bad_to_good must be in"):
        GilbertElliottLoss(0.1, -0.1)
    with pytest.raises(ValueError, match="loss_in_bad must be in"):
        GilbertElliottLoss(0.1, 0.1, loss_in_bad=2.0)
    with pytest.raises(ValueError, match=r"p_good_to_bad \+ p_bad_to_good must be > 0"):
        GilbertElliottLoss(0.0, 0.0)
    with pytest.raises(ValueError, match="initial_state must be one of"):
        GilbertElliottLoss(0.1, 0.1, initial_state="ugly")


def test_spec_parsing() -> None:
    assert isinstance(loss_model_from_spec(None), NoLoss)
    assert isinstance(loss_model_from_spec({"type": "none"}), NoLoss)
    b = loss_model_from_spec({"type": "bernoulli", "p": 0.1})
    assert isinstance(b, BernoulliLoss) and b.p == 0.1
    g = loss_model_from_spec(
        {"type": "gilbert_elliott", "p_good_to_bad": 0.01, "p_bad_to_good": 0.3, "loss_in_bad": 0.9}
    )
    assert isinstance(g, GilbertElliottLoss) and g.loss_in_bad == 0.9 and g.loss_in_good == 0.0
    for m in (NoLoss(), b, g):
        assert json.loads(json.dumps(m.describe()))["type"] in ("none", "bernoulli", "gilbert_elliott")


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"type": "burst"}, r"l\.type must be one of \['none', 'bernoulli', 'gilbert_elliott'\]"),
        ({"type": "bernoulli"}, r"l: missing required key\(s\) \['p'\]"),
        ({"type": "bernoulli", "p": 0.1, "q": 1}, r"l: unknown key\(s\) \['q'\]"),
        ({"type": "bernoulli", "p": 1.2}, r"l\.p must be in \[0, 1\], got 1\.2"),
        ({"type": "none", "p": 0.1}, r"l: unknown key"),
        (
            {"type": "gilbert_elliott", "p_good_to_bad": 0.0, "p_bad_to_good": 0.0},
            r"l: p_good_to_bad \+ p_bad_to_good must be > 0",
        ),
        (
            {"type": "gilbert_elliott", "p_good_to_bad": 0.1, "p_bad_to_good": 0.1, "initial_state": 3},
            r"l\.initial_state must be one of",
        ),
        ("bernoulli", r"l must be a mapping"),
    ],
)
def test_spec_errors(spec: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        loss_model_from_spec(spec, where="l")  # type: ignore[arg-type]
