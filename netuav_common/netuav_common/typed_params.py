"""Typed reads of flat parameters, with errors that name the parameter.

``int(params["mpc.horizon"])`` fails with "invalid literal for int()" and no
name; these helpers say which parameter and what is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from .errors import ConfigError
from .validation import finite_float, strict_bool

__all__ = ["as_bool", "as_float", "as_int", "as_list", "as_str", "as_xy_pairs", "with_defaults"]


def with_defaults(params: Mapping[str, Any], defaults: Mapping[str, Any], prefix: str = "",
                  always_allowed: tuple[str, ...] = ("use_sim_time",)) -> dict[str, Any]:
    """``params`` over ``defaults``; a name ``defaults`` lacks is an error listing the allowed ones.

    ``always_allowed`` names pass without a default (``use_sim_time``: rclpy
    gives it to every node). ``prefix`` is put before every name in the
    error (a compensation method's keys are ``estimator.<key>``).
    """
    unknown = sorted(set(params) - set(defaults) - set(always_allowed))
    if unknown:
        allowed = ", ".join(prefix + k for k in sorted(defaults)) or "none"
        raise ConfigError(f"unknown parameter(s) {', '.join(prefix + k for k in unknown)}; allowed: {allowed}")
    return {**defaults, **params}


def as_int(params: Mapping[str, Any], key: str) -> int:
    """``params[key]`` as an integer (bools and fractional numbers are refused)."""
    value = params[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) != int(value):
        raise ConfigError(f"{key} must be an integer, got {value!r}")
    return int(value)


def as_float(params: Mapping[str, Any], key: str) -> float:
    """``params[key]`` as a finite float (bools and strings are refused)."""
    return finite_float(params[key], key)


def as_bool(params: Mapping[str, Any], key: str) -> bool:
    """``params[key]`` as a bool (true/false only)."""
    return strict_bool(params[key], key)


def as_str(params: Mapping[str, Any], key: str) -> str:
    """``params[key]`` as a string."""
    value = params[key]
    if not isinstance(value, str):
        raise ConfigError(f"{key} must be a string, got {value!r}")
    return value


def as_list(params: Mapping[str, Any], key: str) -> list[Any]:
    """``params[key]`` as a list (a ROS array parameter)."""
    value = params[key]
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ConfigError(f"{key} must be a list, got {value!r}")
    return list(value)


def as_xy_pairs(params: Mapping[str, Any], key: str, count: int) -> tuple[tuple[float, float], ...]:
    """``count`` (x, y) pairs from the flat list ``[x1, y1, x2, y2, ...]`` at ``key``; pairs past its end are (0, 0).

    Raises
    ------
    ConfigError
        For an odd length or a non-finite value, naming ``key``.
    """
    flat = as_list(params, key)
    values = [as_float({key: v}, key) for v in flat]
    if len(values) % 2 or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{key} must be finite [x1, y1, x2, y2, ...], got {flat!r}")
    pairs = list(zip(values[0::2], values[1::2], strict=True))
    return tuple(pairs[i] if i < len(pairs) else (0.0, 0.0) for i in range(count))
