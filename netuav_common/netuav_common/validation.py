"""Validators of configuration values, with errors that name the value.

One set for every configuration reader (delay and loss models, links, the
ns-3 channel, typed parameter reads): a value is checked where it is read,
and the error says which one and what is allowed, e.g. ``uav3.uplink.delay.std
must be >= 0, got -0.1``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .errors import ConfigError

__all__ = ["check_keys", "finite_float", "int_at_least", "nonneg_float", "positive_float", "require_mapping",
           "strict_bool"]


def require_mapping(spec: Any, where: str) -> Mapping[str, Any]:
    """``spec`` if it is a mapping; else an error naming ``where``."""
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where} must be a mapping (dict), got {type(spec).__name__}")
    return spec


def check_keys(spec: Mapping[str, Any], where: str, required: Sequence[str], optional: Sequence[str] = ()) -> None:
    """Reject unknown keys and report missing ones, naming ``where``."""
    allowed = list(required) + list(optional)
    unknown = sorted(str(k) for k in spec if k not in allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; allowed keys are {sorted(allowed)}")
    missing = [k for k in required if k not in spec]
    if missing:
        raise ConfigError(f"{where}: missing required key(s) {missing}")


def finite_float(value: Any, name: str) -> float:
    """A finite real number as float.

    Bools are refused: YAML/JSON ``true`` silently becoming 1.0 hides
    configuration mistakes.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    return out


def nonneg_float(value: Any, name: str) -> float:
    """A finite real number >= 0 as float."""
    out = finite_float(value, name)
    if out < 0.0:
        raise ConfigError(f"{name} must be >= 0, got {out!r}")
    return out


def positive_float(value: Any, name: str) -> float:
    """A finite real number > 0 as float (no bools)."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating)) \
        and math.isfinite(value) and value > 0
    if not ok:
        raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def int_at_least(value: Any, name: str, low: int) -> int:
    """An integer (not a bool) >= ``low``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ConfigError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def strict_bool(value: Any, name: str) -> bool:
    """``value`` if it is a bool (true/false only: no 0/1, no strings)."""
    if not isinstance(value, bool):
        raise ConfigError(f"{name} must be true or false, got {value!r}")
    return value
