"""A digest of the source files the reproduction's numbers depend on.

``scripts/reproduce.sh`` writes it into ``summary.json``; a test compares
the committed ``docs/reproduce/summary.json`` with today's sources, so the
report in the repository is always the code's. The files are those of every
``netuav_*`` module that the experiment runner imports, found by importing it
in a fresh interpreter (so the caller's own imports do not count), and
hashed by module name and content (the same in the source tree and in a
colcon install). The shipped estimators load by entry point when a run
selects them, so they are loaded here too (not a plugin: the digest must not
depend on what else is installed).
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

__all__ = ["dependency_files", "source_digest"]

_LIST_MODULES = (
    "import json, sys\n"
    "import netuav_paper.runners, netuav_paper.reproduce\n"
    "from netuav_ground.estimators import BUILTIN_ESTIMATORS, estimator_factory\n"
    "for name in BUILTIN_ESTIMATORS: estimator_factory(name)\n"
    "print(json.dumps({n: m.__file__ for n, m in sys.modules.items()\n"
    "                  if n.split('.')[0].startswith('netuav_') and getattr(m, '__file__', None)}))\n"
)


def dependency_files() -> dict[str, Path]:
    """Module name -> file of every ``netuav_*`` module the experiments import."""
    out = subprocess.run([sys.executable, "-c", _LIST_MODULES], capture_output=True, text=True, check=True,
                         timeout=120)
    last = out.stdout.strip().splitlines()[-1]  # pybullet prints a banner first
    return {name: Path(path) for name, path in json.loads(last).items()}


def source_digest() -> str:
    """``sha256:<hex>`` over (module name, file content) in name order."""
    h = hashlib.sha256()
    for name, path in sorted(dependency_files().items()):
        h.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return "sha256:" + h.hexdigest()


if __name__ == "__main__":
    print(source_digest())
