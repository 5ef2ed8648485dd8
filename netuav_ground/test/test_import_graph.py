"""The package's import graph: no module imports, however indirectly or lazily, one that imports it back.

The estimator registry (netuav_ground.estimators) is a consumer that loads
methods by entry point; the methods import only the interface
(netuav_ground.estimator_api). Every import statement counts, those inside
functions too (a lazy import is still a circle to whoever reads the code).
"""

from __future__ import annotations

import ast
import importlib.metadata
from pathlib import Path

import pytest

from netuav_ground.estimators import BUILTIN_ESTIMATORS, ENTRY_POINT_GROUP, SHIPPED_MODULES

PACKAGE_DIR = Path(__file__).resolve().parents[1] / "netuav_ground"


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(root: Path) -> dict[str, set[str]]:
    """Module -> the modules of the same package it imports (``from . import x`` counts as ``pkg.x``)."""
    modules = {_module_name(p, root): p for p in root.rglob("*.py")}
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join([*anchor, *([base] if base else [])])
                targets = [base, *(f"{base}.{alias.name}" for alias in node.names)]
            graph[name] |= {t for t in targets if t in modules and t != name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle as ``[a, b, ..., a]``, or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (found := visit(start)):
            return found
    return None


def test_netuav_ground_has_no_import_cycle():
    graph = import_graph(PACKAGE_DIR)
    assert "netuav_ground.methods.online" in graph  # the walk sees the subpackage
    assert find_cycle(graph) is None


def test_the_registry_and_the_interface_import_no_method():
    graph = import_graph(PACKAGE_DIR)
    for consumer in ("netuav_ground.estimators", "netuav_ground.estimator_api"):
        assert not {m for m in graph[consumer] if m.startswith("netuav_ground.methods")}, consumer
    assert graph["netuav_ground.estimator_api"] <= {"netuav_ground.planning_model"}  # a leaf


def test_a_cycle_is_found(tmp_path: Path):
    """The checker itself: a lazy import back (inside a function) is a circle."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "registry.py").write_text("def load():\n    from .method import M\n    return M\n")
    (pkg / "method.py").write_text("from pkg.api import Base\n\nclass M(Base):\n    pass\n")
    (pkg / "api.py").write_text("from . import registry\n\nclass Base:\n    pass\n")
    cycle = find_cycle(import_graph(pkg))
    assert cycle is not None and cycle[0] == cycle[-1]
    assert set(cycle) == {"pkg.api", "pkg.registry", "pkg.method"}
    (pkg / "api.py").write_text("class Base:\n    pass\n")
    assert find_cycle(import_graph(pkg)) is None


@pytest.mark.parametrize("name", BUILTIN_ESTIMATORS)
def test_every_shipped_method_is_an_installed_entry_point(name: str):
    points = [ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
              if ep.name == name and ep.value.startswith(SHIPPED_MODULES)]
    assert len(points) == 1
    assert points[0].load().__module__ == points[0].value.partition(":")[0]
