"""delay_steps against a hand-made table."""

from __future__ import annotations

import pytest

from netuav_common.timing import delay_steps


@pytest.mark.parametrize("delay,steps", [
    (0.0, 0), (0.04, 0), (0.049, 0), (0.05, 1), (0.0999, 1), (0.149, 1), (0.15, 2), (0.25, 3),
    (0.7, 7), (2.5, 25), (2.549, 25), (2.55, 26),
])
def test_rounds_to_nearest_with_halves_up(delay, steps):
    assert delay_steps(delay, 0.1) == steps


@pytest.mark.parametrize("delay,period", [(-0.01, 0.1), (float("nan"), 0.1), (0.1, 0.0), (0.1, float("inf"))])
def test_rejects_bad_input(delay, period):
    with pytest.raises(ValueError):
        delay_steps(delay, period)


def test_finite_array_checks_shape_and_finiteness():
    import numpy as np

    from netuav_common.arrays import finite_array

    np.testing.assert_array_equal(finite_array("x0", [[1, 2]], (1, 2)), [[1.0, 2.0]])
    with pytest.raises(ValueError, match=r"x0 must have shape \(2,\)"):
        finite_array("x0", [1.0, 2.0, 3.0], (2,))
    with pytest.raises(ValueError, match="ref must contain only finite"):
        finite_array("ref", [1.0, float("nan")], (2,))
