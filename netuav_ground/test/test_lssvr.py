"""Tests of batch and online LS-SVR (Sec. IV) against independent oracles."""

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from netuav_ground.kernel import rbf_kernel
from netuav_ground.lssvr import LSSVR, OnlineLSSVR


def _target(x):
    return np.column_stack([np.sin(x[:, 0]) + x[:, 1] * x[:, 2], np.cos(x[:, 3]) - 0.5 * x[:, 0]])


def _system_matrix(x, c, ls):
    """A_l of eq. 7 built independently (scipy cdist, explicit borders)."""
    n = x.shape[0]
    k = np.exp(-cdist(x, x, "sqeuclidean") / (2.0 * ls * ls))
    a = np.zeros((n + 1, n + 1))
    a[0, 1:] = 1.0
    a[1:, 0] = 1.0
    a[1:, 1:] = k + np.eye(n) / c
    return a


def _direct_solve(x, y, c, ls):
    a = _system_matrix(x, c, ls)
    rhs = np.vstack([np.zeros((1, y.shape[1])), y])
    sol = np.linalg.solve(a, rhs)
    return sol[1:], sol[0]


def _direct_predict(xq, x, alpha, bias, ls):
    out = np.zeros((xq.shape[0], alpha.shape[1]))
    for i in range(xq.shape[0]):
        for j in range(x.shape[0]):
            out[i] += alpha[j] * np.exp(-np.sum((xq[i] - x[j]) ** 2) / (2.0 * ls * ls))
    return out + bias


def test_kernel_matches_definition():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(5, 4)), rng.normal(size=(3, 4))
    expected = np.array([[np.exp(-np.sum((p - q) ** 2) / (2 * 0.7**2)) for q in b] for p in a])
    np.testing.assert_allclose(rbf_kernel(a, b, 0.7), expected, rtol=1e-12)


def test_batch_matches_direct_solve_multi_output():
    rng = np.random.default_rng(1)
    x = rng.uniform(-2, 2, (60, 4))
    y = _target(x)
    model = LSSVR(c=20.0, length_scale=0.8).fit(x, y)
    alpha, bias = _direct_solve(x, y, 20.0, 0.8)
    np.testing.assert_allclose(model.alpha, alpha, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(model.bias, bias, rtol=1e-9, atol=1e-10)
    xq = rng.uniform(-2, 2, (7, 4))
    np.testing.assert_allclose(
        model.predict(xq), _direct_predict(xq, x, alpha, bias, 0.8), rtol=1e-9, atol=1e-10
    )


def test_batch_single_output_shape():
    rng = np.random.default_rng(2)
    x = rng.uniform(-1, 1, (20, 3))
    y = np.sin(x[:, 0])
    model = LSSVR(c=10.0, length_scale=1.0).fit(x, y)
    assert model.alpha.shape == (20, 1) and model.bias.shape == (1,)
    pred = model.predict(x[:4])
    assert pred.shape == (4,)
    alpha, bias = _direct_solve(x, y[:, None], 10.0, 1.0)
    np.testing.assert_allclose(pred, _direct_predict(x[:4], x, alpha, bias, 1.0)[:, 0], atol=1e-10)


@pytest.mark.parametrize("cls", [LSSVR, OnlineLSSVR])
def test_hyperparameter_validation(cls):
    budget = {"budget": 10} if cls is OnlineLSSVR else {}
    with pytest.raises(ValueError, match="c must be"):
        cls(c=0.0, length_scale=1.0, **budget)
    with pytest.raises(ValueError, match="length_scale must be"):
        cls(c=10.0, length_scale=-1.0, **budget)


def test_nan_inputs_raise():
    x = np.zeros((3, 2))
    x[1, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        LSSVR(c=10.0, length_scale=1.0).fit(x, np.zeros(3))
    online = OnlineLSSVR(c=10.0, length_scale=1.0, budget=5)
    with pytest.raises(ValueError, match="finite"):
        online.partial_fit(x, np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        online.partial_fit(np.zeros((3, 2)), np.array([0.0, np.inf, 0.0]))
    online.partial_fit(np.zeros((1, 2)), np.zeros(1))
    with pytest.raises(ValueError, match="finite"):
        online.predict(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="shape"):
        online.partial_fit(np.zeros((1, 3)), np.zeros(1))


@pytest.mark.parametrize("budget, c, ls", [(50, 10.0, 1.0), (120, 200.0, 0.7)])
def test_online_stream_matches_batch_on_support(budget, c, ls):
    rng = np.random.default_rng(budget)
    x = rng.uniform(-2, 2, (3000, 4))
    y = _target(x) + 0.01 * rng.normal(size=(3000, 2))
    online = OnlineLSSVR(c=c, length_scale=ls, budget=budget, refresh_interval=1000)
    for i in range(x.shape[0]):
        online.partial_fit(x[i], y[i])
        assert online.n_samples == min(i + 1, budget)
    # support rows are real training samples
    d = cdist(online.support_X, x)
    assert np.all(d.min(axis=1) == 0.0)
    batch = LSSVR(c=c, length_scale=ls).fit(online.support_X, online.support_Y)
    xq = rng.uniform(-2, 2, (300, 4))
    pb = batch.predict(xq)
    np.testing.assert_allclose(online.predict(xq), pb, atol=1e-6 * np.abs(pb).max())
    a_inv = np.linalg.inv(_system_matrix(online.support_X, c, ls))
    np.testing.assert_allclose(online.inverse(), a_inv, atol=1e-9 * np.abs(a_inv).max())
    alpha, bias = _direct_solve(online.support_X, online.support_Y, c, ls)
    np.testing.assert_allclose(online.alpha, alpha, atol=1e-8 * np.abs(alpha).max())
    np.testing.assert_allclose(online.bias, bias, atol=1e-8 * np.abs(alpha).max())


def test_online_without_refresh_stays_accurate():
    rng = np.random.default_rng(11)
    x = rng.uniform(-2, 2, (2500, 4))
    y = _target(x)
    online = OnlineLSSVR(c=50.0, length_scale=1.0, budget=80, refresh_interval=10**9)
    online.partial_fit(x[:80], y[:80])
    for i in range(80, x.shape[0]):
        online.partial_fit(x[i], y[i])
    assert online.refresh_count == 1  # only the initial exact fit
    a_inv = np.linalg.inv(_system_matrix(online.support_X, 50.0, 1.0))
    np.testing.assert_allclose(online.inverse(), a_inv, atol=1e-9 * np.abs(a_inv).max())


def test_pruned_sample_has_smallest_alpha():
    rng = np.random.default_rng(12)
    budget, c, ls = 25, 10.0, 1.0
    x = rng.uniform(-2, 2, (200, 4))
    y = _target(x)
    online = OnlineLSSVR(c=c, length_scale=ls, budget=budget)
    online.partial_fit(x[:budget], y[:budget])
    for i in range(budget, x.shape[0]):
        before_x = online.support_X.copy()
        aug_x = np.vstack([before_x, x[i]])
        aug_y = np.vstack([online.support_Y, y[i]])
        alpha_aug, _ = _direct_solve(aug_x, aug_y, c, ls)
        loser = int(np.argmin(np.linalg.norm(alpha_aug, axis=1)))
        online.partial_fit(x[i], y[i])
        assert online.n_samples == budget
        if loser == budget:  # the new sample itself is the least important
            assert online.last_removed == -1
            np.testing.assert_array_equal(online.support_X, before_x)
        else:
            assert online.last_removed == loser
            expected = before_x.copy()
            expected[loser] = x[i]
            np.testing.assert_array_equal(online.support_X, expected)


def test_many_rows_equals_one_by_one():
    rng = np.random.default_rng(13)
    x = rng.uniform(-2, 2, (400, 4))
    y = _target(x)
    seq = OnlineLSSVR(c=10.0, length_scale=1.0, budget=100)
    for i in range(400):
        seq.partial_fit(x[i : i + 1], y[i : i + 1])
    block = OnlineLSSVR(c=10.0, length_scale=1.0, budget=100)
    block.partial_fit(x[:30], y[:30])
    block.partial_fit(x[30:250], y[30:250])  # grows past the budget inside one call
    block.partial_fit(x[250:], y[250:])
    np.testing.assert_array_equal(block.support_X, seq.support_X)
    np.testing.assert_allclose(block.alpha, seq.alpha, atol=1e-8)
    np.testing.assert_allclose(block.predict(x[:50]), seq.predict(x[:50]), atol=1e-8)


def test_state_roundtrip(tmp_path):
    rng = np.random.default_rng(14)
    x = rng.uniform(-2, 2, (90, 4))
    y = _target(x)
    online = OnlineLSSVR(c=10.0, length_scale=1.0, budget=40).partial_fit(x, y)
    path = tmp_path / "l.npz"
    np.savez(path, **online.get_state())
    with np.load(path) as data:
        restored = OnlineLSSVR.from_state(dict(data))
    assert restored.budget == 40 and restored.n_samples == 40
    np.testing.assert_allclose(restored.predict(x[:10]), online.predict(x[:10]), atol=1e-10)


def test_empty_model_predicts_zero():
    assert np.array_equal(OnlineLSSVR(c=10.0, length_scale=1.0, budget=3).predict(np.zeros((2, 4))), np.zeros(2))


def test_growing_in_large_batches_keeps_the_inverse_exact():
    """Regression: batch grows below the budget used to lose precision ~1000x per batch.

    The oracle is np.linalg.inv of A built here with scipy's distance function.
    """
    rng = np.random.default_rng(0)
    model = OnlineLSSVR(c=10.0, length_scale=1.0, budget=3000)
    seen = []
    for _ in range(10):
        x = rng.normal(size=(280, 4)) * 0.5
        model.partial_fit(x, np.sin(x[:, :2]) * 0.3)
        seen.append(x)
    xs = np.vstack(seen)
    n = len(xs)
    a = np.zeros((n + 1, n + 1))
    a[0, 1:] = a[1:, 0] = 1.0
    a[1:, 1:] = np.exp(-cdist(xs, xs, "sqeuclidean") / 2.0) + np.eye(n) / 10.0
    exact = np.linalg.inv(a)
    assert np.max(np.abs(model.inverse() - exact)) < 1e-6 * np.max(np.abs(exact))


def test_growth_equals_batch_fit():
    """Online learning pair by pair appends single rows: the inverse stays symmetric to the bit, no drift."""
    rng = np.random.default_rng(21)
    x = rng.uniform(-2, 2, (400, 4))
    y = np.column_stack([np.sin(x[:, 0]) + 0.1 * x[:, 2], np.cos(x[:, 1])])
    online = OnlineLSSVR(c=10.0, length_scale=1.0, budget=500)
    for i in range(x.shape[0]):
        online.partial_fit(x[i:i + 1], y[i:i + 1])
    inv = online.inverse()
    assert np.array_equal(inv, inv.T)
    batch = LSSVR(c=10.0, length_scale=1.0).fit(x, y)
    probe = rng.uniform(-2, 2, (50, 4))
    np.testing.assert_allclose(online.predict(probe), batch.predict(probe), atol=1e-8)
