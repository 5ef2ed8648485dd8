"""Tests of the planning model (eq. 2-3)."""

import numpy as np
import pytest

from netuav_ground.planning_model import PlanningModel


def test_matrices_match_eq3():
    m = PlanningModel(v=0.2, control_period=0.05)
    np.testing.assert_array_equal(m.A, [[1.0, 0.0], [0.0, 1.0]])
    np.testing.assert_array_equal(m.B, [[0.2, 0.0], [0.0, 0.2]])
    assert m.control_rate == pytest.approx(20.0)


def test_defaults_are_paper_values():
    m = PlanningModel()
    assert m.v == 0.05 and m.control_period == 0.1


def test_step_broadcasts_over_leading_axes():
    m = PlanningModel(v=0.5)
    x = np.arange(12.0).reshape(3, 2, 2)
    u = np.ones((3, 2, 2))
    # x + v u written out per element
    expected = np.empty_like(x)
    for idx in np.ndindex(x.shape):
        expected[idx] = x[idx] + 0.5 * u[idx]
    np.testing.assert_allclose(m.step(x, u), expected)


def test_matrices_are_not_shared_state():
    m = PlanningModel()
    a = m.A
    a[0, 0] = 5.0
    assert m.A[0, 0] == 1.0


@pytest.mark.parametrize(
    "kwargs",
    [
        {"v": 0.0},
        {"v": -1.0},
        {"control_period": 0.0},
        {"v": float("nan")},
        {"control_period": float("inf")},
    ],
)
def test_invalid_parameters_raise(kwargs):
    with pytest.raises(ValueError, match="must be a finite number > 0"):
        PlanningModel(**kwargs)


def test_step_rejects_bad_shape():
    with pytest.raises(ValueError):
        PlanningModel().step(np.zeros(3), np.zeros(3))
