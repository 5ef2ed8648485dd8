"""Fixtures for the cross-package tests: isolated DDS domains and processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

# support/ for the helpers, the repository root for the bench harness (bench/).
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).parent))

from support.domains import claim_domain  # noqa: E402
from support.foxglove_live import LiveRun, choreography, free_port  # noqa: E402
from support.netns import two_hosts  # noqa: E402, F401 - the two-host fixture of the netns tests
from support.processes import REPO, ProcessGroup, ros_env, wait_until  # noqa: E402

pytest_plugins = ["netuav_testing.markers"]

# Never let discovery leave this machine, whatever the caller's shell had.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """With ``--dist loadgroup``: a module's tests on one worker, and the shared graph run's readers on one."""
    for item in items:
        group = "recorded_graph_run" if "recorded_graph_run" in getattr(item, "fixturenames", ()) else \
            item.nodeid.split("::", 1)[0]
        item.add_marker(pytest.mark.xdist_group(group))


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
    live: LiveRun  # what the Foxglove clients saw during it

    @property
    def bag(self) -> Path:
        return self.out / "bag"


@pytest.fixture(scope="session")
def recorded_graph_run(tmp_path_factory: pytest.TempPathFactory) -> GraphRun:
    """``scripts/run_graph.sh`` on step.yaml (online LS-SVR, learning pair by pair) for 40 s, once per session.

    With the Foxglove bridge: Foxglove clients connect, crowd, stall and vanish
    while it runs (:func:`support.foxglove_live.choreography`), one graph run
    for both sets of tests. A failed choreography is kept in ``live.error``
    for the bridge's tests; the others read the run as before.
    """
    out = tmp_path_factory.mktemp("graph") / "run"
    live = LiveRun(out=out, port=free_port())
    cmd = [str(REPO / "scripts" / "run_graph.sh"), "--config", str(REPO / "netuav_sim" / "config" / "step.yaml"),
           "--duration", "40", "--out", str(out), "--mode", "online", "--foxglove", str(live.port)]
    with claim_domain() as domain:
        proc = subprocess.Popen(cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, start_new_session=True)
        try:
            log = out / "logs" / "foxglove_bridge.log"
            if wait_until(lambda: log.exists() and "listening on" in log.read_text(), 60.0):
                try:
                    choreography(live)
                except Exception as exc:  # noqa: BLE001 - the bridge's tests report it; the run goes on
                    live.error = f"{type(exc).__name__}: {exc}"
            else:
                live.error = f"the bridge never listened (see {log})"
            stdout, stderr = proc.communicate(timeout=150)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                stdout, stderr = proc.communicate(timeout=60)
    return GraphRun(out, proc.returncode, stdout, stderr, live)
