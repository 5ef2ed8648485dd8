"""The references r(t): the waypoint lookup at one time and over a horizon."""

from __future__ import annotations

import numpy as np
import pytest

from netuav_ground.reference import StepReference, WaypointReference, reference_from_spec

WAYPOINTS = WaypointReference((0.0, 10.0, 10.0, 25.5), ((0.0, 0.0), (1.0, -1.0), (2.0, 2.0), (-3.0, 0.5)))


@pytest.mark.parametrize("t", [-1.0, 0.0, 9.95, 10.0, 12.3, 25.5, 99.0])
def test_waypoint_at_holds_each_point_from_its_time(t):
    """Waypoint i holds from times[i] on (of equal times, the last); before the first time, the first."""
    expected = {-1.0: (0.0, 0.0), 0.0: (0.0, 0.0), 9.95: (0.0, 0.0), 10.0: (2.0, 2.0), 12.3: (2.0, 2.0),
                25.5: (-3.0, 0.5), 99.0: (-3.0, 0.5)}[t]
    assert tuple(WAYPOINTS.at(t)) == expected


@pytest.mark.parametrize("reference", [WAYPOINTS, StepReference((2.0, -2.0)),
                                       reference_from_spec("waypoints", times=[0.0, 0.3], points=[1, 2, 3, 4])])
def test_horizon_is_the_reference_at_each_future_step(reference):
    """horizon(t) row i is at(t + (i + 1) T) for every UAV, exactly (brute force over the steps)."""
    for t in (0.0, 9.0, 9.05, 25.4, 0.1 * 97):
        got = reference.horizon(t, 20, 0.1, 3)
        expected = np.array([[reference.at(t + (i + 1) * 0.1)] * 3 for i in range(20)])
        assert got.shape == (20, 3, 2)
        assert np.array_equal(got, expected), t


def test_at_returns_a_copy():
    """Changing what at() returned leaves the reference as it was."""
    point = WAYPOINTS.at(12.0)
    point[:] = 99.0
    assert tuple(WAYPOINTS.at(12.0)) == (2.0, 2.0)
