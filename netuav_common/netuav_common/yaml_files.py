"""Reading a YAML file netuav did not necessarily write: bounded in size and expansion, errors as one line.

Every YAML reader (scenario, study, a bag's metadata.yaml) loads through
:func:`load_yaml_file`, so a missing file, a binary one, a syntax error (with
its line and column) and an alias bomb (a few lines that expand to billions of
nodes) are refused the same way, as the reader's :class:`~netuav_common.errors.NetuavError`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError, NetuavError

__all__ = ["load_yaml_file", "MAX_YAML_BYTES", "MAX_YAML_NODES"]

#: Configuration files and metadata.yaml are small; a bigger one is refused before it is read.
MAX_YAML_BYTES = 16 << 20
#: Nodes a document may expand to, counting every alias as the copy it stands for.
MAX_YAML_NODES = 200_000


def load_yaml_file(path: str | os.PathLike[str], error: type[NetuavError] = ConfigError, kind: str = "YAML file",
                   max_bytes: int = MAX_YAML_BYTES) -> Any:
    """The document in ``path``; any problem with the file raises ``error`` naming it, the place and ``kind``."""
    p = Path(path)
    try:
        if not p.is_file():
            raise error(f"{kind} not found" if not p.exists() else f"not a regular file (expected a {kind})", p)
        size = p.stat().st_size
        if size > max_bytes:
            raise error(f"{size} bytes; expected a {kind} of at most {max_bytes} bytes", p)
        raw = p.read_bytes()
    except OSError as exc:
        raise error(f"cannot be read ({exc.strerror or exc})", p) from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"not UTF-8 text (expected a {kind})", p, f"offset {exc.start}") from exc
    try:
        doc = yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        place = f"line {mark.line + 1} column {mark.column + 1}" if mark else None
        raise error(f"not valid YAML: {exc.problem or exc.context}", p, place) from exc
    except yaml.YAMLError as exc:
        raise error(f"not valid YAML: {exc}", p) from exc
    except RecursionError as exc:  # PyYAML's composer recurses per nesting level
        raise error("not valid YAML: nested too deeply", p) from exc
    _check_expansion(doc, p, error)
    return doc


def _check_expansion(doc: Any, path: Path, error: type[NetuavError]) -> None:
    """Refuse a document whose aliases expand it past :data:`MAX_YAML_NODES` (walks at most that many)."""
    count = 0
    stack = [doc]
    while stack:
        node = stack.pop()
        count += 1
        if count > MAX_YAML_NODES:
            raise error(f"expands to more than {MAX_YAML_NODES} values (YAML aliases?); expected a plain document",
                        path)
        if isinstance(node, dict):
            stack.extend(node.keys())
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
