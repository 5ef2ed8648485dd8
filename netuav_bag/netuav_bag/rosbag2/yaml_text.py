"""YAML emission for metadata.yaml and the offered-QoS strings, with PyYAML.

Block style, keys in insertion order (rosbag2's own order), no line
folding; ``ros2 bag`` (yaml-cpp) and the independent readers parse it as
they parse rosbag2's own files.
"""

from __future__ import annotations

from typing import Any

import yaml

__all__ = ["yaml_dump"]


def yaml_dump(node: Any) -> str:
    """``node`` as block-style YAML (no trailing newline)."""
    return yaml.safe_dump(node, sort_keys=False, default_flow_style=False, width=2**31 - 1,
                          allow_unicode=True).rstrip("\n").removesuffix("\n...")
