"""The bag tests need ROS 2 message definitions (share dirs); point AMENT_PREFIX_PATH at them."""

from __future__ import annotations

import pytest
from sample_bags import ROS_PREFIX


@pytest.fixture(autouse=True)
def ament_prefix(monkeypatch: pytest.MonkeyPatch) -> str:
    if ROS_PREFIX is None:
        pytest.skip("no ROS 2 share dirs installed")
    monkeypatch.setenv("AMENT_PREFIX_PATH", ROS_PREFIX)
    return ROS_PREFIX
