"""Typed reads of flat parameters: what is refused, and the unknown-name error."""

from __future__ import annotations

import pytest

from netuav_common.typed_params import as_bool, as_float, as_int, as_list, as_str, as_xy_pairs, with_defaults


def test_with_defaults_names_unknown_keys():
    """With defaults fills in and names unknown keys with their prefix."""
    assert with_defaults({"a": 2}, {"a": 1, "b": 3}) == {"a": 2, "b": 3}
    assert with_defaults({"use_sim_time": True}, {"a": 1})["use_sim_time"] is True  # every node has it
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) x\.c; allowed: x\.a, x\.b"):
        with_defaults({"c": 0}, {"a": 1, "b": 2}, prefix="x.", always_allowed=())
    with pytest.raises(ValueError, match="allowed: none"):
        with_defaults({"c": 0}, {}, always_allowed=())


@pytest.mark.parametrize(("read", "value", "expected"), [
    (as_int, 3, 3), (as_int, 3.0, 3), (as_float, 2, 2.0), (as_bool, False, False), (as_str, "x", "x"),
    (as_list, (1, 2), [1, 2]),
])
def test_accepted_values(read, value, expected):
    assert read({"k": value}, "k") == expected


@pytest.mark.parametrize(("read", "value"), [
    (as_int, True), (as_int, 2.5), (as_int, "3"), (as_float, True), (as_float, float("nan")), (as_float, "1"),
    (as_bool, 1), (as_bool, "true"), (as_str, 1), (as_list, "ab"), (as_list, 3),
])
def test_refused_values_name_the_key(read, value):
    with pytest.raises(ValueError, match="^k "):
        read({"k": value}, "k")


def test_xy_pairs_pair_the_flat_list_and_pad_with_the_origin():
    """[x1, y1, x2, y2] -> ((x1, y1), (x2, y2)); pairs past the end are (0, 0), extra pairs are not read."""
    assert as_xy_pairs({"p": [1, -2, 3.5, 4]}, "p", 3) == ((1.0, -2.0), (3.5, 4.0), (0.0, 0.0))
    assert as_xy_pairs({"p": [1, -2, 3.5, 4]}, "p", 1) == ((1.0, -2.0),)
    assert as_xy_pairs({"p": []}, "p", 2) == ((0.0, 0.0), (0.0, 0.0))


@pytest.mark.parametrize("value", [[1.0, 2.0, 3.0], [1.0, float("inf")], [1.0, True], "12", 3])
def test_xy_pairs_refuse_bad_lists_naming_the_key(value):
    with pytest.raises(ValueError, match="^p "):
        as_xy_pairs({"p": value}, "p", 2)
