"""The markers plugin: its markers registered, a marked test skipped with the reason just where the need is unmet."""

from __future__ import annotations

import importlib.util
import os

import pytest

MARKED = """
import pytest

@pytest.mark.needs_root
def test_root():
    pass

@pytest.mark.needs_system_ros
def test_system_ros():
    pass

@pytest.mark.needs_netns
def test_netns():
    pass

def test_plain():
    pass
"""


@pytest.fixture(autouse=True)
def _no_installed_plugins(monkeypatch: pytest.MonkeyPatch) -> None:
    """The inner pytest loads only this plugin (the installed ones take seconds to load)."""
    monkeypatch.setenv("PYTEST_DISABLE_PLUGIN_AUTOLOAD", "1")


def _run(pytester: pytest.Pytester) -> pytest.RunResult:
    """The tests above in a pytest of their own."""
    pytester.makepyfile(test_marked=MARKED)
    return pytester.runpytest("-p", "netuav_testing.markers", "--strict-markers", "-rs", "-p", "no:cacheprovider")


def _outcomes(pytester: pytest.Pytester) -> dict[str, str]:
    result = _run(pytester)
    outcomes = {}
    for report in result.reprec.getreports("pytest_runtest_logreport"):  # type: ignore[attr-defined]
        if report.when == "setup" and report.skipped or report.when == "call":
            outcomes[report.nodeid.split("::")[1]] = report.outcome
    return outcomes


def test_markers_are_registered(pytester: pytest.Pytester):
    """With --strict-markers an unknown marker is an error; ours collect and the unmarked test passes."""
    assert _outcomes(pytester)["test_plain"] == "passed"


def test_needs_root_runs_only_as_root(pytester: pytest.Pytester):
    assert _outcomes(pytester)["test_root"] == ("passed" if os.geteuid() == 0 else "skipped")


def test_needs_system_ros_runs_only_with_launch_ros(pytester: pytest.Pytester):
    here = all(importlib.util.find_spec(m) for m in ("launch", "launch_ros"))
    assert _outcomes(pytester)["test_system_ros"] == ("passed" if here else "skipped")


def test_needs_netns_is_left_to_the_fixture(pytester: pytest.Pytester):
    """The plugin cannot tell whether namespaces can be made; the test's own fixture skips when they cannot."""
    assert _outcomes(pytester)["test_netns"] == "passed"


def test_a_skip_names_its_reason(pytester: pytest.Pytester):
    result = _run(pytester)
    if os.geteuid() != 0:
        result.stdout.fnmatch_lines([f"*needs root (running as uid {os.geteuid()})*"])
    if not all(importlib.util.find_spec(m) for m in ("launch", "launch_ros")):
        result.stdout.fnmatch_lines(["*launch / launch_ros are not importable here*"])
