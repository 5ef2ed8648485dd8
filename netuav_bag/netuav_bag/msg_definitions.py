"""Message definitions and type hashes from installed ROS 2 share directories.

No rclpy: the ament resource index and the installed ``.msg`` / ``.json``
files are read directly.

``message_definition`` reproduces the text rosbag2 (Jazzy) stores as the MCAP
schema data of a ``ros2msg`` schema, i.e. the algorithm of
rosbag2_cpp/src/rosbag2_cpp/message_definitions/local_message_definition_source.cpp
(formerly rosbag2_storage_mcap/src/message_definition_cache.cpp):

* the root text is the root ``.msg`` file verbatim (comments included);
* dependencies are found with the regex
  ``(?:^|\\n)\\s*([a-zA-Z0-9_/]+)(?:\\[[^\\]]*\\])?\\s+`` minus the builtin
  primitives; a name without ``/`` is relative to the package of the file it
  appears in; names are kept as written (``pkg/Type``, not ``pkg/msg/Type``);
* each file's dependencies are visited in sorted (``std::set``) order,
  depth first, each dependency once for the whole definition;
* each dependency is appended as ``"\\n" + "=" * 80 + "\\n" + "MSG: " + name +
  "\\n" + text``.

One deliberate extension: a bare ``Header`` that is not a message of the same
package resolves to ``std_msgs/Header`` (ROS 1 shorthand).  rosbag2 itself
would look for ``<pkg>/Header`` and fall back to IDL; rosidl rejects such
.msg files anyway, so no installed ROS 2 type is affected.
"""

from __future__ import annotations

import json
import os
import re
from functools import lru_cache
from pathlib import Path

__all__ = [
    "PRIMITIVE_TYPES",
    "find_share_dir",
    "message_definition",
    "split_type_name",
    "type_hash",
]

# rosbag2: PRIMITIVE_TYPES in local_message_definition_source.cpp
PRIMITIVE_TYPES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
    }
)

# rosbag2: MSG_FIELD_TYPE_REGEX (ECMAScript, no multiline: ^ is start of text)
_MSG_FIELD_TYPE_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_ROS_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_NO_NAMESPACE_RE = re.compile(rf"^({_ROS_NAME})/({_ROS_NAME})$")
_WITH_NAMESPACE_RE = re.compile(rf"^({_ROS_NAME})/({_ROS_NAME})/({_ROS_NAME})$")
_DELIMITER = "=" * 80 + "\n"
_MAX_DEPTH = 50


def _env_prefixes() -> tuple[str, ...]:
    raw = os.environ.get("AMENT_PREFIX_PATH", "")
    return tuple(p for p in raw.split(os.pathsep) if p)


def _resolve_prefixes(prefixes: list[str] | None) -> tuple[str, ...]:
    return tuple(prefixes) if prefixes is not None else _env_prefixes()


def find_share_dir(package: str, prefixes: list[str] | None = None) -> Path:
    """Share directory of ``package`` per the ament resource index.

    ``prefixes`` defaults to ``AMENT_PREFIX_PATH`` (``os.pathsep`` separated);
    the first prefix holding
    ``share/ament_index/resource_index/packages/<package>`` wins.
    """
    searched = _resolve_prefixes(prefixes)
    for prefix in searched:
        marker = Path(prefix, "share", "ament_index", "resource_index", "packages", package)
        if marker.exists():
            return Path(prefix, "share", package)
    raise LookupError(
        f"package {package!r} not found in the ament index of prefixes {list(searched)!r}"
        + ("" if searched else " (AMENT_PREFIX_PATH is empty or unset)")
    )


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``"pkg/msg/Type"`` or ``"pkg/Type"`` -> ``(pkg, namespace, Type)``."""
    m = _WITH_NAMESPACE_RE.match(type_name)
    if m:
        return m.group(1), m.group(2), m.group(3)
    m = _NO_NAMESPACE_RE.match(type_name)
    if m:
        return m.group(1), "msg", m.group(2)
    raise ValueError(f"invalid ROS type name {type_name!r} (expected 'pkg/msg/Type' or 'pkg/Type')")


def _read_interface_file(type_name: str, ext: str, prefixes: tuple[str, ...]) -> str:
    package, namespace, name = split_type_name(type_name)
    try:
        share = find_share_dir(package, list(prefixes))
    except LookupError as exc:
        raise LookupError(f"cannot resolve type {type_name!r}: {exc}") from None
    path = share / namespace / f"{name}{ext}"
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise LookupError(
            f"cannot resolve type {type_name!r}: {path} does not exist (prefixes searched: {list(prefixes)!r})"
        ) from None


def _msg_exists(type_name: str, prefixes: tuple[str, ...]) -> bool:
    try:
        package, namespace, name = split_type_name(type_name)
        return (find_share_dir(package, list(prefixes)) / namespace / f"{name}.msg").is_file()
    except (LookupError, ValueError):
        return False


def _parse_dependencies(text: str, package: str, prefixes: tuple[str, ...]) -> list[str]:
    deps: set[str] = set()
    for m in _MSG_FIELD_TYPE_RE.finditer(text):
        field_type = m.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        if "/" not in field_type:
            relative = f"{package}/{field_type}"
            if field_type == "Header" and not _msg_exists(relative, prefixes):
                relative = "std_msgs/Header"
            deps.add(relative)
        else:
            deps.add(field_type)
    # std::set<std::string> iterates in byte order; Python's str sort agrees
    # for ASCII names.
    return sorted(deps)


@lru_cache(maxsize=512)
def _load_spec(type_name: str, prefixes: tuple[str, ...]) -> tuple[str, tuple[str, ...]]:
    text = _read_interface_file(type_name, ".msg", prefixes)
    package = split_type_name(type_name)[0]
    return text, tuple(_parse_dependencies(text, package, prefixes))


@lru_cache(maxsize=256)
def _full_text(type_name: str, prefixes: tuple[str, ...]) -> str:
    seen: set[str] = set()

    def append_recursive(name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f"reached max recursion depth resolving definition of {type_name!r}")
        text, deps = _load_spec(name, prefixes)
        parts = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                parts.append("\n" + _DELIMITER + "MSG: " + dep + "\n")
                parts.append(append_recursive(dep, depth - 1))
        return "".join(parts)

    return append_recursive(type_name, _MAX_DEPTH)


def message_definition(type_name: str, prefixes: list[str] | None = None) -> str:
    """Full concatenated ``ros2msg`` definition of ``type_name`` as rosbag2 stores it.

    ``type_name`` is ``"pkg/msg/Type"`` (or ``"pkg/Type"``).  Raises
    ``LookupError`` naming the type and the prefixes searched when the type or
    one of its dependencies is not installed; ``ValueError`` for a malformed
    name.  Results are cached per (type, prefixes).
    """
    split_type_name(type_name)
    return _full_text(type_name, _resolve_prefixes(prefixes))


@lru_cache(maxsize=512)
def _type_hash(type_name: str, prefixes: tuple[str, ...]) -> str:
    package, namespace, name = split_type_name(type_name)
    raw = _read_interface_file(type_name, ".json", prefixes)
    data = json.loads(raw)
    hashes = data.get("type_hashes") or []
    full_name = f"{package}/{namespace}/{name}"
    for entry in hashes:
        if entry.get("type_name") == full_name and entry.get("hash_string"):
            return str(entry["hash_string"])
    if hashes and hashes[0].get("hash_string"):
        return str(hashes[0]["hash_string"])
    raise LookupError(f"no type hash for {type_name!r} in {namespace}/{name}.json")


def type_hash(type_name: str, prefixes: list[str] | None = None) -> str:
    """RIHS01 type hash of ``type_name`` from ``<share>/msg/Type.json``."""
    return _type_hash(type_name, _resolve_prefixes(prefixes))
