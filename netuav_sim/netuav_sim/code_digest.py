"""A digest of the netuav source files a program's numbers depend on.

:func:`code_digest` imports the given modules in a fresh interpreter (so the
caller's own imports do not count), loads every shipped estimator (they load
by entry point when a run selects one; not a plugin: the digest must not
depend on what else is installed), and hashes every ``netuav_*`` module then
loaded by module name and content (the same in the source tree and in a
colcon install). :data:`GRAPH_MODULES` are what a graph run executes and the
in-process simulator that re-runs it (``netuav_paper.source_digest`` names the
reproduction's).
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

__all__ = ["GRAPH_MODULES", "code_digest", "dependency_files", "graph_digest"]

#: The nodes of a graph run (their node modules: the console entry points import them late) and the simulator.
GRAPH_MODULES = ("netuav_ground.ground_station_node", "netuav_vehicle.vehicle_node", "netuav_vehicle.fleet_node",
                 "netuav_netem.relay_node", "netuav_bag.recorder_node", "netuav_sim.lockstep_clock",
                 "netuav_sim.simulator")

_LIST_MODULES = (
    "import importlib, json, sys\n"
    "for name in sys.argv[1:]: importlib.import_module(name)\n"
    "from netuav_ground.estimators import BUILTIN_ESTIMATORS, estimator_factory\n"
    "for name in BUILTIN_ESTIMATORS: estimator_factory(name)\n"
    "print(json.dumps({n: m.__file__ for n, m in sys.modules.items()\n"
    "                  if n.split('.')[0].startswith('netuav_') and getattr(m, '__file__', None)}))\n"
)


def dependency_files(modules: Sequence[str]) -> dict[str, Path]:
    """Module name -> file of every ``netuav_*`` module that importing ``modules`` (and the estimators) loads."""
    out = subprocess.run([sys.executable, "-c", _LIST_MODULES, *modules], capture_output=True, text=True,
                         check=True, timeout=120)
    last = out.stdout.strip().splitlines()[-1]  # pybullet prints a banner first
    return {name: Path(path) for name, path in json.loads(last).items()}


def code_digest(modules: Sequence[str]) -> str:
    """``sha256:<hex>`` over (module name, file content) in name order."""
    h = hashlib.sha256()
    for name, path in sorted(dependency_files(modules).items()):
        h.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return "sha256:" + h.hexdigest()


def graph_digest() -> str:
    """The digest of what a graph run executes (:data:`GRAPH_MODULES`): a bag's experiment names it."""
    return code_digest(GRAPH_MODULES)
