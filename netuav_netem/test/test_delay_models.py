"""Tests for netuav_netem.delay_models.

Statistical checks compare sample moments against independent oracles
(scipy.stats.truncnorm, closed forms) with tolerances of 5 standard errors
computed from the sample size; seeds are fixed, so the tests are deterministic.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from netuav_common.errors import TraceError
from netuav_netem.delay_models import (
    PAPER_DOWNLINK,
    PAPER_UPLINK,
    ConstantDelay,
    DelayModel,
    GaussianDelay,
    ScheduledDelay,
    TraceDelay,
    delay_model_from_spec,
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


# --------------------------------------------------------------------- trace


def test_trace_indexed_loop_and_hold() -> None:
    rng = np.random.default_rng(0)
    looped = TraceDelay([0.1, 0.2, 0.3])
    assert [looped.sample(0.0, rng) for _ in range(7)] == [0.1, 0.2, 0.3, 0.1, 0.2, 0.3, 0.1]
    held = TraceDelay([0.1, 0.2], loop=False)
    assert [held.sample(0.0, rng) for _ in range(4)] == [0.1, 0.2, 0.2, 0.2]
    assert held.exhausted
    held.reset()
    assert held.sample(0.0, rng) == 0.1 and not held.exhausted
    assert looped.mean_at(0.0) == pytest.approx(0.2)
    assert looped.std_at(0.0) == pytest.approx(float(np.std([0.1, 0.2, 0.3])))


def test_trace_timed_lookup_and_wrap() -> None:
    rng = np.random.default_rng(0)
    d = TraceDelay([0.5, 1.0, 2.0], times_s=[10.0, 11.0, 12.0])  # period 3 s by default
    at = [d.sample(t, rng) for t in (9.0, 10.0, 10.99, 11.0, 12.5, 12.999, 13.0, 14.2)]
    assert at == [0.5, 0.5, 0.5, 1.0, 2.0, 2.0, 0.5, 1.0]
    assert d.mean_at(11.5) == 1.0 and d.std_at(11.5) == 0.0
    nl = TraceDelay([0.5, 1.0], times_s=[0.0, 1.0], loop=False)
    assert nl.mean_at(100.0) == 1.0 and not nl.exhausted  # queries do not mutate
    assert nl.sample(100.0, rng) == 1.0 and nl.exhausted
    custom = TraceDelay([0.5, 1.0], times_s=[0.0, 1.0], period_s=5.0)
    assert custom.sample(4.9, rng) == 1.0 and custom.sample(5.0, rng) == 0.5


def test_trace_validation() -> None:
    with pytest.raises(ValueError, match="at least one"):
        TraceDelay([])
    with pytest.raises(ValueError, match=r"delays_s\[1\] must be >= 0"):
        TraceDelay([0.1, -0.1])
    with pytest.raises(ValueError, match="same length"):
        TraceDelay([0.1, 0.2], times_s=[0.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        TraceDelay([0.1, 0.2], times_s=[1.0, 1.0])
    with pytest.raises(ValueError, match="period_s must be > 0 and >= the trace span"):
        TraceDelay([0.1, 0.2], times_s=[0.0, 2.0], period_s=1.0)
    with pytest.raises(ValueError, match="period_s is only allowed"):
        TraceDelay([0.1], period_s=1.0)


def write(tmp_path: Path, text: str, name: str = "trace.csv") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_trace_from_csv_both_formats(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    single = write(tmp_path, "# measured\ndelay_s\n0.1\n\n0.2  # spike\n# end\n", "a.csv")
    d = TraceDelay.from_csv(single, loop=False)
    assert len(d) == 2 and [d.sample(0.0, rng) for _ in range(3)] == [0.1, 0.2, 0.2]
    assert d.describe()["file"] == str(single)
    timed = write(tmp_path, "time_s, delay_s\n0.0, 0.3\n0.5, 0.4\n", "b.csv")
    t = TraceDelay.from_csv(timed)
    assert t.sample(0.6, rng) == 0.4 and t.sample(0.1, rng) == 0.3


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("delay\n0.1\n", r"trace\.csv: line 1: bad header"),
        ("# c\ndelay_s\n0.1\n-0.2\n", r"trace\.csv: line 4: delay_s must be >= 0, got -0\.2"),
        ("delay_s\nnan\n", r"trace\.csv: line 2: delay_s must be finite"),
        ("delay_s\ninf\n", r"trace\.csv: line 2: delay_s must be finite"),
        ("delay_s\nabc\n", r"trace\.csv: line 2: delay_s 'abc' is not a number"),
        ("time_s,delay_s\n0,0.1\n0,0.2\n", r"trace\.csv: line 3: time_s must be strictly increasing"),
        ("time_s,delay_s\n0,0.1\n1\n", r"trace\.csv: line 3: expected 2 column"),
        ("delay_s\n", r"no data rows"),
        ("# only comments\n", r"no header"),
    ],
)
def test_trace_csv_errors_name_file_and_line(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        TraceDelay.from_csv(write(tmp_path, text))


def test_trace_csv_missing_file(tmp_path: Path) -> None:
    with pytest.raises(TraceError, match="nope.csv: delay trace file not found"):
        TraceDelay.from_csv(tmp_path / "nope.csv")


# --------------------------------------------------------------------- specs


def test_spec_gaussian_variance_and_std() -> None:
    a = delay_model_from_spec({"type": "gaussian", "mean": 2.5, "variance": 0.2})
    b = delay_model_from_spec({"type": "gaussian", "mean": 2.5, "std": math.sqrt(0.2)})
    assert isinstance(a, GaussianDelay) and isinstance(b, GaussianDelay)
    assert a.std_s == pytest.approx(b.std_s) == pytest.approx(0.4472135955)


def test_spec_constant_schedule_trace(tmp_path: Path) -> None:
    c = delay_model_from_spec({"type": "constant", "value": 0.0})
    assert isinstance(c, ConstantDelay) and c.delay_s == 0.0
    s = delay_model_from_spec(
        {
            "type": "schedule",
            "segments": [
                {"start": 0.0, "model": {"type": "gaussian", "mean": 1.5, "variance": 0.2}},
                {"start": 60.0, "model": {"type": "gaussian", "mean": 2.5, "variance": 0.2}},
            ],
        }
    )
    assert s.mean_at(59.0) == 1.5 and s.mean_at(60.0) == 2.5
    write(tmp_path, "delay_s\n0.1\n0.2\n", "x.csv")
    tr = delay_model_from_spec({"type": "trace", "file": "x.csv", "loop": False}, base_dir=tmp_path)
    assert isinstance(tr, TraceDelay) and len(tr) == 2 and not tr.loop
    inline = delay_model_from_spec({"type": "trace", "delays": [0.1, 0.2], "times": [0.0, 1.0]})
    assert inline.mean_at(1.5) == 0.2


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"type": "weird"}, r"d\.type must be one of \['constant', 'gaussian', 'schedule', 'trace'\]"),
        ({"mean": 1.0}, r"d\.type must be one of"),
        ({"type": "constant", "value": 0.1, "extra": 1}, r"d: unknown key\(s\) \['extra'\]"),
        ({"type": "constant"}, r"d: missing required key\(s\) \['value'\]"),
        ({"type": "gaussian", "mean": 1.0, "variance": -0.2}, r"d\.variance must be >= 0, got -0\.2"),
        ({"type": "gaussian", "mean": 1.0, "std": -0.1}, r"d\.std must be >= 0, got -0\.1"),
        ({"type": "gaussian", "mean": 1.0}, r"exactly one of 'variance' or 'std'"),
        ({"type": "gaussian", "mean": 1.0, "std": 1, "variance": 1}, r"exactly one of"),
        ({"type": "gaussian", "mean": "a", "std": 1}, r"d\.mean must be a number"),
        ({"type": "schedule", "segments": []}, r"d\.segments must be a non-empty list"),
        (
            {"type": "schedule", "segments": [{"start": 0, "model": {"type": "x"}}]},
            r"d\.segments\[0\]\.model\.type must be one of",
        ),
        (
            {"type": "schedule", "segments": [{"start": 1, "model": {"type": "constant", "value": 0}}]},
            r"d: segments\[0\]\.start must be <= 0",
        ),
        ({"type": "trace", "file": "does_not_exist.csv"}, r"delay trace file not found .*\(delay model d\)"),
        ({"type": "trace"}, r"exactly one of 'file' or 'delays'"),
        ({"type": "trace", "delays": [0.1], "loop": "yes"}, r"d\.loop must be true or false"),
        ({"type": "trace", "delays": [-1.0]}, r"d: delays_s\[0\] must be >= 0"),
        ([1, 2], r"d must be a mapping"),
    ],
)
def test_spec_errors(spec: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        delay_model_from_spec(spec, where="d")  # type: ignore[arg-type]


def test_describe_is_json_serialisable(tmp_path: Path) -> None:
    models: list[DelayModel] = [
        ConstantDelay(0.1),
        PAPER_UPLINK,
        paper_downlink_switch(),
        TraceDelay([0.1, 0.2], times_s=[0.0, 1.0]),
        TraceDelay.from_csv(write(tmp_path, "delay_s\n0.1\n")),
    ]
    for m in models:
        d = json.loads(json.dumps(m.describe()))
        assert d["type"] in ("constant", "gaussian", "schedule", "trace")
    g = PAPER_DOWNLINK.describe()
    assert g["mean"] == 2.5 and g["variance"] == pytest.approx(0.2)
