"""flat_parameters on a stand-in node (no rclpy needed)."""

from __future__ import annotations

from array import array
from types import SimpleNamespace

from netuav_common.ros_params import flat_parameters


class _FakeNode:
    def __init__(self, values):
        self._values = values

    def get_parameters_by_prefix(self, prefix):
        return {k: SimpleNamespace(value=v) for k, v in self._values.items() if k.startswith(prefix)}


def test_flattens_and_drops_builtins():
    node = _FakeNode({"use_sim_time": False, "start_type_description_service": True,
                      "qos_overrides./x.publisher.depth": 5, "mpc.horizon": 20,
                      "reference.target": array("d", [2.0, -2.0]), "profiles": ("a", "b")})
    assert flat_parameters(node) == {"mpc.horizon": 20, "reference.target": [2.0, -2.0], "profiles": ["a", "b"]}


def test_typed_reads_name_the_parameter():
    import pytest

    from netuav_common.typed_params import as_bool, as_float, as_int, as_list, as_str

    p = {"mpc.horizon": "abc", "n": 3, "x": 2, "flag": "yes", "name": 5, "items": 7, "frac": 2.5, "nan": float("nan")}
    for read, key in ((as_int, "mpc.horizon"), (as_int, "frac"), (as_float, "nan"), (as_bool, "flag"),
                      (as_str, "name"), (as_list, "items")):
        with pytest.raises(ValueError, match=key.replace(".", r"\.")):
            read(p, key)
    assert as_int(p, "n") == 3 and as_float(p, "x") == 2.0 and isinstance(as_float(p, "x"), float)


def test_with_defaults_fills_in_and_names_unknown_parameters():
    import pytest

    from netuav_common.typed_params import with_defaults

    assert with_defaults({"a": 2, "use_sim_time": True}, {"a": 1, "b": 3}) == {"a": 2, "b": 3, "use_sim_time": True}
    with pytest.raises(ValueError, match="unknown parameter.*zz.*allowed: a, b"):
        with_defaults({"zz": 1}, {"a": 1, "b": 3})
