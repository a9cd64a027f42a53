"""The linear dual-quadric step with the camera scales estimated (paper eq. (3), (4),
section 2.2): the starts of its scale-free equations (Pollefeys' linear equations, IJCV 2004,
sec. 5.3, and the dual quadric of the Kruppa conic), the frame its solution defines, the linear
step at the estimated scales and the rank-3 projection (or the rank-3 constraint).
:mod:`selfcal.images._linear` holds what it shares with the Kruppa step.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._calibrate import calibrate_quadric, intrinsics_from_conic
from selfcal._matrices import quadric_blocks
from selfcal._simulate import image_pairs
from selfcal._validation import EPS, as_array
from selfcal._vech import unvech, vech
from selfcal.images._linear import (
    FOCAL_PRIORS,
    LinearResult,
    consistent_with,
    inconsistency_of,
    judged_status,
    kruppa_scale_fit,
    quadric_congruence,
    rows_normalised,
    signed_null_vector,
)
from selfcal.images._reconstruct import fundamental_from_cameras
from selfcal.images._scales import ISO, block_scales, fit_scale_free, scale_free_singular_values

__all__ = [
    "POLLEFEYS_WEIGHTS",
    "PSD_TOL",
    "affine_frame",
    "cameras_in_frame",
    "dual_quadric_from_conic",
    "plane_from_dual_quadric",
    "quadric_linear",
    "quadric_starts",
    "rank3_dual_quadric",
]

#: Weights of Pollefeys' soft linear constraints on ``omega*_k = P_k Omega* P_k^T`` in normalised
#: image coordinates (IJCV 2004, eq. (14)): (w11-w33)/9, (w22-w33)/9 (focal within a factor 3 of
#: the prior), (w11-w22)/0.2 (aspect ratio within 20%), w12/0.1 (skew), w13/0.1, w23/0.1
#: (principal point within 10% of the image size from the centre).
POLLEFEYS_WEIGHTS: dict[str, float] = {
    "focal": 1 / 9,
    "aspect": 1 / 0.2,
    "skew": 1 / 0.1,
    "principal": 1 / 0.1,
}

#: Largest |eigenvalue| of a rank-3-enforced Omega* of the wrong sign, relative to the largest,
#: still accepted as rounding: the eigenvalues of a symmetric 4x4 are accurate to ~4 eps ||.||.
PSD_TOL = 64 * EPS


def rank3_dual_quadric(Omega: Any) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Nearest rank-3 symmetric matrix (..., 4, 4), signed so that trace(C) > 0, and PSD flag.

    The eigenvalue of smallest magnitude is set to 0 (the closest rank-3 matrix in the
    Frobenius norm); the flag is whether the other three have one sign (to :data:`PSD_TOL`).
    """
    Omega = as_array(Omega, "Omega", (4, 4), allow_object=False)
    w, V = np.linalg.eigh(0.5 * (Omega + np.swapaxes(Omega, -1, -2)))
    smallest = np.argmin(np.abs(w), axis=-1)
    w = w.copy()
    np.put_along_axis(w, smallest[..., None], 0.0, axis=-1)
    O3 = (V * w[..., None, :]) @ np.swapaxes(V, -1, -2)
    sign = np.where(np.trace(O3[..., :3, :3], axis1=-2, axis2=-1) < 0, -1.0, 1.0)
    O3 = O3 * sign[..., None, None]
    ws = w * sign[..., None]
    scale = np.max(np.abs(ws), axis=-1, keepdims=True)
    psd = np.all(ws >= -PSD_TOL * scale, axis=-1)
    return O3, psd


def _pollefeys_rows(P: NDArray[np.float64], K0: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pollefeys' weighted linear rows (T, 6n, 10) on y from all n cameras (T, n, 3, 4)."""
    _, R = quadric_blocks(np.linalg.inv(K0) @ P)  # R y = vech(omega) in (11,12,13,22,23,33)
    w = POLLEFEYS_WEIGHTS
    rows = np.stack(
        [
            w["focal"] * (R[..., 0, :] - R[..., 5, :]),
            w["focal"] * (R[..., 3, :] - R[..., 5, :]),
            w["aspect"] * (R[..., 0, :] - R[..., 3, :]),
            w["skew"] * R[..., 1, :],
            w["principal"] * R[..., 2, :],
            w["principal"] * R[..., 4, :],
        ],
        axis=-2,
    )
    return rows.reshape(P.shape[0], -1, 10)


def dual_quadric_from_conic(P: Any, C: Any) -> NDArray[np.float64]:
    """The dual quadric ``vech(Omega*)`` (T, 10) whose conic is C, fitted to the cameras.

    With ``Omega* = [[C, -u], [-u^T, w]]`` (``u = C b`` for the plane at infinity (b, 1),
    ``w = b^T C b``) and ``P_k = [M_k | m_k]``, camera k's equation ``P_k Omega* P_k^T = s'_k C``
    is linear in ``(u, w, s'_k)``: ``M C M^T - M u m^T - m u^T M^T + w m m^T - s'_k C = 0``.
    They are solved in the least-squares sense (Frobenius norm) over all cameras 2..n.

    Parameters
    ----------
    P : array_like (T, n, 3, 4)
        Cameras, camera 1 = ``[I | 0]``.
    C : array_like (T, 3, 3)
        Conics.
    """
    P = as_array(P, "P", (None, None, 3, 4), allow_object=False)
    C = as_array(C, "C", (None, 3, 3), allow_object=False)
    M, m = P[:, 1:, :, :3], P[:, 1:, :, 3]
    T, k = M.shape[:2]
    iso = lambda S: vech(S) * ISO  # noqa: E731 - a one-line isometry
    cols = []
    for j in range(3):
        Mu = M[..., :, j]  # M e_j
        S = -(Mu[..., :, None] * m[..., None, :])
        cols.append(iso(S + np.swapaxes(S, -1, -2)))
    cols.append(iso(m[..., :, None] * m[..., None, :]))
    A = np.zeros((T, k, 6, 4 + k))
    A[..., :4] = np.stack(cols, axis=-1)
    Ck = np.broadcast_to(iso(C)[:, None, :], (T, k, 6))
    for i in range(k):
        A[:, i, :, 4 + i] = -Ck[:, i]
    b = -iso(M @ C[:, None] @ np.swapaxes(M, -1, -2))
    z = (np.linalg.pinv(A.reshape(T, 6 * k, 4 + k)) @ b.reshape(T, 6 * k, 1))[..., 0]
    Omega = np.zeros((T, 4, 4))
    Omega[:, :3, :3] = C
    Omega[:, :3, 3] = -z[:, :3]
    Omega[:, 3, :3] = -z[:, :3]
    Omega[:, 3, 3] = z[:, 3]
    return vech(Omega)


def quadric_starts(P_int: NDArray[np.float64]) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """The starts (T, S, 10) of the quadric step for cameras in normalised coordinates."""
    T, n = P_int.shape[:2]
    starts = []
    for f in FOCAL_PRIORS:
        y0 = signed_null_vector(_pollefeys_rows(P_int, np.diag([f, f, 1.0])), np.ones((T, 10)))
        starts.append(y0 * np.where(y0[:, 5:6] < 0, -1.0, 1.0))
    pairs = image_pairs(n, "all")
    i = [p[0] - 1 for p in pairs]
    j = [p[1] - 1 for p in pairs]
    F, e = fundamental_from_cameras(P_int[:, i], P_int[:, j])
    kruppa = kruppa_scale_fit(F, e)
    starts.append(dual_quadric_from_conic(P_int, unvech(kruppa.v)))
    names = tuple(f"f={f:g}" for f in FOCAL_PRIORS) + ("kruppa",)
    return np.stack(starts, axis=1), names


def affine_frame(Omega: NDArray[np.float64], P: NDArray[np.float64]) -> NDArray[np.float64]:
    """The frame of the linear step on the quadric side, ``H = [[I, 0], [-b^T, 1]] diag(1, 1,
    1, d)`` (T, 4, 4), from a dual quadric ``Omega`` (T, 4, 4) and the cameras P (T, n, 3, 4).

    ``P_k H = [Q_k | d m_k]`` with ``Q_k = M_k - m_k b^T``: the frame where Omega's plane at
    infinity ``(b, 1)`` is ``(0, 0, 0, 1)`` (so ``H^-1 Omega H^-T`` has a vanishing last column
    when Omega has rank 3), its fourth coordinate scaled so that the cameras' last columns have
    the root-mean-square norm of their other columns on average (``d^2 = mean_k |Q_k|_F^2 /
    (3 |m_k|^2)``, which no rescaling of a camera changes). Both are fixed by Omega and the
    cameras' geometry, not by the frame the reconstruction came in. Camera 1 stays
    ``[I | 0]``. Where C is singular, b = 0.
    """
    C = Omega[..., :3, :3]
    ok = np.abs(np.linalg.det(C)) > EPS * np.linalg.norm(C, axis=(-2, -1)) ** 3
    safe = np.where(ok[..., None, None], C, np.eye(3))
    b = np.where(ok[..., None], -np.linalg.solve(safe, Omega[..., :3, 3:4])[..., 0], 0.0)
    H = np.broadcast_to(np.eye(4), Omega.shape).copy()
    H[..., 3, :3] = -b
    moved = P[:, 1:] @ H[:, None]
    ratio = np.sum(moved[..., :3] ** 2, axis=(-2, -1)) / (3 * np.sum(moved[..., 3] ** 2, axis=-1))
    H[..., 3, 3] = np.sqrt(np.mean(ratio, axis=-1))
    return H


def cameras_in_frame(P: NDArray[np.float64], H: NDArray[np.float64]) -> NDArray[np.float64]:
    """``P_k H`` (T, n, 3, 4), cameras 2..n scaled to unit Frobenius norm (which changes only
    the scales s'_k of eq. (3)); camera 1 stays ``[I | 0]`` for ``H = [[I, 0], [c^T, d]]``."""
    out = P @ H[:, None]
    norms = np.linalg.norm(out, axis=(-2, -1), keepdims=True)
    norms[:, 0] = 1.0
    out = out / norms
    out[:, 0] = np.eye(3, 4)
    return out


def _rank3_intrinsics(B: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
    """K of every B (T, r, 10) by :func:`selfcal.calibrate_quadric` with the rank-3
    constraint, whether it is definite, and whether the constraint left the solution unique
    (False: a null space of dimension >= 3, or two rank-3 roots: critical)."""
    T = B.shape[0]
    try:
        K, ok = calibrate_quadric(B, enforce_rank3=True, return_valid=True)
        return K, ok, np.ones(T, dtype=bool)
    except ValueError:
        K = np.full((T, 3, 3), np.nan)
        ok = np.zeros(T, dtype=bool)
        unique = np.ones(T, dtype=bool)
        for t in range(T):
            try:
                K[t], ok[t] = calibrate_quadric(B[t], enforce_rank3=True, return_valid=True)
            except ValueError:
                unique[t] = False
        return K, ok, unique


def quadric_linear(
    P: Any, K0: Any, *, inconsistency: Any = None, rank3: bool = False
) -> LinearResult:
    """Linear dual-quadric calibration with the camera scales estimated (module docstring).

    The scale-free equations are solved in the reconstruction's frame, then again (from that
    solution) after moving the reconstruction to the frame where the solution's plane at
    infinity is ``(0, 0, 0, 1)`` (:func:`affine_frame`): the residual does not depend on the
    frame, but a frame whose plane at infinity is far from ``(0, 0, 0, 1)`` gives Omega* a last
    column many orders larger than C and the products ``P_k Omega* P_k^T`` lose those digits
    (measured: up to 2e-8 relative error of K at zero noise). The linear step at the estimated
    scales runs in that frame too (``matrix`` and ``solution`` are in it; ``omega`` is mapped
    back to the reconstruction's frame).

    Parameters
    ----------
    P : array_like (T, n, 3, 4)
        Projective cameras of all n views, camera 1 = ``[I | 0]``, in the route's frame.
    K0 : array_like (3, 3)
        The route's prior intrinsics (``K_N`` in pixels, I in normalised coordinates).
    inconsistency : array_like (T,), optional
        As for :func:`kruppa_linear`.
    rank3 : bool
        Solve the final B(s') with the rank-3 constraint (:func:`selfcal.calibrate_quadric`
        with ``enforce_rank3=True``) instead of the null vector and the rank-3 projection: a
        one-dimensional family of solutions of the scale-free equations (a fixating capture,
        where B(s') has a two-dimensional null space at the true scales) is then resolved by
        ``det Omega* = 0``, and only a larger family, or several rank-3 roots, is critical.
    """
    P = as_array(P, "P", (None, None, 3, 4), allow_object=False)
    if not np.array_equal(P[:, 0], np.broadcast_to(np.eye(3, 4), P[:, 0].shape)):
        raise ValueError("P: expected camera 1 = [I | 0] (the frame of eq. (3)) but it is not")
    K0 = as_array(K0, "K0", (3, 3), allow_object=False)
    # stage 1 in normalised coordinates (the cameras K0^-1 P_k G of the same frame, G =
    # diag(K0, 1)), whatever the route's frame, judged there too
    G = np.eye(4)
    G[:3, :3] = K0
    P_int = cameras_in_frame(np.linalg.inv(K0) @ P @ G, np.broadcast_to(np.eye(4), (P.shape[0], 4, 4)))
    starts, names = quadric_starts(P_int)
    first = fit_scale_free(*quadric_blocks(P_int[:, 1:]), starts)
    H_int = affine_frame(unvech(first.v), P_int)
    P_int = cameras_in_frame(P_int, H_int)
    Hinv = np.linalg.inv(H_int)
    start = vech(Hinv @ unvech(first.v) @ np.swapaxes(Hinv, -1, -2))
    L_N, R_N = quadric_blocks(P_int[:, 1:])
    # one start: the other minima are those the first solve's starts reached
    fit = replace(
        fit_scale_free(L_N, R_N, start[:, None]),
        rival=first.rival, rival_residual=first.rival_residual,
    )
    sv = scale_free_singular_values(fit.v, L_N, R_N)
    # the linear step in the route's frame: the same affine frame there, G H G^-1
    H = G @ H_int @ np.linalg.inv(G)
    Pk = cameras_in_frame(P, H)[:, 1:]
    L, R = quadric_blocks(Pk)
    T10 = quadric_congruence(K0)
    y_fit = fit.v @ T10.T
    s = block_scales(y_fit, L, R)
    B = rows_normalised(L, R, s)
    y = signed_null_vector(B, y_fit)
    O3, psd = rank3_dual_quadric(unvech(y))
    k = P.shape[1] - 1
    noise = inconsistency_of(inconsistency, P.shape[0])
    consistent = consistent_with(fit, noise)
    if rank3:
        K, definite, unique = _rank3_intrinsics(B)
        status, family = judged_status(sv, fit, consistent, definite, noise, 1, k, 5 * k - 9)
        status = np.where(unique, status, "critical")
    else:
        K, definite = intrinsics_from_conic(O3[..., :3, :3])
        status, family = judged_status(sv, fit, consistent, definite & psd, noise, 0, k, 5 * k - 9)
    ok = status == "ok"
    K[~ok] = np.nan
    return LinearResult(
        K=K, valid=ok, status=status, family=family, converged=fit.converged,
        consistent=consistent,
        iterations=first.iterations + fit.iterations, residual=fit.residual,
        singular_values=sv, solution=y_fit, rival=first.rival @ T10.T,
        rival_residual=fit.rival_residual,
        start=tuple(names[i] for i in first.start), matrix=B, scales=s,
        omega=H @ O3 @ np.swapaxes(H, -1, -2), frame=H,
    )


def plane_from_dual_quadric(Omega: Any) -> NDArray[np.float64]:
    """``b`` (..., 3) with ``Omega*[:3, 3] = -C b`` (the plane at infinity is (b, 1))."""
    Omega = as_array(Omega, "Omega", (4, 4), allow_object=False)
    return -np.linalg.solve(Omega[..., :3, :3], Omega[..., :3, 3:4])[..., 0]
