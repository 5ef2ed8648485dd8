"""What a node's parameters are: name, default, description, range, and whether it may change live.

ROS-free: every node writes its parameters as one tuple of :class:`ParamSpec`
(the one place each default is written), :mod:`netuav_common.ros.parameters`
turns them into ``rcl_interfaces/ParameterDescriptor`` declarations, and
:func:`defaults_of` gives the configuration builders their defaults dict.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["ParamSpec", "defaults_of", "reference_table"]


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter.

    ``lo``/``hi`` bound a number (inclusive; None: unbounded on that side);
    ``live`` parameters may change while the node runs (through the on-set
    callback), every other one is declared read-only.
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    live: bool = False

    @property
    def kind(self) -> str:
        """bool | integer | double | string | array (the declared ROS type; arrays are dynamically typed)."""
        d = self.default
        if isinstance(d, bool):
            return "bool"
        if isinstance(d, int):
            return "integer"
        if isinstance(d, float):
            return "double"
        if isinstance(d, str):
            return "string"
        return "array"

    def coerce(self, value: Any) -> Any:
        """``value`` as this parameter's type where that loses nothing (an integer for a double)."""
        if self.kind == "double" and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        if self.kind == "array" and not isinstance(value, (str, bytes)) and hasattr(value, "__iter__"):
            return list(value)
        return value

    def range_text(self) -> str:
        """``[lo, hi]`` for the reference table, or ""."""
        if self.lo is None and self.hi is None:
            return ""
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"[{lo}, {hi}]"

    def bounds(self) -> tuple[float, float]:
        """(lo, hi) with infinities for open sides."""
        return (-math.inf if self.lo is None else self.lo, math.inf if self.hi is None else self.hi)


def reference_table(specs: tuple[ParamSpec, ...]) -> str:
    """A Markdown table of ``specs`` (docs/parameters.md and docs/interfaces.md are generated from it)."""
    rows = ["| parameter | type | default | range | live | description |", "|---|---|---|---|---|---|"]
    for s in specs:
        text = s.description.replace("|", "\\|")  # a literal | inside a Markdown table cell
        rows.append(f"| `{s.name}` | {s.kind} | `{s.default!r}` | {s.range_text()} | {'yes' if s.live else ''} "
                    f"| {text} |")
    return "\n".join(rows)


def defaults_of(specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """``{name: default}`` of ``specs``: the defaults dict the configuration builders fill in from."""
    return {s.name: s.default for s in specs}
