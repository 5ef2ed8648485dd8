"""Tests for netuav_netem.delay_models.

Statistical checks compare sample moments against independent oracles
(scipy.stats.truncnorm, closed forms) with tolerances of 5 standard errors
computed from the sample size; seeds are fixed, so the tests are deterministic.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from netuav_netem.delay_models import (
    PAPER_DOWNLINK,
    PAPER_UPLINK,
    ConstantDelay,
    DelayModel,
    GaussianDelay,
    ScheduledDelay,
    paper_downlink_switch,
)

N = 20_000
Z = 5.0  # tolerance in standard errors


def draw(model: DelayModel, n: int, seed: int, t: float = 0.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.array([model.sample(t, rng) for _ in range(n)])


def oracle(mean: float, std: float) -> stats.rv_continuous:
    return stats.truncnorm((0.0 - mean) / std, np.inf, loc=mean, scale=std)


def assert_moments_match(x: np.ndarray, dist: stats.rv_continuous) -> None:
    n = len(x)
    m, v, _, kurt_excess = (float(q) for q in dist.stats(moments="mvsk"))
    se_mean = math.sqrt(v / n)
    assert abs(x.mean() - m) < Z * se_mean, (x.mean(), m, se_mean)
    # Var(s^2) ~ (mu4 - sigma^4)/n = sigma^4 (kurt_excess + 2)/n; delta method for s.
    se_std = math.sqrt(v * v * (kurt_excess + 2.0) / n) / (2.0 * math.sqrt(v))
    assert abs(x.std(ddof=1) - math.sqrt(v)) < Z * se_std, (x.std(ddof=1), math.sqrt(v), se_std)


# --------------------------------------------------------------------- constant


def test_constant_delay() -> None:
    d = ConstantDelay(0.25)
    rng = np.random.default_rng(0)
    assert all(d.sample(t, rng) == 0.25 for t in (0.0, 1.0, 1e6))
    assert d.mean_at(3.0) == 0.25 and d.std_at(3.0) == 0.0
    assert d.describe() == {"type": "constant", "value": 0.25}


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf, "1", True])
def test_constant_delay_rejects_bad_values(bad: object) -> None:
    with pytest.raises(ValueError, match="delay_s"):
        ConstantDelay(bad)  # type: ignore[arg-type]


# --------------------------------------------------------------------- gaussian


def test_paper_presets_use_variance() -> None:
    assert PAPER_UPLINK.mean_s == 0.7
    assert PAPER_DOWNLINK.mean_s == 2.5
    assert PAPER_UPLINK.std_s == pytest.approx(math.sqrt(0.2))
    assert PAPER_DOWNLINK.std_s == pytest.approx(0.4472135955)
    assert PAPER_DOWNLINK.variance_s2 == pytest.approx(0.2)
    assert PAPER_UPLINK.mean_at(10.0) == 0.7 and PAPER_UPLINK.std_at(10.0) == pytest.approx(math.sqrt(0.2))


@pytest.mark.parametrize(
    ("mean", "std", "seed"),
    [
        (0.7, math.sqrt(0.2), 1),  # paper uplink: ~6% of mass below 0
        (2.5, math.sqrt(0.2), 2),  # paper downlink: truncation negligible
        (0.0, 1.0, 3),  # half-normal
        (-1.0, 0.5, 4),  # mean below zero: tail sampler
        (-3.0, 0.1, 5),  # 30 sigma below zero: must not hang
    ],
)
def test_gaussian_matches_truncnorm(mean: float, std: float, seed: int) -> None:
    model = GaussianDelay(mean, std)
    x = draw(model, N, seed)
    assert np.all(np.isfinite(x)) and np.all(x >= 0.0)
    dist = oracle(mean, std)
    assert_moments_match(x, dist)
    # Shape check as well: resampling (not clipping) gives no atom at 0.
    assert stats.kstest(x, dist.cdf).pvalue > 1e-4
    tm, ts = model.truncated_moments()
    assert tm == pytest.approx(float(dist.mean()), rel=1e-6)
    assert ts == pytest.approx(float(dist.std()), rel=1e-4)


def test_gaussian_extreme_negative_mean() -> None:
    # 100 sigma below zero: the output is ~Exponential(rate a/std); scipy's
    # higher moments are unreliable here, so check mean and std only, with the
    # standard errors of the exponential limit: se(mean) = s/sqrt(n) and,
    # from excess kurtosis 6, se(std) = s*sqrt(2/n).
    model = GaussianDelay(-10.0, 0.1)
    x = draw(model, N, 6)
    assert np.all(x >= 0.0)
    dist = oracle(-10.0, 0.1)
    m, s = float(dist.mean()), float(dist.std())
    assert abs(x.mean() - m) < Z * s / math.sqrt(N)
    assert abs(x.std(ddof=1) - s) < Z * s * math.sqrt(2.0 / N)
    tm, ts = model.truncated_moments()
    assert tm == pytest.approx(m, rel=1e-6) and ts == pytest.approx(s, rel=1e-4)


def test_gaussian_no_atom_at_zero() -> None:
    x = draw(GaussianDelay(0.0, 1.0), 5000, 7)
    assert np.count_nonzero(x == 0.0) == 0


def test_from_variance_equals_std_form() -> None:
    a = GaussianDelay.from_variance(1.5, 0.2)
    b = GaussianDelay(1.5, math.sqrt(0.2))
    assert draw(a, 100, 11).tolist() == draw(b, 100, 11).tolist()


def test_gaussian_zero_std() -> None:
    rng = np.random.default_rng(0)
    assert GaussianDelay(0.3, 0.0).sample(0.0, rng) == 0.3
    assert GaussianDelay(-0.3, 0.0).sample(0.0, rng) == 0.0
    assert GaussianDelay(-0.3, 0.0).truncated_moments() == (0.0, 0.0)


def test_gaussian_is_deterministic_per_seed() -> None:
    assert draw(PAPER_DOWNLINK, 50, 42).tolist() == draw(PAPER_DOWNLINK, 50, 42).tolist()
    assert draw(PAPER_DOWNLINK, 50, 42).tolist() != draw(PAPER_DOWNLINK, 50, 43).tolist()


def test_gaussian_validation_messages() -> None:
    with pytest.raises(ValueError, match=r"std_s must be >= 0, got -0\.1"):
        GaussianDelay(1.0, -0.1)
    with pytest.raises(ValueError, match="variance_s2 must be >= 0"):
        GaussianDelay.from_variance(1.0, -0.2)
    with pytest.raises(ValueError, match="mean_s must be finite"):
        GaussianDelay(math.nan, 0.1)


# --------------------------------------------------------------------- schedule


def test_schedule_switches_at_boundary() -> None:
    d = paper_downlink_switch(60.0)
    assert d.mean_at(0.0) == 1.5 and d.mean_at(59.999) == 1.5
    assert d.mean_at(60.0) == 2.5 and d.mean_at(1e4) == 2.5
    assert d.std_at(30.0) == pytest.approx(math.sqrt(0.2))
    assert d.mean_at(-5.0) == 1.5  # before the first start: first segment
    before = draw(d, N, 21, t=59.0)
    after = draw(d, N, 22, t=60.0)
    assert_moments_match(before, oracle(1.5, math.sqrt(0.2)))
    assert_moments_match(after, oracle(2.5, math.sqrt(0.2)))


def test_schedule_validation() -> None:
    c = ConstantDelay(0.0)
    with pytest.raises(ValueError, match="at least one"):
        ScheduledDelay([])
    with pytest.raises(ValueError, match=r"segments\[0\]\.start must be <= 0"):
        ScheduledDelay([(1.0, c)])
    with pytest.raises(ValueError, match="strictly increasing"):
        ScheduledDelay([(0.0, c), (5.0, c), (5.0, c)])
    with pytest.raises(ValueError, match=r"segments\[1\]\.model must be a DelayModel"):
        ScheduledDelay([(0.0, c), (5.0, 0.3)])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="switch_time_s must be > 0"):
        paper_downlink_switch(0.0)
