"""ParamSpec: types, coercion, and the defaults/docs pairing."""

from __future__ import annotations

import pytest

from netuav_common.param_specs import ParamDoc, ParamSpec, reference_table, specs_from


def test_every_default_needs_a_doc():
    """Specs pair every default with its doc and refuse a missing one."""
    specs = specs_from({"a": 1.0, "b": [1, 2]}, {"a": ParamDoc("A", 0.0, live=True), "b": ParamDoc("B")})
    assert [(s.name, s.kind, s.live, s.lo) for s in specs] == [("a", "double", True, 0.0), ("b", "array", False, None)]
    with pytest.raises(ValueError, match="undocumented \\['b'\\]"):
        specs_from({"a": 1.0, "b": 2}, {"a": ParamDoc("A")})
    with pytest.raises(ValueError, match="without a default \\['c'\\]"):
        specs_from({"a": 1.0}, {"a": ParamDoc("A"), "c": ParamDoc("C")})


def test_values_are_coerced_without_loss():
    """An integer for a double is taken and arrays become lists."""
    assert ParamSpec("x", 1.0, "").coerce(2) == 2.0 and isinstance(ParamSpec("x", 1.0, "").coerce(2), float)
    assert ParamSpec("x", 1, "").coerce(True) is True  # a bool is not silently an integer
    assert ParamSpec("x", [0.0], "").coerce((1.0, 2.0)) == [1.0, 2.0]


def test_the_reference_table_escapes_pipes_and_shows_ranges():
    table = reference_table((ParamSpec("mode", "a", "a | b"), ParamSpec("q", 2.0, "w", 0.0, None, True)))
    assert "a \\| b" in table and "| `q` | double | `2.0` | [0, inf] | yes | w |" in table
