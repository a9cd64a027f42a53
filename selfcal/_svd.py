"""The thin SVD of stacks of small matrices, for the image routes' null vectors and
least-squares steps (triangulation, resection, the eight-point F, the scale-free
Levenberg-Marquardt).

LAPACK's ``gesdd`` through ``np.linalg.svd`` costs 5 to 40 microseconds for each matrix of
4 to 12 columns, most of it per-call overhead; the fused chain (:mod:`selfcal._fused`)
computes the same factorisation by preconditioned one-sided Jacobi (Drmac and Veselic 2008)
with many matrices side by side in SIMD lanes, 3 to 17 times faster. Its singular values are
accurate in the sense of Demmel and Veselic (1992), never less than the bidiagonal SVD's; its
vectors differ from LAPACK's by rounding (and by sign, which neither fixes).

The backend is that of the Monte Carlo (:func:`selfcal._fused.resolve_backend`: the
``SELFCAL_BACKEND`` environment variable, else C where the chain builds). A matrix the chain
does not serve (fewer than 2 or more than ``MAX_COLS`` columns, fewer rows than columns) or
flags (no convergence) goes to LAPACK; a stack with a non-finite entry goes to LAPACK whole,
which raises or returns what it always did.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from selfcal import _generated_chain as chain
from selfcal._fused import fused_chain, resolve_backend

__all__ = ["thin_svd"]


def _served(shape: tuple[int, ...]) -> bool:
    return 2 <= shape[-1] <= chain.MAX_COLS and shape[-2] >= shape[-1]


def thin_svd(
    M: NDArray[np.float64], *, compute_u: bool = True
) -> tuple[NDArray[np.float64] | None, NDArray[np.float64], NDArray[np.float64]]:
    """``np.linalg.svd(M, full_matrices=False)`` of float64 matrices M (..., r, c).

    Parameters
    ----------
    M : ndarray (..., r, c)
    compute_u : bool
        Whether U is wanted (None in its place otherwise).

    Returns
    -------
    U : ndarray (..., r, k) or None
        Left singular vectors, k = min(r, c). Where the chain computed them, a zero singular
        value has a zero column (LAPACK's is an arbitrary unit vector orthogonal to the rest).
    s : ndarray (..., k)
        Singular values, descending.
    Vt : ndarray (..., k, c)
        Right singular vectors as rows: ``Vt[..., -1, :]`` is the null vector of a matrix with
        a one-dimensional null space.
    """
    M = np.asarray(M, dtype=np.float64)
    if M.ndim < 2 or not _served(M.shape) or M.size == 0 or not np.isfinite(M).all():
        return _lapack(M, compute_u)
    if resolve_backend(None) != "c":
        return _lapack(M, compute_u)
    U, s, Vt, status = fused_chain().svd(M, compute_u=compute_u)
    if status.any():  # chain.OK is 0
        bad = status != chain.OK
        U_bad, s[bad], Vt[bad] = _lapack(M[bad], compute_u)
        if U is not None:
            U[bad] = U_bad
    return U, s, Vt


def _lapack(
    M: NDArray[np.float64], compute_u: bool
) -> tuple[NDArray[np.float64] | None, NDArray[np.float64], NDArray[np.float64]]:
    if compute_u:
        U, s, Vt = np.linalg.svd(M, full_matrices=False)
        return U, s, Vt
    _, s, Vt = np.linalg.svd(M, full_matrices=False)
    return None, s, Vt
