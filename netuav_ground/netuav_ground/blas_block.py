"""BLAS on the leading block of a preallocated symmetric buffer, in place.

The online LS-SVR keeps its inverse in a (budget+1)^2 buffer and uses only
the leading (n+1)^2 block while it fills. scipy's ``blas.dsymv``/``dsyr``
take a whole contiguous array: on a sub-block view they would copy it, and
on the whole buffer ``dsymv`` costs O(budget^2) whatever n is. BLAS itself
takes a leading dimension (``lda``), so a block of a Fortran-ordered buffer
needs no copy; scipy exports its BLAS as C function pointers
(``scipy.linalg.cython_blas``), which are called here through ctypes.

Only the Fortran-upper triangle of the block is read or written (the
C-lower triangle of the C-ordered buffer whose transpose is passed).
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np
from scipy.linalg import cython_blas

__all__ = ["symv_upper", "syr_upper", "syr2k_upper"]

_P = ctypes.c_void_p
_UPPER = ctypes.c_char_p(b"U")
_ONE = ctypes.c_int(1)


def _function(name: str, n_args: int) -> Any:
    capsule = cython_blas.__pyx_capi__[name]  # type: ignore[attr-defined]
    get_name = ctypes.pythonapi.PyCapsule_GetName
    get_name.restype, get_name.argtypes = ctypes.c_char_p, [ctypes.py_object]
    get_pointer = ctypes.pythonapi.PyCapsule_GetPointer
    get_pointer.restype, get_pointer.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    return ctypes.CFUNCTYPE(None, *([_P] * n_args))(get_pointer(capsule, get_name(capsule)))


# Fortran signatures, every argument by reference:
# dsymv(uplo, n, alpha, a, lda, x, incx, beta, y, incy); dsyr(uplo, n, alpha, x, incx, a, lda);
# dsyr2k(uplo, trans, n, k, alpha, a, lda, b, ldb, beta, c, ldc).
_DSYMV = _function("dsymv", 10)
_DSYR = _function("dsyr", 7)
_DSYR2K = _function("dsyr2k", 12)
_NO_TRANSPOSE = ctypes.c_char_p(b"N")


def _check(a_f: np.ndarray, n: int, *vectors: np.ndarray) -> ctypes.c_int:
    if a_f.dtype != np.float64 or not a_f.flags.f_contiguous or a_f.ndim != 2 or a_f.shape[0] != a_f.shape[1]:
        raise ValueError("a_f must be a square Fortran-ordered float64 array")
    if not 0 <= n <= a_f.shape[0]:
        raise ValueError(f"block size {n} outside 0..{a_f.shape[0]}")
    for v in vectors:
        if v.dtype != np.float64 or not v.flags.c_contiguous or v.ndim != 1 or v.shape[0] < n:
            raise ValueError(f"vectors must be contiguous float64 of length >= {n}")
    return ctypes.c_int(a_f.shape[0])


def symv_upper(a_f: np.ndarray, n: int, x: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``out[:n] = A[:n, :n] @ x[:n]`` from the upper triangle of ``a_f``'s leading block."""
    lda = _check(a_f, n, x, out)
    _DSYMV(_UPPER, ctypes.byref(ctypes.c_int(n)), ctypes.byref(ctypes.c_double(1.0)), a_f.ctypes.data,
           ctypes.byref(lda), x.ctypes.data, ctypes.byref(_ONE), ctypes.byref(ctypes.c_double(0.0)),
           out.ctypes.data, ctypes.byref(_ONE))
    return out


def syr_upper(a_f: np.ndarray, n: int, alpha: float, x: np.ndarray) -> None:
    """``A[:n, :n] += alpha x[:n] x[:n]'`` on the upper triangle of ``a_f``'s leading block."""
    lda = _check(a_f, n, x)
    _DSYR(_UPPER, ctypes.byref(ctypes.c_int(n)), ctypes.byref(ctypes.c_double(alpha)), x.ctypes.data,
          ctypes.byref(_ONE), a_f.ctypes.data, ctypes.byref(lda))


def syr2k_upper(a_f: np.ndarray, n: int, u_rows: np.ndarray, v_rows: np.ndarray, k: int) -> None:
    """``A[:n, :n] += U V' + V U'`` on the upper triangle of ``a_f``'s leading block.

    ``U``'s columns are the first ``k`` rows of the C-ordered ``u_rows`` (shape (R, L), L >= n), and so
    for ``V``: one pass over the block for ``k`` symmetric rank-2 updates.
    """
    lda = _check(a_f, n)
    for rows in (u_rows, v_rows):
        if rows.dtype != np.float64 or not rows.flags.c_contiguous or rows.ndim != 2 or rows.shape[1] < n \
                or not 0 <= k <= rows.shape[0]:
            raise ValueError(f"u_rows and v_rows must be C-ordered float64 (R, L) with L >= {n} and R >= k={k}")
    ld = ctypes.c_int(u_rows.shape[1])
    ldb = ctypes.c_int(v_rows.shape[1])
    _DSYR2K(_UPPER, _NO_TRANSPOSE, ctypes.byref(ctypes.c_int(n)), ctypes.byref(ctypes.c_int(k)),
            ctypes.byref(ctypes.c_double(1.0)), u_rows.ctypes.data, ctypes.byref(ld), v_rows.ctypes.data,
            ctypes.byref(ldb), ctypes.byref(ctypes.c_double(1.0)), a_f.ctypes.data, ctypes.byref(lda))
