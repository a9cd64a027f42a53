"""The reduced camera system of the metric bundle adjustment in square-root form: the R factor
``R_c`` of the cameras' columns after each point's rows are reduced by their own QR
factorisation (``R_c^T R_c = S``, the Schur complement of :mod:`selfcal.images._schur`), and
from it the K block of the covariance, the derivative of the estimate and the extreme singular
values of the whole Jacobian, without the dense point block (Triggs, McLauchlan, Hartley and
Fitzgibbon, "Bundle adjustment: a modern synthesis", 2000, sec. 6.1 and 9; Hartley and
Zisserman, appendix A6.3).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import numpy as np
import scipy.linalg
import scipy.sparse.linalg
from numpy.typing import NDArray

from selfcal.images._schur import (
    PARAMS,
    JacobianBlocks,
    by_point,
    camera_columns,
)

__all__ = [
    "CHUNK_ELEMENTS",
    "DENSE_CONDITION_PARAMS",
    "LANCZOS_RTOL",
    "SquareRoot",
    "covariance_from_square_root",
    "jacobian_from_square_root",
    "singular_value_range",
    "square_root",
]

#: The extreme singular values of the whole column-scaled Jacobian (the condition number of the
#: stop rule and of the singularity test, :mod:`selfcal.images._bundle`) come from the SVD of
#: its block triangular R factor, formed densely, when it has at most this many columns
#: (``3 N + P_c``; the SVD then costs < ~30 ms and 3 MB); above it by Lanczos iterations on the
#: factor and on its inverse (block back-substitution), which never form it.
DENSE_CONDITION_PARAMS = 600

#: Relative accuracy asked of the Lanczos singular values (ARPACK's ``tol``). The condition
#: number enters the stop rule's floor, which leaves a factor 256 of room
#: (:data:`selfcal.images._bundle.STEP_FLOOR_FACTOR`), and the singularity test at a ratio of
#: sqrt(eps) (:data:`selfcal.images._bundle.SINGULAR_RTOL`): 1e-10 changes neither except for a
#: condition number within 1e-10 of the test's bound, while the rounding of the factor already
#: moves the smallest singular value by ~eps kappa relative (~1e-13 at kappa ~1e3, measured
#: against the dense route in tests/test_schur.py).
LANCZOS_RTOL = 1e-10

#: Points per chunk of the square-root elimination: each chunk holds a few arrays of
#: ``T * points * 2 n * P_c`` floats; this many elements (16 MB) per array bounds the memory.
CHUNK_ELEMENTS = 2**21


@dataclasses.dataclass(frozen=True)
class SquareRoot:
    """The block triangular R factor ``[[R_p, T_p], [0, R_c]]`` of the column-scaled Jacobian of
    T draws (rows of unseen observations are zero).

    Attributes
    ----------
    Rc : (T, P_c, P_c)
        R factor of the camera columns after the points are eliminated: ``R_c^T R_c = S``.
    Rp : (T, N, 3, 3)
        Each point's R factor (``B_j = Q_j R_j``); zero for a point that is not kept.
    Tp : (T, N, 3, P_c)
        ``Q_j^T A_j``.
    dc, dp :
        The column norms the factor is scaled by (as in :class:`NormalSystem`).
    """

    Rc: NDArray[np.float64]
    Rp: NDArray[np.float64]
    Tp: NDArray[np.float64]
    dc: NDArray[np.float64]
    dp: NDArray[np.float64]


def _camera_rows(blocks: JacobianBlocks, free: NDArray[np.intp], j0: int, j1: int) -> NDArray[np.float64]:
    """Points j0..j1's rows in the camera columns: (T, j1 - j0, 2 n, P_c)."""
    JK, Jc, _ = blocks
    T, n = JK.shape[:2]
    A = np.zeros((T, j1 - j0, n, 2, free.size))
    A[..., :PARAMS] = JK[:, :, j0:j1].transpose(0, 2, 1, 3, 4)
    for k, slots, cols in camera_columns(n, free):
        A[:, :, k][..., cols] = Jc[:, k, j0:j1][..., slots]
    return A.reshape(T, j1 - j0, 2 * n, free.size)


def _eliminated(
    blocks: JacobianBlocks,
    free: NDArray[np.intp],
    dc: NDArray[np.float64],
    dp: NDArray[np.float64],
) -> Iterator[tuple[int, int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]]:
    """Chunks of points with their rows reduced by their own QR: ``(j0, j1, R_j, Q_j^T A_j,
    A_j - Q_j Q_j^T A_j)`` for points j0..j1, scaled by the column norms."""
    JK, _, Jp = blocks
    T, n, N = JK.shape[:3]
    step = max(1, CHUNK_ELEMENTS // max(1, T * 2 * n * free.size))
    for j0 in range(0, N, step):
        j1 = min(N, j0 + step)
        A = _camera_rows(blocks, free, j0, j1) / dc[:, None, None, :]
        B = by_point(Jp[:, :, j0:j1]) / dp[:, j0:j1, None, :]
        Q, Rj = np.linalg.qr(B)
        Tj = np.swapaxes(Q, -1, -2) @ A
        yield j0, j1, Rj, Tj, A - Q @ Tj


def square_root(
    blocks: JacobianBlocks,
    free: NDArray[np.intp],
    dc: NDArray[np.float64],
    dp: NDArray[np.float64],
    seen: NDArray[np.bool_],
) -> SquareRoot:
    """The block R factor of the Jacobian blocks scaled by ``dc``, ``dp`` (ones: unscaled).

    The camera rows left by each chunk of points are folded into ``R_c`` by a QR of ``R_c`` on
    top of them (a tall-skinny QR): memory bounded by :data:`CHUNK_ELEMENTS`, not by N. The
    rows of unseen observations (``seen`` (T, n, N) False) are zero and left out."""
    T, n, N = blocks.K.shape[:3]
    Pc = free.size
    Rc = np.zeros((T, 0, Pc))
    Rp = np.zeros((T, N, 3, 3))
    Tp = np.zeros((T, N, 3, Pc))
    for j0, j1, Rj, Tj, rest in _eliminated(blocks, free, dc, dp):
        Rp[:, j0:j1], Tp[:, j0:j1] = Rj, Tj
        rows = rest.reshape(T, -1, Pc)
        used = np.repeat(seen[:, :, j0:j1].transpose(0, 2, 1), 2, axis=2).reshape(T, -1)
        rows = rows[:, used[0]] if T == 1 else np.where(used[..., None], rows, 0.0)
        Rc = np.asarray(np.linalg.qr(np.concatenate([Rc, rows], axis=1), mode="r"), dtype=np.float64)
    held = ~np.any(blocks.K != 0, axis=(1, 2, 3))  # (T, 5): intrinsics held by a prior
    if np.any(held):
        # their unit rows (the unit diagonal of normal_system): a zero step, a zero variance
        rows = np.zeros((T, PARAMS, Pc))
        rows[:, np.arange(PARAMS), np.arange(PARAMS)] = held
        Rc = np.asarray(np.linalg.qr(np.concatenate([Rc, rows], axis=1), mode="r"), dtype=np.float64)
    if Rc.shape[1] < Pc:
        Rc = np.concatenate([Rc, np.zeros((T, Pc - Rc.shape[1], Pc))], axis=1)
    return SquareRoot(Rc=Rc, Rp=Rp, Tp=Tp, dc=dc, dp=dp)


def _dense_factor(Rp: NDArray[np.float64], Tp: NDArray[np.float64], Rc: NDArray[np.float64]) -> NDArray[np.float64]:
    """``[[blockdiag(R_p), T_p], [0, R_c]]`` (T, 3 N + P_c, 3 N + P_c) of the kept points."""
    T, N = Rp.shape[:2]
    Pc = Rc.shape[-1]
    P = 3 * N + Pc
    out = np.zeros((T, P, P))
    j = np.arange(N)[:, None, None]
    a = np.arange(3)[None, :, None]
    b = np.arange(3)[None, None, :]
    out[:, 3 * j + a, 3 * j + b] = Rp
    out[:, : 3 * N, 3 * N :] = Tp.reshape(T, 3 * N, Pc)
    out[:, 3 * N :, 3 * N :] = Rc
    return out


def _lanczos_range(Rp: NDArray[np.float64], Tp: NDArray[np.float64], Rc: NDArray[np.float64]) -> tuple[float, float]:
    """Largest and smallest singular value of one draw's block factor by Lanczos (ARPACK) on
    the factor and on its inverse; the smallest 0 when the factor is singular."""
    N, Pc = Rp.shape[0], Rc.shape[0]
    P = 3 * N + Pc

    def split(v: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return v[: 3 * N].reshape(N, 3), v[3 * N :]

    def apply(v: NDArray[np.float64]) -> NDArray[np.float64]:
        p, c = split(np.asarray(v, dtype=np.float64).reshape(-1))
        top = np.einsum("jab,jb->ja", Rp, p) + np.einsum("jap,p->ja", Tp, c)
        return np.concatenate([top.reshape(-1), Rc @ c])

    def apply_t(v: NDArray[np.float64]) -> NDArray[np.float64]:
        p, c = split(np.asarray(v, dtype=np.float64).reshape(-1))
        top = np.einsum("jba,jb->ja", Rp, p)
        return np.concatenate([top.reshape(-1), np.einsum("jap,ja->p", Tp, p) + Rc.T @ c])

    def solve(v: NDArray[np.float64]) -> NDArray[np.float64]:
        p, c = split(np.asarray(v, dtype=np.float64).reshape(-1))
        c = np.asarray(scipy.linalg.solve_triangular(Rc, c))
        p = np.linalg.solve(Rp, (p - np.einsum("jap,p->ja", Tp, c))[..., None])[..., 0]
        return np.concatenate([p.reshape(-1), c])

    def solve_t(v: NDArray[np.float64]) -> NDArray[np.float64]:
        p, c = split(np.asarray(v, dtype=np.float64).reshape(-1))
        p = np.asarray(np.linalg.solve(np.swapaxes(Rp, -1, -2), p[..., None])[..., 0], dtype=np.float64)
        c = np.asarray(scipy.linalg.solve_triangular(Rc, c - np.einsum("jap,ja->p", Tp, p), trans="T"))
        return np.concatenate([p.reshape(-1), c])

    # a fixed start vector: the same figures on every run
    v0 = np.linspace(1.0, 2.0, P)
    forward = scipy.sparse.linalg.LinearOperator((P, P), matvec=apply, rmatvec=apply_t, dtype=np.float64)
    largest = scipy.sparse.linalg.svds(forward, k=1, tol=LANCZOS_RTOL, v0=v0, return_singular_vectors=False)
    diagonal = np.concatenate([np.abs(np.diagonal(Rp, axis1=-2, axis2=-1)).reshape(-1), np.abs(np.diag(Rc))])
    if not np.all(diagonal > 0):
        return float(largest[0]), 0.0
    inverse = scipy.sparse.linalg.LinearOperator((P, P), matvec=solve, rmatvec=solve_t, dtype=np.float64)
    inv_largest = scipy.sparse.linalg.svds(inverse, k=1, tol=LANCZOS_RTOL, v0=v0, return_singular_vectors=False)
    return float(largest[0]), float(1.0 / inv_largest[0]) if np.isfinite(inv_largest[0]) else 0.0


def singular_value_range(root: SquareRoot, kept: NDArray[np.bool_]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Largest and smallest singular values (T,) of each draw's column-scaled Jacobian (its kept
    points' columns and the cameras'): the SVD of the dense block factor up to
    :data:`DENSE_CONDITION_PARAMS` columns (draws with as many kept points in one stack), else
    Lanczos."""
    T, Pc = root.Rc.shape[0], root.Rc.shape[-1]
    largest, smallest = np.zeros(T), np.zeros(T)
    counts = kept.sum(axis=1)
    for count in np.unique(counts):
        draws = np.flatnonzero(counts == count)
        if 3 * int(count) + Pc <= DENSE_CONDITION_PARAMS:
            Rp = np.stack([root.Rp[t][kept[t]] for t in draws])
            Tp = np.stack([root.Tp[t][kept[t]] for t in draws])
            S = np.linalg.svd(_dense_factor(Rp, Tp, root.Rc[draws]), compute_uv=False)
            largest[draws], smallest[draws] = S[:, 0], S[:, -1]
            continue
        for t in draws:
            largest[t], smallest[t] = _lanczos_range(root.Rp[t][kept[t]], root.Tp[t][kept[t]], root.Rc[t])
    return largest, smallest


def covariance_from_square_root(
    Rc: NDArray[np.float64], dK: NDArray[np.float64], null: int = 0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The K block (T, 5, 5) of ``(R_c^T R_c)^+`` unscaled by the column norms ``dK`` (T, 5), and
    the singular values (T, P_c) of ``R_c``; the ``null`` smallest are left out (a gauge's
    null space)."""
    _, S, Vt = np.linalg.svd(Rc)
    kept = S.shape[-1] - null
    VK = np.swapaxes(Vt[:, :kept, :PARAMS], -1, -2) / dK[:, :, None]
    cov = (VK / S[:, None, :kept] ** 2) @ np.swapaxes(VK, -1, -2)
    return cov, S


def jacobian_from_square_root(
    blocks: JacobianBlocks,
    free: NDArray[np.intp],
    root: SquareRoot,
    seen: NDArray[np.bool_],
) -> NDArray[np.float64]:
    """``d params / d x`` (T, 5, n, N, 2): the K rows of ``J^+`` (the Gauss-Newton map of the
    residuals to the step), ``[(R_c^T R_c)^-1]_K (A_j - Q_j Q_j^T A_j)^T`` for point j's
    observations, unscaled; zero where unseen."""
    T, n, N = blocks.K.shape[:3]
    _, S, Vt = np.linalg.svd(root.Rc)
    ZK = (np.swapaxes(Vt[:, :, :PARAMS], -1, -2) / S[:, None, :] ** 2) @ Vt  # (T, 5, P_c)
    out = np.zeros((T, PARAMS, N, n, 2))
    for j0, j1, _, _, rest in _eliminated(blocks, free, root.dc, root.dp):
        block = ZK[:, None] @ np.swapaxes(rest, -1, -2)  # (T, c, 5, 2 n)
        out[:, :, j0:j1] = block.reshape(T, j1 - j0, PARAMS, n, 2).transpose(0, 2, 1, 3, 4)
    out = out.transpose(0, 1, 3, 2, 4) / root.dc[:, :PARAMS, None, None, None]
    return np.where(seen[:, None, :, :, None], out, 0.0)
