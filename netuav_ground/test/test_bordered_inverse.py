"""BorderedInverse against the closed forms of the one- and two-sample LS-SVR systems."""

import math

import numpy as np
import pytest

from netuav_ground.bordered_inverse import BorderedInverse

C, LS = 4.0, 0.5
H = 1.0 + 1.0 / C  # the kernel diagonal k(x, x) = 1 plus the ridge 1/c


def _pair_solution(x1, y1, x2, y2):
    """[[0, 1, 1], [1, h, k], [1, k, h]] [b; a1; a2] = [0; y1; y2]: b = mean(y), a1 = -a2 = (y1 - y2) / (2 (h - k))."""
    k = math.exp(-float(np.sum((np.asarray(x1) - np.asarray(x2)) ** 2)) / (2 * LS * LS))
    return (y1 + y2) / 2, (y1 - y2) / (2 * (H - k)), k


def _solver(budget=3):
    solver = BorderedInverse(C, LS, budget, refresh_interval=1000, residual_tol=1e-8)
    solver.init_storage(2, 1)
    return solver


def test_one_sample_fits_the_bias_alone():
    solver = _solver()
    solver.reset(np.array([[0.3, -0.2]]), np.array([[1.5]]))
    assert solver.bias[0] == pytest.approx(1.5)
    assert solver.alpha[0, 0] == pytest.approx(0.0, abs=1e-12)
    # inverse of [[0, 1], [1, h]] is [[-h, 1], [1, 0]]
    np.testing.assert_allclose(solver.inverse(), [[-H, 1.0], [1.0, 0.0]], atol=1e-12)


def test_growing_to_two_samples_matches_the_closed_form():
    solver = _solver()
    solver.reset(np.array([[0.0, 0.0]]), np.array([[1.0]]))
    solver.grow(np.array([[0.4, 0.0]]), np.array([[-1.0]]))
    bias, a1, k = _pair_solution([0.0, 0.0], 1.0, [0.4, 0.0], -1.0)
    assert solver.n_samples == 2
    assert solver.bias[0] == pytest.approx(bias, abs=1e-12)
    np.testing.assert_allclose(solver.alpha[:, 0], [a1, -a1], rtol=1e-10)
    a_l = np.array([[0.0, 1.0, 1.0], [1.0, H, k], [1.0, k, H]])
    np.testing.assert_allclose(solver.inverse() @ a_l, np.eye(3), atol=1e-10)


def test_replacing_at_the_budget_leaves_the_closed_form_of_the_kept_pair():
    """The new sample (far from both targets) replaces one; what remains is solved exactly as a pair."""
    solver = _solver(budget=2)
    xs = [[0.0, 0.0], [0.4, 0.0], [0.0, 0.3]]
    ys = [1.0, -1.0, 3.0]
    solver.reset(np.array(xs[:2]), np.array([[ys[0]], [ys[1]]]))
    solver.replace(np.array(xs[2]), np.array([ys[2]]))
    removed = solver.last_removed
    assert removed in (0, 1)
    kept = 1 - removed  # the old sample still held, in its slot; the new one took slot `removed`
    np.testing.assert_array_equal(solver.support_Y[:, 0][[removed, kept]], [ys[2], ys[kept]])
    bias, a_new, _k = _pair_solution(xs[2], ys[2], xs[kept], ys[kept])
    assert solver.bias[0] == pytest.approx(bias, abs=1e-10)
    assert solver.alpha[removed, 0] == pytest.approx(a_new, rel=1e-9)
    assert solver.alpha[kept, 0] == pytest.approx(-a_new, rel=1e-9)
