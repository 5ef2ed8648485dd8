"""Delay models from plain (JSON/YAML) specs: the ``delay`` key of a link.

All times are in seconds; errors name the key they come from.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from netuav_common.errors import TraceError
from netuav_common.validation import check_keys, finite_float, nonneg_float, require_mapping, strict_bool

from .delay_models import ConstantDelay, DelayModel, GaussianDelay, ScheduledDelay
from .trace_delay import TraceDelay

__all__ = ["DELAY_TYPES", "delay_model_from_spec"]

#: The ``type`` values of a delay spec.
DELAY_TYPES = ("constant", "gaussian", "schedule", "trace")


def delay_model_from_spec(
    spec: Mapping[str, Any],
    where: str = "delay",
    base_dir: str | Path | None = None,
) -> DelayModel:
    """Build a delay model from a plain (JSON/YAML) dict.

    Accepted forms (times in seconds)::

        {"type": "constant", "value": 0.0}
        {"type": "gaussian", "mean": 2.5, "variance": 0.2}   # paper notation
        {"type": "gaussian", "mean": 2.5, "std": 0.447}
        {"type": "schedule", "segments": [{"start": 0.0, "model": {...}}, ...]}
        {"type": "trace", "file": "x.csv", "loop": true, "period": 10.0}
        {"type": "trace", "delays": [0.1, 0.2], "times": [0.0, 0.5]}

    For ``gaussian`` exactly one of ``variance`` / ``std`` must be given.  For
    ``trace`` exactly one of ``file`` / ``delays``; ``times`` and ``period``
    are optional, ``loop`` defaults to true.

    Parameters
    ----------
    spec : mapping
        The specification.
    where : str, default "delay"
        Location of ``spec`` in the configuration, used in error messages
        (e.g. ``"uav1.downlink.delay"``).
    base_dir : str or Path, optional
        Directory that relative trace ``file`` paths are resolved against.

    Raises
    ------
    ValueError
        On an unknown type or key, a missing key, or an invalid value; the
        message names ``where`` and the offending parameter.
    """
    spec = require_mapping(spec, where)
    kind = spec.get("type")
    if kind not in DELAY_TYPES:
        raise ValueError(f"{where}.type must be one of {list(DELAY_TYPES)}, got {kind!r}")

    if kind == "constant":
        check_keys(spec, where, ["type", "value"])
        return ConstantDelay(nonneg_float(spec["value"], f"{where}.value"))

    if kind == "gaussian":
        check_keys(spec, where, ["type", "mean"], ["variance", "std"])
        mean = finite_float(spec["mean"], f"{where}.mean")
        has_var, has_std = "variance" in spec, "std" in spec
        if has_var == has_std:
            raise ValueError(f"{where}: give exactly one of 'variance' or 'std'")
        if has_var:
            return GaussianDelay.from_variance(mean, nonneg_float(spec["variance"], f"{where}.variance"))
        return GaussianDelay(mean, nonneg_float(spec["std"], f"{where}.std"))

    if kind == "schedule":
        check_keys(spec, where, ["type", "segments"])
        raw = spec["segments"]
        if not isinstance(raw, (list, tuple)) or len(raw) == 0:
            raise ValueError(f"{where}.segments must be a non-empty list, got {raw!r}")
        segments: list[tuple[float, DelayModel]] = []
        for i, seg in enumerate(raw):
            w = f"{where}.segments[{i}]"
            seg = require_mapping(seg, w)
            check_keys(seg, w, ["start", "model"])
            start = finite_float(seg["start"], f"{w}.start")
            segments.append((start, delay_model_from_spec(seg["model"], f"{w}.model", base_dir)))
        try:
            return ScheduledDelay(segments)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None

    # kind == "trace"
    check_keys(spec, where, ["type"], ["file", "delays", "times", "loop", "period"])
    loop = strict_bool(spec.get("loop", True), f"{where}.loop")
    period = spec.get("period")
    if period is not None:
        period = finite_float(period, f"{where}.period")
    if ("file" in spec) == ("delays" in spec):
        raise ValueError(f"{where}: give exactly one of 'file' or 'delays'")
    try:
        if "file" in spec:
            if "times" in spec:
                raise ValueError("'times' is only allowed with 'delays' (a file has its own)")
            fname = spec["file"]
            if not isinstance(fname, (str, Path)):
                raise ValueError(f"file must be a path string, got {fname!r}")
            path = Path(fname)
            if base_dir is not None and not path.is_absolute():
                path = Path(base_dir) / path
            try:
                return TraceDelay.from_csv(path, loop=loop, period_s=period)
            except TraceError as exc:  # the trace's own file and line, and the key that named it
                raise TraceError(f"{exc.what} (delay model {where})", exc.file, exc.place) from exc
        delays, times = spec["delays"], spec.get("times")
        if not isinstance(delays, (list, tuple)):
            raise ValueError(f"delays must be a list of numbers, got {delays!r}")
        if times is not None and not isinstance(times, (list, tuple)):
            raise ValueError(f"times must be a list of numbers, got {times!r}")
        return TraceDelay(delays, times, loop=loop, period_s=period)
    except (ValueError, OSError) as exc:
        raise ValueError(f"{where}: {exc}") from exc
