"""YAML emission in yaml-cpp's block style, so metadata.yaml and the QoS strings look like ``ros2 bag record``'s."""

from __future__ import annotations

import json
import re
from typing import Any

_PLAIN_RE = re.compile(r"^[A-Za-z_/][A-Za-z0-9_/.\-]*$")
_RESERVED = {"true", "false", "yes", "no", "on", "off", "null", "y", "n"}


def _scalar(value: Any) -> str:
    if value is None:
        return "~"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        if _PLAIN_RE.match(value) and value.lower() not in _RESERVED:
            return value
        return json.dumps(value)
    if isinstance(value, dict) and not value:
        return "{}"
    if isinstance(value, list) and not value:
        return "[]"
    raise TypeError(f"cannot emit {type(value).__name__} as a YAML scalar")


def _is_block(value: Any) -> bool:
    return isinstance(value, (dict, list)) and bool(value)


def _yaml_lines(node: Any, indent: int) -> list[str]:
    pad = " " * indent
    lines: list[str] = []
    if isinstance(node, dict):
        for key, value in node.items():
            if _is_block(value):
                lines.append(f"{pad}{_scalar(str(key))}:")
                lines.extend(_yaml_lines(value, indent + 2))
            else:
                lines.append(f"{pad}{_scalar(str(key))}: {_scalar(value)}")
    elif isinstance(node, list):
        for item in node:
            if _is_block(item):
                sub = _yaml_lines(item, indent + 2)
                sub[0] = pad + "- " + sub[0][indent + 2 :]
                lines.extend(sub)
            else:
                lines.append(f"{pad}- {_scalar(item)}")
    else:
        lines.append(pad + _scalar(node))
    return lines


def yaml_dump(node: Any) -> str:
    """Block-style YAML like ``YAML::Dump`` (no trailing newline)."""
    if not _is_block(node):
        return _scalar(node)
    return "\n".join(_yaml_lines(node, 0))
