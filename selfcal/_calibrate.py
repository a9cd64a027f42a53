"""Linear calibration from the null vector of A(s) or B(s')
(paper sections 2.1.2, 2.2, remark 4)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._validation import EPS, as_array
from selfcal._vech import unvech

__all__ = ["calibrate_kruppa", "calibrate_quadric", "intrinsics_from_conic"]

#: Two singular values within this fraction of sigma_1, times the matrix size, mean that the
#: null space is at least two-dimensional: the SVD resolves singular values only down to about
#: max(r, c) * eps * sigma_1, so anything smaller is indistinguishable from 0.
RANK_LOSS_FACTOR = 16

#: Below this (times eps) the c33 component of a unit null vector is rounding noise: the scale
#: K33 = 1 cannot be fixed from it.
C33_FACTOR = 64


def intrinsics_from_conic(C: Any) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Upper-triangular ``K`` (K33 = 1) with ``C = lambda K K^T``, and where C is definite.

    Parameters
    ----------
    C : array_like, shape (..., 3, 3)
        Symmetric matrices, known up to scale and sign (a null vector).

    Returns
    -------
    K : ndarray, shape (..., 3, 3)
        ``K = [[fx, skew, u], [0, fy, v], [0, 0, 1]]`` from the closed form of ``K K^T`` after
        scaling C to C33 = 1: ``u = C13, v = C23, fy = sqrt(C22 - v^2),
        skew = (C12 - u v) / fy, fx = sqrt(C11 - skew^2 - u^2)``. NaN where not definite.
    positive_definite : ndarray of bool, shape (...)
        Whether ``C / C33`` is positive definite (``fy^2 > 0`` and ``fx^2 > 0``).
    """
    C = as_array(C, "C", (3, 3), allow_object=False)
    c33 = C[..., 2, 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        # C33 = 0: no scale with K33 = 1 exists (NaN and not definite, without a warning)
        C = C / np.where(c33 != 0, c33, np.nan)[..., None, None]
        u, v = C[..., 0, 2], C[..., 1, 2]
        fy2 = C[..., 1, 1] - v * v
        fy = np.sqrt(np.where(fy2 > 0, fy2, np.nan))
        skew = (C[..., 0, 1] - u * v) / fy
        fx2 = C[..., 0, 0] - skew * skew - u * u
        fx = np.sqrt(np.where(fx2 > 0, fx2, np.nan))
    ok = (fy2 > 0) & (fx2 > 0)
    K = np.zeros(C.shape)
    K[..., 0, 0], K[..., 0, 1], K[..., 0, 2] = fx, skew, u
    K[..., 1, 1], K[..., 1, 2] = fy, v
    K[..., 2, 2] = 1.0
    K[~ok] = np.nan
    return K, ok


def _null_vectors(M: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    rows, cols = M.shape[-2:]
    if rows < cols - 1:
        raise ValueError(
            f"{name}: expected at least {cols - 1} rows for a one-dimensional null space but got"
            f" shape {M.shape}"
        )
    # Judge the rank on the row-equilibrated matrix (each row scaled to max |entry| = 1; zero
    # rows stay zero): the null space is the same, but the raw A(s) has rows of very different
    # sizes (|L| ~ |F|^2), so sigma_(c-1) / sigma_1 of the raw matrix can fall below eps with
    # no rank loss at all (measured: 46 of 2000 paper-K trials with n = 3 were reported as rank
    # loss, and the null vector still gave K to 2e-8).
    size = np.abs(M).max(axis=-1, keepdims=True)
    M = M / np.where(size > 0, size, 1.0)
    _, sv, Vt = np.linalg.svd(M, full_matrices=True)
    # smallest and second-smallest singular values of the c columns (zero if rows < cols)
    padded = np.concatenate([sv, np.zeros(sv.shape[:-1] + (max(cols - rows, 0),))], axis=-1)
    tol = RANK_LOSS_FACTOR * max(rows, cols) * EPS * padded[..., :1]
    lost = padded[..., cols - 2] <= tol[..., 0]
    if np.any(lost):
        where = np.argwhere(lost).tolist()
        raise ValueError(
            f"{name}: expected rank {cols - 1} (a one-dimensional null space) but the two"
            f" smallest singular values are at rounding level in {len(where)} matrix(es), first"
            f" at batch index {tuple(where[0])}: rank loss (degenerate motion)"
        )
    return Vt[..., -1, :]


def _finish(
    C: NDArray[np.float64], c33: NDArray[np.float64], name: str, return_valid: bool
) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.bool_]]:
    scale_lost = np.abs(c33) <= C33_FACTOR * EPS
    safe = np.where(scale_lost[..., None, None], np.eye(3), C)
    K, ok = intrinsics_from_conic(safe)
    ok &= ~scale_lost
    K[~ok] = np.nan
    if return_valid:
        return K, ok
    if not np.all(ok):
        bad = [tuple(i) for i in np.argwhere(~ok).tolist()]
        lost = [tuple(i) for i in np.argwhere(scale_lost).tolist()]
        detail = f"; C33 = 0 (scale K33 = 1 cannot be fixed) at {lost[:5]}" if lost else ""
        raise ValueError(
            f"{name}: expected a positive-definite C = K K^T from the null vector but C is not"
            f" positive definite in {len(bad)} of {ok.size} matrix(es), first at batch index"
            f" {bad[0] if bad[0] else '()'}{detail}; pass return_valid=True to get a mask instead"
        )
    return K


def calibrate_kruppa(A: Any, *, return_valid: bool = False) -> Any:
    """Linear Kruppa calibration: K from the null vector of ``A(s)`` (section 2.1.2).

    Parameters
    ----------
    A : array_like, shape (..., r, 6), r >= 5
        Kruppa coefficient matrices (normalised or not: the null space is the same).
    return_valid : bool
        If True, return ``(K, valid)`` with NaN in K where C is not positive definite, instead
        of raising.

    Returns
    -------
    K : ndarray, shape (..., 3, 3)
        Upper triangular with K33 = 1; ``x`` = right singular vector of the smallest singular
        value, ``C = unvech(x) / c33``, then the closed-form factor ``C = K K^T``.

    Raises
    ------
    ValueError
        On rank loss (two singular values at rounding level), on c33 = 0, or when C is not
        positive definite (unless ``return_valid``).
    """
    A = as_array(A, "A", (None, 6), allow_object=False)
    x = _null_vectors(A, "A")
    return _finish(unvech(x), x[..., 5], "A", return_valid)


def calibrate_quadric(B: Any, *, return_valid: bool = False) -> Any:
    """Linear dual-quadric calibration: K from the null vector of ``B(s')`` (section 2.2).

    Parameters
    ----------
    B : array_like, shape (..., r, 10), r >= 9
        Quadric coefficient matrices.
    return_valid : bool
        As for :func:`calibrate_kruppa`.

    Returns
    -------
    K : ndarray, shape (..., 3, 3)
        From ``C`` = the upper-left 3x3 block of ``Omega* = unvech(y)`` (camera 1 = [I | 0],
        eq. (3)), scaled to C33 = Omega33 = 1.
    """
    B = as_array(B, "B", (None, 10), allow_object=False)
    y = _null_vectors(B, "B")
    return _finish(unvech(y[..., :6]), y[..., 5], "B", return_valid)
