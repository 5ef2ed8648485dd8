"""Parameters as ROS names them (flat, dotted) and as YAML nests them, both ways."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["flatten_parameters", "nest_parameters"]


def flatten_parameters(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested YAML parameters as ROS's dotted names: ``{"a": {"b": 1}}`` -> ``{"a.b": 1}``."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten_parameters(value, name + "."))
        else:
            flat[name] = value
    return flat


def nest_parameters(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Dotted names nested into dicts, the inverse of :func:`flatten_parameters`."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        node = out
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out
