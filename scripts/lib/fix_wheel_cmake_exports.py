"""Point the ROS wheels' CMake exports at this interpreter's headers.

The ``*__rosidl_generator_pyExport.cmake`` files installed by the
``ros-jazzy-*`` wheels carry the include directories of the machine that
built the wheels (its Python and numpy headers). colcon cannot build an
interface package against them until they name this interpreter's. The
rewrite is idempotent.

Usage: python fix_wheel_cmake_exports.py PREFIX
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

import numpy

_INCLUDES = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES\s+")([^"]*)(")')


def rewrite(text: str, includes: str) -> str:
    """Return ``text`` with Python/numpy include directories replaced."""

    def fix(match: re.Match[str]) -> str:
        parts = match.group(2).split(";")
        if not any("python3" in p or "numpy" in p for p in parts):
            return match.group(0)
        return match.group(1) + includes + match.group(3)

    return _INCLUDES.sub(fix, text)


def main(prefix: str) -> int:
    includes = ";".join([sysconfig.get_paths()["include"], numpy.get_include()])
    changed = 0
    files = sorted(Path(prefix, "share").glob("*/cmake/*__rosidl_generator_pyExport.cmake"))
    for path in files:
        text = path.read_text()
        new = rewrite(text, includes)
        if new != text:
            path.write_text(new)
            changed += 1
    print(f"{len(files)} export files, {changed} rewritten to {includes}")
    return 0 if files else 1


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1]))
