"""Linear calibration from the null vector of A(s) or B(s')
(paper sections 2.1.2, 2.2, remark 4)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._svd import thin_svd
from selfcal._validation import EPS, as_array
from selfcal._vech import unvech, vech

__all__ = [
    "calibrate_kruppa",
    "calibrate_quadric",
    "intrinsics_from_conic",
    "null_space_dimension",
    "rank3_candidates",
]

#: Two singular values within this fraction of sigma_1, times the matrix size, mean that the
#: null space is at least two-dimensional: the SVD resolves singular values only down to about
#: max(r, c) * eps * sigma_1, so anything smaller is indistinguishable from 0.
RANK_LOSS_FACTOR = 16

#: Below this (times eps) the c33 component of a unit null vector is rounding noise: the scale
#: K33 = 1 cannot be fixed from it.
C33_FACTOR = 64

#: A generalised eigenvalue (alpha, beta) of a pencil of unit-norm matrices, scaled to
#: max(|alpha|, |beta|) = 1, is real when both imaginary parts are below this many eps: the QZ
#: algorithm is backward stable, so a real root of a well-separated quartic comes back with an
#: imaginary part of a few eps (a double root can split into a complex pair of size sqrt(eps),
#: which this rejects: a double root is a rank-3 solution only in a degenerate pencil).
REAL_ROOT_FACTOR = 1024
#: Members of a pencil sampled to tell a singular pencil (det vanishing for every lambda, where
#: the eigenvalues of QZ are meaningless) from a regular one: a nonzero quartic form vanishes at
#: at most 4 of them.
PENCIL_SAMPLES = 7
#: Two unit rank-3 candidates closer than this (Frobenius, up to sign) are one root found twice.
SAME_ROOT_TOL = float(np.sqrt(EPS))
#: A candidate is a rank-3 dual quadric only if its third-largest |eigenvalue| exceeds this many
#: eps times the largest times the condition number of the null space it came from
#: (sigma_1 / sigma_(c-2) of B): the null vectors, and so the pencil's members, are known only
#: to ~eps times that. A fixating capture's pencil always holds the rank-1 quadric ``X X^T`` of
#: the fixation point (every camera sees it at the same pixel), a triple root of the quartic
#: that rounding can split into real roots with a "definite" C block of focal length ~0
#: (measured on a 3-image fixating draw: its eigenvalues 1e-11 and 5e-9 of the largest, the true
#: quadric's third 1.5e-5, with a null-space condition number of 5e6).
RANK3_EIGENVALUE_FACTOR = 64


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


def _equilibrated_svd(
    M: NDArray[np.float64], name: str, min_rows: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Singular values padded to the column count, right singular vectors and the rank-loss
    tolerance of the row-equilibrated ``M``."""
    rows, cols = M.shape[-2:]
    if rows < min_rows:
        raise ValueError(
            f"{name}: expected at least {min_rows} rows for a one-dimensional null space but got"
            f" shape {M.shape}"
        )
    # Judge the rank on the row-equilibrated matrix (each row scaled to max |entry| = 1; zero
    # rows stay zero): the null space is the same, but the raw A(s) has rows of very different
    # sizes (|L| ~ |F|^2), so sigma_(c-1) / sigma_1 of the raw matrix can fall below eps with
    # no rank loss at all (measured: 46 of 2000 paper-K trials with n = 3 were reported as rank
    # loss, and the null vector still gave K to 2e-8).
    size = np.abs(M).max(axis=-1, keepdims=True)
    M = M / np.where(size > 0, size, 1.0)
    if rows >= cols:  # V is square: the thin SVD has it whole (the chain's, selfcal._svd)
        _, sv, Vt = thin_svd(M, compute_u=False)
    else:
        _, sv, Vt = np.linalg.svd(M, full_matrices=True)
    # singular values of the c columns (zero beyond the rows when rows < cols)
    padded = np.concatenate([sv, np.zeros(sv.shape[:-1] + (max(cols - rows, 0),))], axis=-1)
    tol = RANK_LOSS_FACTOR * max(rows, cols) * EPS * padded[..., :1]
    return padded, Vt, tol


def null_space_dimension(padded: NDArray[np.float64], tol: NDArray[np.float64]) -> NDArray[np.intp]:
    """Singular values at rounding level (at most ``tol``): the numerical null-space dimension."""
    return np.asarray(np.sum(padded <= tol, axis=-1), dtype=np.intp)


def _rank_loss_error(
    name: str, cols: int, lost: NDArray[np.bool_], dims: NDArray[np.intp], needed: int = 1
) -> ValueError:
    where = np.argwhere(lost).tolist()
    first = tuple(where[0])
    dim = int(dims[first]) if dims.ndim else int(dims)
    what = "a one-dimensional" if needed == 1 else "an at most two-dimensional"
    count = "two" if needed == 1 else "three"
    return ValueError(
        f"{name}: expected rank {cols - needed} ({what} null space) but the {count} smallest"
        f" singular values are at rounding level in {len(where)} matrix(es), first at batch"
        f" index {first}: rank loss, a null space of dimension {dim} (degenerate or critical"
        " motion: more than one solution fits the equations)"
    )


def _null_vectors(M: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    cols = M.shape[-1]
    padded, Vt, tol = _equilibrated_svd(M, name, cols - 1)
    lost = padded[..., cols - 2] <= tol[..., 0]
    if np.any(lost):
        raise _rank_loss_error(name, cols, lost, null_space_dimension(padded, tol))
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


def calibrate_quadric(B: Any, enforce_rank3: bool = False, *, return_valid: bool = False) -> Any:
    """Linear dual-quadric calibration: K from the null vector of ``B(s')`` (section 2.2).

    Parameters
    ----------
    B : array_like, shape (..., r, 10), r >= 9 (r >= 8 with ``enforce_rank3``)
        Quadric coefficient matrices.
    enforce_rank3 : bool
        If True and the null space of a matrix is two-dimensional (two singular values at
        rounding level), use the rank-3 constraint of Omega*: ``Omega*(lambda) = N1 + lambda
        N2`` with ``det Omega*(lambda) = 0`` (a quartic, the seven-point idea), keeping the
        real roots whose C block is definite (then Omega* is semi-definite of rank 3). Exactly
        one such root gives K; more than one is a critical motion and raises. A one-dimensional
        null space is solved as with False (the same K, bit for bit).
    return_valid : bool
        As for :func:`calibrate_kruppa`.

    Returns
    -------
    K : ndarray, shape (..., 3, 3)
        From ``C`` = the upper-left 3x3 block of ``Omega* = unvech(y)`` (camera 1 = [I | 0],
        eq. (3)), scaled to C33 = Omega33 = 1.

    Raises
    ------
    ValueError
        On a null space of dimension >= 2 (>= 3, or 2 with several rank-3 solutions, with
        ``enforce_rank3``), naming its dimension; on C33 = 0 or C not positive definite
        (unless ``return_valid``).
    """
    if not isinstance(enforce_rank3, bool | np.bool_):
        raise TypeError(f"enforce_rank3: expected a bool but got {type(enforce_rank3).__name__}")
    B = as_array(B, "B", (None, 10), allow_object=False)
    if not enforce_rank3:
        y = _null_vectors(B, "B")
    else:
        y = _rank3_null_vectors(B)
    return _finish(unvech(y[..., :6]), y[..., 5], "B", return_valid)


def _definite(C: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether each symmetric C (..., 3, 3) is positive or negative definite (eigenvalues of
    one sign, beyond rounding of the largest)."""
    w = np.linalg.eigvalsh(C)
    tol = RANK_LOSS_FACTOR * 3 * EPS * np.abs(w).max(axis=-1)
    return np.asarray((w.min(axis=-1) > tol) | (w.max(axis=-1) < -tol), dtype=bool)


def rank3_candidates(
    N1: NDArray[np.float64], N2: NDArray[np.float64], null_space_condition: float = 1.0
) -> NDArray[np.float64]:
    """The rank-3 members ``N1 + lambda N2`` (or ``N2``, lambda = infinity) of a pencil of
    symmetric 4x4 matrices whose C block is definite, as unit 10-vectors ``vech`` (k, 10).

    The roots of ``det(N1 + lambda N2)`` are the generalised eigenvalues of ``(N1, -N2)``;
    a root is real when its imaginary part is at rounding level of its modulus. A member is
    of rank 3 when its third-largest |eigenvalue| exceeds :data:`RANK3_EIGENVALUE_FACTOR` eps
    times the largest times ``null_space_condition`` (the condition number of the null space
    N1, N2 were computed as; 1 for exact members).
    """
    import scipy.linalg

    theta = (np.arange(PENCIL_SAMPLES) + 0.5) * np.pi / PENCIL_SAMPLES
    members = np.cos(theta)[:, None, None] * N1 + np.sin(theta)[:, None, None] * N2
    sv = np.linalg.svd(members, compute_uv=False)
    if np.all(sv[:, -1] <= RANK_LOSS_FACTOR * 4 * EPS * sv[:, 0]):
        raise ValueError(
            "B: expected isolated rank-3 dual quadrics in the two-dimensional null space but"
            " every member of it is singular: a one-parameter family of rank-3 solutions"
            " (critical motion)"
        )
    values = scipy.linalg.eigvals(N1, -N2, homogeneous_eigvals=True)
    alpha, beta = values[0], values[1]
    scale = np.maximum(np.abs(alpha), np.abs(beta))
    keep = scale > 0
    alpha, beta = alpha[keep] / scale[keep], beta[keep] / scale[keep]
    real = (np.abs(alpha.imag) <= REAL_ROOT_FACTOR * EPS) & (
        np.abs(beta.imag) <= REAL_ROOT_FACTOR * EPS
    )
    out: list[NDArray[np.float64]] = []
    for a, b in zip(alpha[real].real, beta[real].real, strict=True):
        Omega = b * N1 + a * N2  # det(N1 + (a/b) N2) = 0, homogeneous: lambda = inf when b = 0
        Omega = Omega / np.linalg.norm(Omega)
        magnitudes = np.sort(np.abs(np.linalg.eigvalsh(Omega)))
        rank3 = magnitudes[1] > RANK3_EIGENVALUE_FACTOR * EPS * null_space_condition * magnitudes[3]
        if rank3 and _definite(Omega[:3, :3]) and not any(
            min(np.linalg.norm(Omega - o), np.linalg.norm(Omega + o)) <= SAME_ROOT_TOL for o in out
        ):
            out.append(Omega)
    return np.array([vech(o) for o in out]).reshape(len(out), 10)


def _rank3_null_vectors(B: NDArray[np.float64]) -> NDArray[np.float64]:
    cols = 10
    padded, Vt, tol = _equilibrated_svd(B, "B", cols - 2)
    dims = null_space_dimension(padded, tol)
    too_many = dims >= 3
    if np.any(too_many):
        raise _rank_loss_error("B", cols, too_many, dims, needed=2)
    y = Vt[..., -1, :].copy()
    for index in np.argwhere(dims == 2).tolist():
        where = tuple(index)
        N1, N2 = unvech(Vt[where + (-1,)]), unvech(Vt[where + (-2,)])
        found = rank3_candidates(N1, N2, float(padded[where + (0,)] / padded[where + (cols - 3,)]))
        if found.shape[0] != 1:
            raise ValueError(
                "B: expected one rank-3 dual quadric with a definite C in the two-dimensional"
                f" null space but found {found.shape[0]} at batch index {where}: a null space of"
                " dimension 2 whose rank-3 members are not unique (critical motion)"
            )
        y[where] = found[0]
    return y
