"""The configuration validators: what they accept, and errors that name the value."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netuav_common.validation import check_keys, finite_float, nonneg_float, require_mapping, strict_bool


def test_finite_float_takes_real_numbers_only():
    assert finite_float(2, "a") == 2.0 and finite_float(np.float32(0.5), "a") == 0.5
    for bad, message in ((True, "a must be a number"), ("1.0", "a must be a number"), (None, "a must be a number"),
                         (math.nan, "a must be finite"), (-math.inf, "a must be finite")):
        with pytest.raises(ValueError, match=message):
            finite_float(bad, "a")


def test_nonneg_float_and_strict_bool():
    assert nonneg_float(0, "b") == 0.0
    with pytest.raises(ValueError, match=r"b must be >= 0, got -0\.5"):
        nonneg_float(-0.5, "b")
    assert strict_bool(False, "c") is False
    for bad in (0, 1, "true", None):
        with pytest.raises(ValueError, match="c must be true or false"):
            strict_bool(bad, "c")


def test_mapping_and_keys_name_where():
    spec = require_mapping({"x": 1}, "link")
    check_keys(spec, "link", required=["x"], optional=["y"])
    with pytest.raises(ValueError, match="link must be a mapping"):
        require_mapping([1], "link")
    with pytest.raises(ValueError, match=r"link: unknown key\(s\) \['z'\]; allowed keys are \['x', 'y'\]"):
        check_keys({"x": 1, "z": 2}, "link", required=["x"], optional=["y"])
    with pytest.raises(ValueError, match=r"link: missing required key\(s\) \['x'\]"):
        check_keys({"y": 1}, "link", required=["x"], optional=["y"])

