"""In-place BLAS on the leading block of a symmetric buffer, against numpy."""

from __future__ import annotations

import numpy as np
import pytest

from netuav_ground.blas_block import symv_upper, syr2k_upper, syr_upper
from netuav_ground.pending_updates import PendingRank2


def _buffer(size: int, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    a = rng.standard_normal((n, n))
    a = a + a.T
    buf = np.zeros((size, size))
    buf[:n, :n] = np.tril(a)  # only the C-lower triangle is trusted, as in BorderedInverse
    return buf, a


@pytest.mark.parametrize("n", [1, 7, 64])
def test_symv_reads_only_the_blocks_lower_triangle(n: int) -> None:
    rng = np.random.default_rng(n)
    buf, a = _buffer(70, n, rng)
    buf[:n, :n] += np.triu(np.full((n, n), 1e6), 1)  # garbage above the diagonal must not be read
    x = rng.standard_normal(70)
    out = np.full(70, 7.0)
    symv_upper(buf.T, n, x, out)
    np.testing.assert_allclose(out[:n], a @ x[:n], rtol=1e-12, atol=1e-12)
    assert np.all(out[n:] == 7.0)


@pytest.mark.parametrize("n", [1, 7, 64])
def test_syr_updates_the_blocks_lower_triangle_in_place(n: int) -> None:
    rng = np.random.default_rng(10 + n)
    buf, a = _buffer(70, n, rng)
    v = rng.standard_normal(70)
    syr_upper(buf.T, n, 0.5, v)
    want = np.tril(a + 0.5 * np.outer(v[:n], v[:n]))
    np.testing.assert_allclose(np.tril(buf[:n, :n]), want, rtol=1e-12, atol=1e-12)
    assert np.all(np.triu(buf[:n, :n], 1) == 0.0) and np.all(buf[n:] == 0.0) and np.all(buf[:, n:] == 0.0)


@pytest.mark.parametrize("n, k", [(1, 1), (9, 3), (64, 16)])
def test_syr2k_applies_k_rank2_terms_to_the_blocks_lower_triangle(n: int, k: int) -> None:
    rng = np.random.default_rng(20 + n)
    buf, a = _buffer(70, n, rng)
    u, v = rng.standard_normal((16, 70)), rng.standard_normal((16, 70))
    syr2k_upper(buf.T, n, u, v, k)
    want = a + sum(np.outer(u[j, :n], v[j, :n]) + np.outer(v[j, :n], u[j, :n]) for j in range(k))
    np.testing.assert_allclose(np.tril(buf[:n, :n]), np.tril(want), rtol=1e-12, atol=1e-12)
    assert np.all(np.triu(buf[:n, :n], 1) == 0.0) and np.all(buf[n:] == 0.0) and np.all(buf[:, n:] == 0.0)


def test_held_terms_answer_as_the_updated_matrix_would() -> None:
    """Products and columns with terms held equal those of the matrix with the terms applied (numpy), across
    flushes when the holder fills; after a flush the stored triangle is that matrix."""
    rng = np.random.default_rng(5)
    n = 40
    buf, a = _buffer(n, n, rng)
    held = PendingRank2(n, capacity=4)
    for _ in range(11):  # two flushes on the way
        u, v = rng.standard_normal(n), rng.standard_normal(n - 3)  # a shorter vector is zero beyond its end
        held.add(u, v, buf.T, n)
        v = np.concatenate([v, np.zeros(3)])
        a = a + np.outer(u, v) + np.outer(v, u)
        x = rng.standard_normal(n)
        product = symv_upper(buf.T, n, x, np.zeros(n))
        held.add_product(x, product, n)
        np.testing.assert_allclose(product, a @ x, rtol=1e-11, atol=1e-11)
        stored_column = np.where(np.arange(n) >= 7, buf[:, 7], buf[7, :])  # from the lower triangle
        np.testing.assert_allclose(stored_column + held.column(7, n), a[:, 7], rtol=1e-11, atol=1e-11)
    assert held.count == 3
    held.flush(buf.T, n)
    assert held.count == 0
    np.testing.assert_allclose(np.tril(buf), np.tril(a), rtol=1e-11, atol=1e-11)


def test_bad_arguments_are_refused() -> None:
    buf = np.zeros((5, 5))
    with pytest.raises(ValueError, match="Fortran"):
        syr_upper(buf, 3, 1.0, np.ones(5))  # C-ordered: the caller forgot .T
    with pytest.raises(ValueError, match="block size"):
        syr_upper(buf.T, 6, 1.0, np.ones(6))
    with pytest.raises(ValueError, match="vectors"):
        symv_upper(buf.T, 4, np.ones(3), np.ones(5))
    with pytest.raises(ValueError, match="u_rows"):
        syr2k_upper(buf.T, 5, np.ones((2, 4)), np.ones((2, 5)), 1)
