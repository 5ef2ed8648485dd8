"""The reproduction's digest covers the shipped estimators, which load by entry point (not by import)."""

from __future__ import annotations

import importlib.metadata

from netuav_ground.estimators import ENTRY_POINT_GROUP, SHIPPED_MODULES
from netuav_paper.source_digest import reproduction_files
from netuav_sim.code_digest import GRAPH_MODULES, dependency_files


def test_every_shipped_estimator_module_is_digested():
    shipped = {ep.value.partition(":")[0] for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
               if ep.value.startswith(SHIPPED_MODULES)}
    files = reproduction_files()
    assert len(shipped) == 7 and shipped <= set(files)
    assert all(name.startswith("netuav_") for name in files)
    assert not any(name.startswith("netuav_estimator_example") for name in files)  # a plugin is not the code's
    assert {"netuav_paper.runners", "netuav_sim.simulator"} <= set(files)


def test_a_graph_runs_digest_covers_the_nodes_and_the_simulator():
    files = dependency_files(GRAPH_MODULES)
    assert set(GRAPH_MODULES) <= set(files)
    assert not any(name.startswith("netuav_paper") for name in files)  # the graph runs no experiment code
