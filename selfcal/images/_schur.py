"""The reduced camera system of the metric bundle adjustment: the points eliminated block by block.

Every residual of the bundle adjustment (:mod:`selfcal.images._bundle`) is one coordinate of one
point in one image, so the Jacobian has one block row per observation ``(k, j)``: a block
``A_kj`` (2 x 5 + 6) in the intrinsics and camera k's parameters and a block ``B_kj`` (2 x 3) in
point j's coordinates, nothing else. The normal equations then have the arrow shape
``[[U, W], [W^T, V]]`` with V block diagonal (one 3 x 3 block ``V_j`` per point), and the points
are eliminated block by block: the reduced camera system ``S = U - sum_j W_j V_j^-1 W_j^T`` in
the intrinsics and the cameras alone, then the point updates by back-substitution
``dX_j = -V_j^-1 (g_j + W_j^T dc)`` (Hartley and Zisserman, "Multiple View Geometry", 2nd ed.,
appendix A6.3, algorithm A6.4; Triggs, McLauchlan, Hartley and Fitzgibbon, "Bundle adjustment:
a modern synthesis", 2000, sec. 6.1; the Schur eliminators of Ceres and g2o). The cost of an
iteration is linear in the number of points, its memory too.

For the covariance and the condition number the same elimination is done in square-root form
(:mod:`selfcal.images._schur_root`),
with orthogonal transformations instead of the normal equations: each point's rows are
reduced by the QR factorisation ``B_j = Q_j R_j`` (2 n x 3), which leaves ``A_j - Q_j Q_j^T A_j``
in the camera columns; the R factor ``R_c`` of all of them stacked has ``R_c^T R_c = S``, and
``[[R_p, Q^T A], [0, R_c]]`` (R_p block diagonal) is the R factor of the whole Jacobian. So the
K block of ``(J^T J)^-1`` is that of ``(R_c^T R_c)^-1`` and the singular values of J are those
of the block triangular factor, both without the dense (3 N x 3 N) point block.

Layout. The camera parameters live in *slots*: 5 for ``(fx, fy, skew, u0, v0)``, then 6 per
camera (the rotation increment ``omega``, ``R <- exp([omega]_x) R``, and the translation). The
fixed gauge (camera 1 = ``[I | 0]``, ``|t_2| = 1``, :mod:`selfcal.images._bundle`) uses all slots
but camera 1's six and the last of camera 2's, whose translation moves on the unit sphere in
two tangent coordinates (slots 3 and 4 of camera 2); the free gauge uses every slot. Arrays
carry a leading axis of T draws (the Levenberg-Marquardt iterations of many draws at once);
an unseen observation has zero blocks and a zero residual, a point seen in fewer than two
images is not *kept* (its blocks are all zero, and its V block is replaced by the identity so
that it takes a zero step).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import rotation_from_axis_angle
from selfcal._validation import EPS

__all__ = [
    "PARAMS",
    "CAMERA_SLOTS",
    "JacobianBlocks",
    "NormalSystem",
    "free_slots",
    "camera_columns",
    "rotations_from_vectors",
    "tangent_bases",
    "project",
    "jacobian_blocks",
    "normal_system",
    "schur_step",
    "newton_step",
    "quadratic_form",
    "by_point",
]

#: ``(fx, fy, skew, u0, v0)``.
PARAMS = 5
#: Slots per camera: the rotation increment (3) and the translation (3).
CAMERA_SLOTS = 6

#: A point block without a Cholesky factor (singular: a point on the line of the camera
#: centres that see it) is inverted by its eigenvalues above this share of the largest, as
#: ``numpy.linalg.pinv`` does (rounding of a 3 x 3 eigendecomposition: a few eps).
BLOCK_PINV_RTOL = 3 * EPS



def free_slots(n: int, gauge: str) -> NDArray[np.intp]:
    """Indices (P_c,) of the slots a gauge uses among the ``5 + 6 n`` of ``n`` cameras (a
    read-only array, one per (n, gauge))."""
    if gauge not in ("free", "fixed"):
        raise ValueError(f"gauge: expected 'fixed' or 'free' but got {gauge!r}")
    return _free_slots(int(n), gauge)


@functools.lru_cache(maxsize=64)
def _free_slots(n: int, gauge: str) -> NDArray[np.intp]:
    slots = np.arange(PARAMS + CAMERA_SLOTS * n)
    if gauge == "fixed":
        dropped = set(range(PARAMS, PARAMS + CAMERA_SLOTS)) | {PARAMS + 2 * CAMERA_SLOTS - 1}
        slots = np.array([s for s in slots if s not in dropped], dtype=np.intp)
    slots.flags.writeable = False
    return slots


def rotations_from_vectors(omega: NDArray[np.float64]) -> NDArray[np.float64]:
    """``exp([omega]_x)`` (..., 3, 3) for rotation vectors omega (..., 3) (Rodrigues)."""
    angle = np.linalg.norm(omega, axis=-1)
    moving = angle > 0
    axis = np.where(moving[..., None], omega / np.where(moving, angle, 1.0)[..., None], [1.0, 0.0, 0.0])
    out = np.asarray(rotation_from_axis_angle(axis, angle), dtype=np.float64)
    return np.where(moving[..., None, None], out, np.eye(3))


def tangent_bases(t2: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal bases (..., 3, 2) of the planes orthogonal to the unit vectors t2 (..., 3)."""
    _, _, Vt = np.linalg.svd(t2[..., None, :])
    return np.swapaxes(Vt[..., 1:, :], -1, -2)


def project(
    theta: NDArray[np.float64],
    R: NDArray[np.float64],
    t: NDArray[np.float64],
    X: NDArray[np.float64],
    seen: NDArray[np.bool_],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Pixels (T, n, N, 2), camera coordinates (T, n, N, 3) and normalised points (T, n, N, 2).

    ``theta`` (T, 5), ``R`` (T, n, 3, 3), ``t`` (T, n, 3), ``X`` (T, N, 3), ``seen`` (T, n, N). Where
    a point is not seen the depth is taken as 1 (its pixel is then meaningless, and zeroed by the
    callers), so that a point behind or on the plane of a camera that does not see it costs
    nothing.
    """
    Xc = X[:, None] @ np.swapaxes(R, -1, -2) + t[:, :, None, :]
    z = np.where(seen, Xc[..., 2], 1.0)
    m = Xc[..., :2] / z[..., None]
    fx, fy, skew, u0, v0 = (theta[:, i, None, None] for i in range(PARAMS))
    u = fx * m[..., 0] + skew * m[..., 1] + u0
    v = fy * m[..., 1] + v0
    return np.stack([u, v], axis=-1), Xc, m


class JacobianBlocks(NamedTuple):
    """The Jacobian blocks of every observation of T draws (:func:`jacobian_blocks`)."""

    K: NDArray[np.float64]  # (T, n, N, 2, 5)
    cameras: NDArray[np.float64]  # (T, n, N, 2, 6)
    points: NDArray[np.float64]  # (T, n, N, 2, 3)


def jacobian_blocks(
    theta: NDArray[np.float64],
    R: NDArray[np.float64],
    t: NDArray[np.float64],
    X: NDArray[np.float64],
    seen: NDArray[np.bool_],
    gauge: str = "fixed",
    basis: NDArray[np.float64] | None = None,
) -> JacobianBlocks:
    """The analytic Jacobian blocks of every observation, zero where unseen.

    Returns ``JK`` (T, n, N, 2, 5) in ``(fx, fy, skew, u0, v0)``, ``Jc`` (T, n, N, 2, 6) in camera
    k's six slots and ``Jp`` (T, n, N, 2, 3) in point j's coordinates. ``gauge="fixed"``: camera
    1's slots are zero and camera 2's translation is in the two tangent coordinates
    (:func:`tangent_bases` of ``t_2``; its sixth slot zero); ``gauge="free"``: every camera's
    rotation increment and translation. ``basis`` (T, 5, 5): the intrinsics move as ``theta +
    basis @ step`` (priors: a zero column holds its parameter, square pixels tie fy to fx), so
    ``JK`` becomes ``JK @ basis``; None, every parameter free.
    """
    _, Xc, m = project(theta, R, t, X, seen)
    inv_z = 1.0 / np.where(seen, Xc[..., 2], 1.0)
    fx, fy, skew = (theta[:, i, None, None] for i in range(3))
    # d pixel / d camera coordinates (T, n, N, 2, 3): [[fx, skew], [0, fy]] times d m / d Xc
    G = np.zeros(Xc.shape[:-1] + (2, 3))
    G[..., 0, 0] = fx * inv_z
    G[..., 0, 1] = skew * inv_z
    G[..., 0, 2] = -(fx * m[..., 0] + skew * m[..., 1]) * inv_z
    G[..., 1, 1] = fy * inv_z
    G[..., 1, 2] = -fy * m[..., 1] * inv_z
    mask = seen[..., None, None]
    G = np.where(mask, G, 0.0)
    JK = np.zeros(Xc.shape[:-1] + (2, PARAMS))
    JK[..., 0, 0] = m[..., 0]
    JK[..., 0, 2] = m[..., 1]
    JK[..., 0, 3] = 1.0
    JK[..., 1, 1] = m[..., 1]
    JK[..., 1, 4] = 1.0
    JK = np.where(mask, JK, 0.0)
    if basis is not None:
        JK = JK @ basis[:, None, None]
    rotated = Xc - t[:, :, None, :]  # R_k X_j
    # d pixel / d omega = -G [R_k X_j]_x: row a is (R_k X_j) x G_a
    d_omega = np.cross(rotated[..., None, :], G)
    Jc = np.where(mask, np.concatenate([d_omega, G], axis=-1), 0.0)
    if gauge == "fixed":
        Jc[:, 0] = 0.0
        basis = tangent_bases(t[:, 1])  # (T, 3, 2)
        Jc[:, 1, ..., 3:5] = np.einsum("tjac,tcd->tjad", G[:, 1], basis)
        Jc[:, 1, ..., 5] = 0.0
    elif gauge != "free":
        raise ValueError(f"gauge: expected 'fixed' or 'free' but got {gauge!r}")
    Jp = G @ R[:, :, None]
    return JacobianBlocks(JK, Jc, Jp)


def by_point(blocks: NDArray[np.float64]) -> NDArray[np.float64]:
    """(T, n, N, 2, c) -> (T, N, 2 n, c): one point's rows, image by image."""
    T, n, N, _, c = blocks.shape
    return np.ascontiguousarray(blocks.transpose(0, 2, 1, 3, 4)).reshape(T, N, 2 * n, c)


@dataclasses.dataclass
class NormalSystem:
    """The column-scaled normal equations ``[[U, W], [W^T, V]] = D^-1 J^T J D^-1`` of T draws in
    block form, with the gradient ``D^-1 J^T r`` (D the column norms of J).

    Attributes
    ----------
    U : (T, P_c, P_c)
        Intrinsics and cameras (the gauge's slots).
    W : (T, N, P_c, 3)
        Cameras against each point.
    V : (T, N, 3, 3)
        Each point's block; the identity for a point that is not kept.
    gc : (T, P_c)
    gp : (T, N, 3)
    dc : (T, P_c)
        Column norms of the camera columns (1 for a zero column).
    dp : (T, N, 3)
        Column norms of the point columns (1 for a zero column).
    """

    U: NDArray[np.float64]
    W: NDArray[np.float64]
    V: NDArray[np.float64]
    gc: NDArray[np.float64]
    gp: NDArray[np.float64]
    dc: NDArray[np.float64]
    dp: NDArray[np.float64]

    def take(self, idx: NDArray[np.intp]) -> NormalSystem:
        """The draws ``idx``."""
        return NormalSystem(*(getattr(self, f.name)[idx] for f in dataclasses.fields(self)))

    def put(self, idx: NDArray[np.intp], other: NormalSystem) -> None:
        """Overwrite the draws ``idx`` with ``other``'s."""
        for f in dataclasses.fields(self):
            getattr(self, f.name)[idx] = getattr(other, f.name)


def _norms(gram_diagonal: NDArray[np.float64]) -> NDArray[np.float64]:
    d = np.sqrt(gram_diagonal)
    return np.where(d > 0, d, 1.0)


def camera_columns(n: int, free: NDArray[np.intp]) -> list[tuple[int, NDArray[np.intp], NDArray[np.intp]]]:
    """Per camera k with columns in the gauge: ``(k, slots, columns)``, its slots (of 0..5) that
    the gauge ``free`` uses and their columns in the gauge's layout (read-only arrays: one
    layout per gauge, shared by every iteration)."""
    return _camera_columns(int(n), np.ascontiguousarray(free, dtype=np.intp).tobytes())


@functools.lru_cache(maxsize=64)
def _camera_columns(n: int, free_key: bytes) -> list[tuple[int, NDArray[np.intp], NDArray[np.intp]]]:
    free = np.frombuffer(free_key, dtype=np.intp)
    out = []
    for k in range(n):
        slots = PARAMS + CAMERA_SLOTS * k + np.arange(CAMERA_SLOTS)
        used = np.isin(slots, free)
        if np.any(used):
            columns = (np.flatnonzero(used), np.searchsorted(free, slots[used]))
            for a in columns:
                a.flags.writeable = False
            out.append((k, *columns))
    return out


def normal_system(
    blocks: JacobianBlocks,
    r: NDArray[np.float64],
    free: NDArray[np.intp],
    kept: NDArray[np.bool_],
) -> NormalSystem:
    """The column-scaled normal equations and gradient of :func:`jacobian_blocks` and residuals
    ``r`` (T, n, N, 2), in the slots ``free`` (:func:`free_slots`); ``kept`` (T, N)."""
    JK, Jc, Jp = blocks
    T, n, N = JK.shape[:3]
    Pc = free.size
    JKf = JK.reshape(T, n * N * 2, PARAMS)
    Jck = Jc.reshape(T, n, N * 2, CAMERA_SLOTS)
    JKk = JK.reshape(T, n, N * 2, PARAMS)
    rk = r.reshape(T, n, N * 2)
    UKc = np.swapaxes(JKk, -1, -2) @ Jck  # (T, n, 5, 6)
    Ucc = np.swapaxes(Jck, -1, -2) @ Jck  # (T, n, 6, 6)
    gck = np.einsum("tkmp,tkm->tkp", Jck, rk)
    Wc = (np.swapaxes(Jc, -1, -2) @ Jp).transpose(0, 2, 1, 3, 4)  # (T, N, n, 6, 3)
    Jpj = by_point(Jp)
    U = np.zeros((T, Pc, Pc))
    g = np.zeros((T, Pc))
    U[:, :PARAMS, :PARAMS] = np.swapaxes(JKf, -1, -2) @ JKf
    g[:, :PARAMS] = np.einsum("tmp,tm->tp", JKf, r.reshape(T, -1))
    for k, slots, cols in camera_columns(n, free):
        U[:, :PARAMS, cols] = UKc[:, k][..., slots]
        U[:, cols, :PARAMS] = np.swapaxes(UKc[:, k][..., slots], -1, -2)
        U[:, cols[:, None], cols] = Ucc[:, k][:, slots[:, None], slots]
        g[:, cols] = gck[:, k][:, slots]
    W = np.concatenate(
        [np.swapaxes(by_point(JK), -1, -2) @ Jpj,
         Wc.reshape(T, N, CAMERA_SLOTS * n, 3)[:, :, free[PARAMS:] - PARAMS]],
        axis=2,
    )
    V = np.swapaxes(Jpj, -1, -2) @ Jpj
    gp = np.einsum("tjmp,tjm->tjp", Jpj, by_point(r[..., None])[..., 0])
    diagonal = np.diagonal(U, axis1=-2, axis2=-1)
    held = diagonal[:, :PARAMS] == 0
    dc = _norms(diagonal)
    dp = _norms(np.diagonal(V, axis1=-2, axis2=-1))
    U /= dc[:, :, None] * dc[:, None, :]
    W /= dc[:, None, :, None]
    W /= dp[:, :, None, :]
    V /= dp[..., :, None] * dp[..., None, :]
    V[~kept] = np.eye(3)
    if np.any(held):
        # an intrinsic the data do not move (held by a prior): a unit diagonal, so that it takes
        # a zero step, as a point that is not kept does
        t_held, k_held = np.nonzero(held)
        U[t_held, k_held, k_held] = 1.0
    return NormalSystem(U=U, W=W, V=V, gc=g / dc, gp=gp / dp, dc=dc, dp=dp)


def _cholesky_factors(flat: NDArray[np.float64], out: NDArray[np.float64], failed: list[int], first: int) -> None:
    """``C^-T`` of the Cholesky factors of the blocks ``flat`` (B, 3, 3) into ``out``, and the
    indices (offset by ``first``) of the blocks that have none: one batched call for the stack,
    halved where LAPACK refuses it, so that a few singular blocks among thousands cost a few
    batched calls each (every block still goes through LAPACK on its own: the same bits as one
    call per block)."""
    try:
        out[...] = np.swapaxes(np.linalg.inv(np.linalg.cholesky(flat)), -1, -2)
        return
    except np.linalg.LinAlgError:
        pass
    if flat.shape[0] == 1:
        failed.append(first)
        return
    half = flat.shape[0] // 2
    _cholesky_factors(flat[:half], out[:half], failed, first)
    _cholesky_factors(flat[half:], out[half:], failed, first + half)


def _inverse_factors(V: NDArray[np.float64]) -> NDArray[np.float64]:
    """Factors F (..., 3, 3) with ``F F^T = V^-1`` of symmetric positive semi-definite blocks V:
    ``F = C^-T`` of the Cholesky factor ``V = C C^T``; for a block that has none (singular),
    ``U diag(lambda^-1/2) U^T`` of its eigenvalues above :data:`BLOCK_PINV_RTOL` (``F F^T``
    the pseudo-inverse)."""
    try:  # one batched call; F is a transposed view, a layout the products downstream round by
        return np.swapaxes(np.linalg.inv(np.linalg.cholesky(V)), -1, -2)
    except np.linalg.LinAlgError:
        pass
    flat = V.reshape((-1,) + V.shape[-2:])
    out = np.empty_like(flat)
    failed: list[int] = []
    half = flat.shape[0] // 2
    _cholesky_factors(flat[:half], out[:half], failed, 0)
    _cholesky_factors(flat[half:], out[half:], failed, half)
    for i in failed:
        lam, U = np.linalg.eigh(flat[i])
        big = lam > BLOCK_PINV_RTOL * max(float(lam[-1]), 0.0)
        out[i] = (U * np.where(big, 1.0 / np.sqrt(np.where(big, lam, 1.0)), 0.0)) @ U.T
    return out.reshape(V.shape)


def _with_damped_diagonal(M: NDArray[np.float64], damping: NDArray[np.float64]) -> NDArray[np.float64]:
    """``M + lambda diag(M)`` for a stack M (T, ..., m, m) and lambda (T,) (Marquardt)."""
    diag = np.diagonal(M, axis1=-2, axis2=-1)
    lam = damping.reshape(damping.shape + (1,) * (diag.ndim - 1))
    return M + (lam * diag)[..., None] * np.eye(M.shape[-1])


def _reduced(
    system: NormalSystem, damping: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The reduced camera system ``S`` (T, P_c, P_c), its right-hand side (T, P_c) and the point
    blocks' inverse factors F (T, N, 3, 3), ``F_j F_j^T = V_j^-1``, of the damped normal
    equations. ``S = U - sum_j L_j L_j^T`` with ``L_j = W_j F_j``: a symmetric rank-3N update,
    a product of a matrix with its transpose."""
    T, N, Pc, _ = system.W.shape
    F = _inverse_factors(_with_damped_diagonal(system.V, damping))
    L = np.ascontiguousarray((system.W @ F).transpose(0, 2, 1, 3)).reshape(T, Pc, 3 * N)
    S = _with_damped_diagonal(system.U, damping) - L @ np.swapaxes(L, -1, -2)
    Fg = np.einsum("tjba,tjb->tja", F, system.gp).reshape(T, 3 * N)
    rhs = system.gc - np.einsum("tpm,tm->tp", L, Fg)
    return S, rhs, F


def _back_substituted(
    system: NormalSystem, F: NDArray[np.float64], dc: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The point steps ``-V_j^-1 (g_j + W_j^T dc)`` (T, N, 3), ``V_j^-1 = F_j F_j^T``."""
    rhs = system.gp + np.einsum("tjpa,tp->tja", system.W, dc)
    return -np.einsum("tjab,tjb->tja", F, np.einsum("tjcb,tjc->tjb", F, rhs))


def schur_step(
    system: NormalSystem, damping: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The Levenberg-Marquardt step of ``(H + lambda diag(H)) delta = -g`` (scaled), with the
    points eliminated: camera steps (T, P_c) and point steps (T, N, 3); NaN for a draw whose
    reduced system LAPACK finds singular."""
    S, rhs, F = _reduced(system, damping)
    dc: NDArray[np.float64]
    try:
        dc = -np.asarray(np.linalg.solve(S, rhs[..., None])[..., 0], dtype=np.float64)
    except np.linalg.LinAlgError:
        dc = np.full_like(rhs, np.nan)
        for i in range(S.shape[0]):
            try:
                dc[i] = -np.linalg.solve(S[i], rhs[i])
            except np.linalg.LinAlgError:
                pass
    return dc, _back_substituted(system, F, dc)


def newton_step(system: NormalSystem) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The undamped (Gauss-Newton) step, the reduced camera system solved by its pseudo-inverse
    (least squares, as for a singular one: the minimum-norm camera step)."""
    S, rhs, F = _reduced(system, np.zeros(system.U.shape[0]))
    dc = -np.einsum("tpq,tq->tp", np.linalg.pinv(S, hermitian=True), rhs)
    return dc, _back_substituted(system, F, dc)


def quadratic_form(
    system: NormalSystem, dc: NDArray[np.float64], dp: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``g^T delta`` and ``delta^T H delta`` (T,) of the undamped scaled system for steps (dc, dp)."""
    linear = np.einsum("tp,tp->t", system.gc, dc) + np.einsum("tja,tja->t", system.gp, dp)
    quad = (
        np.einsum("tp,tp->t", dc, np.einsum("tpq,tq->tp", system.U, dc))
        + 2 * np.einsum("tp,tp->t", dc, np.einsum("tjpa,tja->tp", system.W, dp))
        + np.einsum("tja,tja->t", dp, np.einsum("tjab,tjb->tja", system.V, dp))
    )
    return linear, quad
