"""ParamSpec: types, coercion, defaults, and the reference table."""

from __future__ import annotations

from netuav_common.param_specs import ParamSpec, defaults_of, reference_table


def test_defaults_are_the_specs_own():
    """The defaults dict a builder fills in from is each spec's default, in declaration order."""
    specs = (ParamSpec("a", 1.0, "A", 0.0, live=True), ParamSpec("b", [1, 2], "B"))
    assert defaults_of(specs) == {"a": 1.0, "b": [1, 2]} and list(defaults_of(specs)) == ["a", "b"]
    assert [(s.name, s.kind, s.live, s.lo) for s in specs] == [("a", "double", True, 0.0), ("b", "array", False, None)]


def test_values_are_coerced_without_loss():
    """An integer for a double is taken and arrays become lists."""
    assert ParamSpec("x", 1.0, "").coerce(2) == 2.0 and isinstance(ParamSpec("x", 1.0, "").coerce(2), float)
    assert ParamSpec("x", 1, "").coerce(True) is True  # a bool is not silently an integer
    assert ParamSpec("x", [0.0], "").coerce((1.0, 2.0)) == [1.0, 2.0]


def test_the_reference_table_escapes_pipes_and_shows_ranges():
    table = reference_table((ParamSpec("mode", "a", "a | b"), ParamSpec("q", 2.0, "w", 0.0, None, True)))
    assert "a \\| b" in table and "| `q` | double | `2.0` | [0, inf] | yes | w |" in table
