"""Tests for netuav_netem.delay_spec: delay models built from plain specs, and their error messages."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from netuav_netem.delay_models import (
    PAPER_DOWNLINK,
    PAPER_UPLINK,
    ConstantDelay,
    DelayModel,
    GaussianDelay,
    paper_downlink_switch,
)
from netuav_netem.delay_spec import delay_model_from_spec
from netuav_netem.trace_delay import TraceDelay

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
    (tmp_path / "x.csv").write_text("delay_s\n0.1\n0.2\n", encoding="utf-8")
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
    one = tmp_path / "one.csv"
    one.write_text("delay_s\n0.1\n", encoding="utf-8")
    models: list[DelayModel] = [
        ConstantDelay(0.1),
        PAPER_UPLINK,
        paper_downlink_switch(),
        TraceDelay([0.1, 0.2], times_s=[0.0, 1.0]),
        TraceDelay.from_csv(one),
    ]
    for m in models:
        d = json.loads(json.dumps(m.describe()))
        assert d["type"] in ("constant", "gaussian", "schedule", "trace")
    g = PAPER_DOWNLINK.describe()
    assert g["mean"] == 2.5 and g["variance"] == pytest.approx(0.2)
