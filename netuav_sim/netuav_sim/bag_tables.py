"""A recorded run as tidy tables: one CSV per message type, one row per message.

``evaluate_bag BAG --table DIR`` (``scripts/evaluate.sh BAG --table DIR``)
writes ``DIR/<package>__msg__<Type>.csv`` for every message type in the bag
(e.g. ``netuav_msgs__msg__UavState.csv``), rows in log-time order, columns:

``topic``
    the topic the message came on (one type may be on many topics);
``log_time_s``
    the recorder's receive time, s (Unix epoch);
then every field, flattened with dots (``position.x``, ``header.frame_id``):
    a ``builtin_interfaces`` Time or Duration becomes one float in seconds
    (``header.stamp``); an array becomes one JSON cell (a list of numbers,
    strings or, for an array of messages, of flattened objects).

CSV because neither pyarrow nor polars is a dependency; pandas or the csv
module reads it (README.md, "A five-minute tour").
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from netuav_bag.rosbag2 import Rosbag2McapReader
from netuav_common.stamps import stamp_seconds

__all__ = ["flatten_message", "table_name", "write_tables"]


def _is_message(value: Any) -> bool:
    return hasattr(value, "__slots__") and not isinstance(value, (str, bytes))


def _is_time(value: Any) -> bool:
    return list(getattr(value, "__slots__", ())) == ["sec", "nanosec"]


def _plain(value: Any) -> Any:
    """A field as JSON-able data: times in seconds, messages as flat dicts, arrays as lists."""
    if _is_time(value):
        return stamp_seconds(value)
    if _is_message(value):
        return flatten_message(value)
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        return [_plain(v) for v in (value.tolist() if hasattr(value, "tolist") else value)]
    return value


def _walk(msg: Any, prefix: str) -> Iterator[tuple[str, Any]]:
    for name in msg.__slots__:
        value = getattr(msg, name)
        key = f"{prefix}{name}"
        if _is_message(value) and not _is_time(value):
            yield from _walk(value, key + ".")
        else:
            plain = _plain(value)
            yield key, json.dumps(plain) if isinstance(plain, list) else plain


def flatten_message(msg: Any) -> dict[str, Any]:
    """``{dotted field: value}`` of one decoded message (see the module docstring)."""
    return dict(_walk(msg, ""))


def table_name(type_name: str) -> str:
    """File name of a message type's table: ``netuav_msgs/msg/UavState`` -> ``netuav_msgs__msg__UavState.csv``."""
    return type_name.replace("/", "__") + ".csv"


def write_tables(bag: str | Path, out_dir: str | Path) -> dict[str, tuple[Path, int]]:
    """Write every message type's table; returns ``{type: (path, rows)}``."""
    reader = Rosbag2McapReader(Path(bag))
    types = {topic: info.type for topic, info in reader.topics().items()}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, IO[str]] = {}
    writers: dict[str, csv.DictWriter[str]] = {}
    rows: dict[str, int] = {}
    try:
        for topic, msg, log_ns in reader.decoded():
            type_name = types[topic]
            row = {"topic": topic, "log_time_s": log_ns * 1e-9, **flatten_message(msg)}
            if type_name not in writers:
                files[type_name] = open(out / table_name(type_name), "w", newline="", encoding="utf-8")  # noqa: SIM115
                writers[type_name] = csv.DictWriter(files[type_name], fieldnames=list(row))
                writers[type_name].writeheader()
                rows[type_name] = 0
            writers[type_name].writerow(row)
            rows[type_name] += 1
    finally:
        for handle in files.values():
            handle.close()
    return {t: (out / table_name(t), n) for t, n in sorted(rows.items())}
