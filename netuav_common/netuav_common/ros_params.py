"""A node's parameters as the flat dict the configuration builders take.

Kept free of rclpy imports: it only calls ``node.get_parameters_by_prefix``.
"""

from __future__ import annotations

from array import array
from typing import Any, Protocol

__all__ = ["ROS_BUILTIN_PARAMETERS", "flat_parameters"]

#: Parameters rclpy declares on every node itself; not scenario settings.
ROS_BUILTIN_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service"})


class _HasParameters(Protocol):
    def get_parameters_by_prefix(self, prefix: str) -> dict[str, Any]: ...


def flat_parameters(node: _HasParameters) -> dict[str, Any]:
    """``{dotted name: python value}`` of every parameter given to ``node``.

    rclpy's own parameters and ``qos_overrides.*`` are left out; arrays come
    back as lists.
    """
    out: dict[str, Any] = {}
    for name, param in node.get_parameters_by_prefix("").items():
        if name in ROS_BUILTIN_PARAMETERS or name.startswith("qos_overrides."):
            continue
        value = param.value
        if isinstance(value, (array, tuple)):
            value = list(value)
        out[name] = value
    return out
