"""In-place BLAS on the leading block of a symmetric buffer, against numpy."""

from __future__ import annotations

import numpy as np
import pytest

from netuav_ground.blas_block import symv_upper, syr_upper


def _buffer(size: int, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    a = rng.standard_normal((n, n))
    a = a + a.T
    buf = np.zeros((size, size))
    buf[:n, :n] = np.tril(a)  # only the C-lower triangle is trusted, as in OnlineLSSVR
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


def test_bad_arguments_are_refused() -> None:
    buf = np.zeros((5, 5))
    with pytest.raises(ValueError, match="Fortran"):
        syr_upper(buf, 3, 1.0, np.ones(5))  # C-ordered: the caller forgot .T
    with pytest.raises(ValueError, match="block size"):
        syr_upper(buf.T, 6, 1.0, np.ones(6))
    with pytest.raises(ValueError, match="vectors"):
        symv_upper(buf.T, 4, np.ones(3), np.ones(5))
