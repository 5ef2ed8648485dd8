"""Fixtures for the cross-package tests: isolated DDS domains and processes."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

# support/ for the helpers, the repository root for the bench harness (bench/).
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).parent))

from support.domains import claim_domain  # noqa: E402
from support.processes import REPO, ProcessGroup, ros_env, run_script  # noqa: E402

pytest_plugins = ["netuav_common.pytest_environment"]

# Never let discovery leave this machine, whatever the caller's shell had.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


@pytest.fixture
def ros_domain(monkeypatch: pytest.MonkeyPatch):
    """A ROS_DOMAIN_ID of this test's own, also set for this process."""
    with claim_domain() as domain:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"])
        yield domain


@pytest.fixture
def processes():
    """Start children with ``processes.start``; all are stopped after the test."""
    with ProcessGroup() as group:
        yield group


@pytest.fixture
def rclpy_context(ros_domain):
    """An initialised rclpy context on the test's domain."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain)
    yield context
    rclpy.shutdown(context=context)


@dataclass(frozen=True)
class GraphRun:
    """One recorded run of the default scenario, shared by the tests that only read it."""

    out: Path
    returncode: int
    stdout: str
    stderr: str

    @property
    def bag(self) -> Path:
        return self.out / "bag"


@pytest.fixture(scope="session")
def recorded_graph_run(tmp_path_factory: pytest.TempPathFactory) -> GraphRun:
    """``scripts/run_graph.sh`` on step.yaml (online LS-SVR, learning pair by pair) for 40 s, once per session."""
    out = tmp_path_factory.mktemp("graph") / "run"
    cmd = [str(REPO / "scripts" / "run_graph.sh"), "--config", str(REPO / "netuav_sim" / "config" / "step.yaml"),
           "--duration", "40", "--out", str(out), "--mode", "online"]
    with claim_domain() as domain:
        proc = run_script(cmd, env=ros_env(domain), timeout=150)
    return GraphRun(out, proc.returncode, proc.stdout, proc.stderr)
