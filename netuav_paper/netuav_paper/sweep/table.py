"""The study's results on disk: ``results.csv`` (one row per task) and ``tasks/<task_key>.json``.

Rows are written as tasks finish: the task's JSON first (atomically), then its
row, appended and flushed, so a killed study loses only the tasks in flight.
The columns are ``task_key``, ``label``, the task's parameters, ``error``
(empty when the task succeeded) and its flat metrics; a row that brings a new
column, or replaces a failed task's row, rewrites the file atomically.
``--resume`` reads the table back and skips every key whose error is empty.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

__all__ = ["ResultsTable", "finite_json", "read_table", "RESULTS_CSV", "TASKS_DIR"]

RESULTS_CSV = "results.csv"
TASKS_DIR = "tasks"
_FIRST = ("task_key", "label")


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else "nan"
    if isinstance(value, list):
        return json.dumps(value)
    return str(value)


def read_table(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """Columns and rows (as text) of a results table."""
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


def finite_json(value: Any) -> Any:
    """``value`` with every non-finite float as None (JSON has no NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    return value


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


class ResultsTable:
    """``results.csv`` and ``tasks/`` in ``out``.

    Parameters
    ----------
    out : Path
        The study's directory.
    param_columns : iterable of str
        Parameter columns, after ``task_key`` and ``label``.
    resume : bool
        Keep the rows already there (else the directory must hold no table).
    keep : set of str, optional
        On resume, the keys to keep (the study's tasks); other rows (another
        code digest or study) are dropped from the table, their JSON stays.
    """

    def __init__(self, out: Path, param_columns: Iterable[str], resume: bool, keep: set[str] | None = None) -> None:
        self.path = out / RESULTS_CSV
        self.tasks_dir = out / TASKS_DIR
        if self.path.exists() and not resume:
            raise FileExistsError(f"{self.path} exists: pass --resume to continue that study, or choose another --out")
        self.tasks_dir.mkdir(parents=True, exist_ok=True)
        self.columns = [*_FIRST, *param_columns, "error"]
        self.rows: dict[str, dict[str, str]] = {}
        self.dropped = 0
        if self.path.exists():
            columns, rows = read_table(self.path)
            self.columns += [c for c in columns if c not in self.columns]
            for row in rows:
                if keep is None or row["task_key"] in keep:
                    self.rows[row["task_key"]] = row
                else:
                    self.dropped += 1
        self._rewrite()

    def done_keys(self) -> set[str]:
        """Keys of the tasks that succeeded."""
        return {k for k, row in self.rows.items() if not row.get("error")}

    def add(self, key: str, label: str, params: Mapping[str, Any], error: str, metrics: Mapping[str, Any],
            result: Mapping[str, Any] | None) -> None:
        """Record one finished task: its JSON, then its row."""
        doc = {"task_key": key, "label": label, "params": dict(params), "error": error, "result": result}
        _write_atomic(self.tasks_dir / f"{key}.json", json.dumps(finite_json(doc)) + "\n")
        row = {"task_key": key, "label": label, **{k: _cell(v) for k, v in params.items()}, "error": error,
               **{k: _cell(v) for k, v in metrics.items()}}
        new_columns = [c for c in row if c not in self.columns]
        replaced = key in self.rows
        self.rows[key] = row
        if new_columns or replaced:
            self.columns += new_columns
            self._rewrite()
        else:
            with self.path.open("a", newline="") as f:
                csv.DictWriter(f, self.columns).writerow(row)
                f.flush()
                os.fsync(f.fileno())

    def _rewrite(self) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, self.columns)
            writer.writeheader()
            writer.writerows(self.rows.values())
        os.replace(tmp, self.path)

    def result(self, key: str) -> dict[str, Any] | None:
        """The stored result of a finished task (from its JSON), None if it failed or is missing."""
        path = self.tasks_dir / f"{key}.json"
        if not path.is_file():
            return None
        doc: dict[str, Any] = json.loads(path.read_text())
        return None if doc.get("error") else doc.get("result")
