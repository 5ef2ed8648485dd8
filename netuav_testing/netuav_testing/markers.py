"""Pytest markers for tests that need something of the machine, and the skips they imply.

Each test suite's conftest loads this with ``pytest_plugins = ["netuav_testing.markers"]``. A test marked

* ``needs_root`` is skipped unless the effective user is root;
* ``needs_netns`` runs only where network namespaces and veth pairs can be made (the test's own fixture
  skips with the reason when ``ip netns add`` fails);
* ``needs_system_ros`` is skipped unless ``launch`` and ``launch_ros`` import (a system ROS 2 install;
  they are not on PyPI).

The skip reasons appear in the suite's closing summary (``scripts/lib/junit_summary.py``).
"""

from __future__ import annotations

import importlib.util
import os
from typing import Any

import pytest

__all__ = ["MARKERS", "pytest_configure", "pytest_runtest_setup"]

MARKERS = {
    "needs_root": "needs root (mounts, network namespaces)",
    "needs_netns": "needs network namespaces and veth pairs",
    "needs_system_ros": "needs launch / launch_ros (a system ROS 2 install; not on PyPI)",
}


def _missing(marker: str) -> str | None:
    """Why ``marker``'s need is not met here, or None."""
    if marker == "needs_root" and os.geteuid() != 0:
        return f"needs root (running as uid {os.geteuid()})"
    if marker == "needs_system_ros" and not all(importlib.util.find_spec(m) for m in ("launch", "launch_ros")):
        return "launch / launch_ros are not importable here (not on PyPI; a system ROS 2 install has them)"
    return None


def pytest_configure(config: Any) -> None:
    for name, text in MARKERS.items():
        config.addinivalue_line("markers", f"{name}: {text}")


def pytest_runtest_setup(item: Any) -> None:
    for marker in MARKERS:
        if item.get_closest_marker(marker) is not None and (reason := _missing(marker)) is not None:
            pytest.skip(reason)
