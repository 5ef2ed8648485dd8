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
