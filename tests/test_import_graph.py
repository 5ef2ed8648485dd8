"""No package imports itself in a circle; the estimator registry and interface import no method; the
simulator package does not import the paper's; no runtime package imports a test framework.

Static (reads the sources with scripts/lib/import_graph.py); runs no ROS.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts" / "lib"))
from import_graph import find_cycle, import_graph  # noqa: E402

PACKAGES = sorted(p for p in REPO.glob("netuav_*/netuav_*") if (p / "__init__.py").is_file())
TEST_FRAMEWORKS = ("pytest", "hypothesis")


def test_every_package_is_found():
    assert {"netuav_ground", "netuav_sim", "netuav_paper", "netuav_common"} <= {p.name for p in PACKAGES}


@pytest.mark.parametrize("package", PACKAGES, ids=lambda p: p.name)
def test_no_import_cycle(package: Path):
    assert find_cycle(import_graph(package)) is None


def test_no_runtime_package_imports_a_test_framework():
    """Test helpers live in netuav_testing (a test_depend only): what the nodes run never imports pytest."""
    found = []
    for package in (p for p in PACKAGES if p.name != "netuav_testing"):
        for path in sorted(package.rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                    [node.module or ""] if isinstance(node, ast.ImportFrom) else []
                found += [f"{path.relative_to(REPO)}: {n}" for n in names if n.split(".")[0] in TEST_FRAMEWORKS]
    assert not found, found


def test_the_estimator_registry_and_interface_import_no_method():
    graph = import_graph(REPO / "netuav_ground" / "netuav_ground")
    assert "netuav_ground.methods.online" in graph  # the walk sees the subpackage
    for consumer in ("netuav_ground.estimators", "netuav_ground.estimator_api"):
        assert not {m for m in graph[consumer] if m.startswith("netuav_ground.methods")}, consumer
    assert graph["netuav_ground.estimator_api"] <= {"netuav_ground.planning_model"}  # a leaf
    for method in (m for m in graph if m.startswith("netuav_ground.methods.")):
        assert "netuav_ground.estimators" not in graph[method], method


def test_netuav_sim_does_not_import_netuav_paper():
    """The paper's experiments sit on the simulator, never under it (netuav_paper depends on netuav_sim)."""
    imports = set()
    for path in (REPO / "netuav_sim").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                imports |= {(path.name, alias.name) for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                imports.add((path.name, node.module))
    assert any(name.startswith("netuav_sim") for _, name in imports)  # the walk sees the package's imports
    assert not {(f, name) for f, name in imports if name.split(".")[0] == "netuav_paper"}


def test_a_cycle_is_found(tmp_path: Path):
    """The checker itself: a lazy import back (inside a function) closes a circle."""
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
