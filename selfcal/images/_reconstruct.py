"""A projective reconstruction consistent across views: canonical cameras from the first pair,
linear triangulation, then resection of every further camera (Hartley and Zisserman, sec. 9.5,
12.2 and 7.1).

Done in Pollefeys' normalised image coordinates ``x_N = K_N^-1 x`` (the DLTs are then well
conditioned); the cameras are returned in both frames: ``P_N`` (camera 1 = ``[I | 0]`` in
normalised coordinates) and ``P`` in pixels, ``P = K_N P_N T`` with ``T = diag(K_N^-1, 1)`` so
that camera 1 is ``[I | 0]`` in pixels too (the convention of :func:`selfcal.quadric_matrix`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import cross_matrix, homogeneous
from selfcal._svd import thin_svd
from selfcal._validation import as_array

#: Smallest singular value of the point matrix, relative to the largest, accepted for resection:
#: below ~ sqrt(eps) the points are coplanar to within rounding of their coordinates and the
#: camera is not determined.
RESECTION_RANK_TOL = float(np.sqrt(np.finfo(np.float64).eps))

#: Rounds of (triangulate from all views, resect all views) after the two-view start: in the
#: rigs of the end-to-end study (:mod:`selfcal.beyond`) the reprojection error reaches the pixel-noise level
#: after two or three rounds (measured: 1.07 -> 0.97 -> 0.966 -> 0.961 px median at 1 px noise).
RECONSTRUCTION_REFINEMENTS = 3

#: ``|det M| <= tol ||M||_F^3`` for camera 1's left block means it is singular to rounding.
CANONICAL_DET_TOL = 64 * float(np.finfo(np.float64).eps)

__all__ = [
    "normalizing_intrinsics",
    "canonical_cameras_from_fundamental",
    "triangulate",
    "resect",
    "resection_inconsistency",
    "canonicalize",
    "projective_reconstruction",
    "fundamental_from_cameras",
    "RECONSTRUCTION_REFINEMENTS",
]


def normalizing_intrinsics(width: float, height: float) -> NDArray[np.float64]:
    """Pollefeys' ``K_N = [[w + h, 0, w / 2], [0, w + h, h / 2], [0, 0, 1]]`` (3, 3).

    ``K_N^-1`` maps the image to about [-1, 1]^2 with a focal length near 1 for common lenses
    (Pollefeys, Koch and Van Gool, "Self-calibration and metric reconstruction in spite of
    varying and unknown intrinsic camera parameters", IJCV 1999, sec. 4.1).
    """
    w, h = float(width), float(height)
    if not (np.isfinite(w) and np.isfinite(h) and w > 0 and h > 0):
        raise ValueError(f"width, height: expected positive image sizes but got {width!r}, {height!r}")
    return np.array([[w + h, 0.0, w / 2], [0.0, w + h, h / 2], [0.0, 0.0, 1.0]])


def canonical_cameras_from_fundamental(F: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``P1 = [I | 0]``, ``P2 = [[e']_x F | e']`` (..., 3, 4) for F (..., 3, 3) (H&Z result 9.14).

    ``e'`` is the unit left null vector of F.
    """
    F = as_array(F, "F", (3, 3), allow_object=False)
    U, _, _ = np.linalg.svd(F)
    e = U[..., :, 2]
    P2 = np.concatenate([cross_matrix(e) @ F, e[..., :, None]], axis=-1)
    P1 = np.broadcast_to(np.eye(3, 4), P2.shape).copy()
    return P1, P2



def triangulate(P: Any, x: Any) -> NDArray[np.float64]:
    """Linear (DLT) triangulation from any number of views.

    Parameters
    ----------
    P : array_like (..., v, 3, 4)
        Cameras.
    x : array_like (..., v, N, 2)
        Image points of the N points in every view.

    Returns
    -------
    X : ndarray (..., N, 4)
        Homogeneous points of unit norm: the SVD null vector of the 2v x 4 system
        ``x P^3 - P^1``, ``y P^3 - P^2`` stacked over the views.
    """
    P = as_array(P, "P", (None, 3, 4), allow_object=False)
    x = as_array(x, "x", (None, None, 2), allow_object=False)
    rows_u = x[..., 0:1] * P[..., None, 2, :] - P[..., None, 0, :]  # (..., v, N, 4)
    rows_v = x[..., 1:2] * P[..., None, 2, :] - P[..., None, 1, :]
    M = np.concatenate([rows_u, rows_v], axis=-3)  # (..., 2v, N, 4)
    M = np.moveaxis(M, -2, -3)  # (..., N, 2v, 4)
    M = M / np.linalg.norm(M, axis=-1, keepdims=True)
    _, _, Vt = thin_svd(M, compute_u=False)
    return Vt[..., -1, :]


def _resection_system(
    X: NDArray[np.float64], x: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The row-normalised DLT system (..., 2N, 12) of the resection and the projective
    normalisation N3 (..., 4, 4) of the points it is written in."""
    if X.shape[-2] < 6:
        raise ValueError(f"X: expected at least 6 points for resection but got {X.shape[-2]}")
    # projective normalisation of the points: X = U S W^T, X' = X W S^-1 has orthonormal
    # columns (a point set near the plane X4 = 0 of the frame is otherwise badly scaled)
    _, S, Wt = thin_svd(X, compute_u=False)
    if np.any(S[..., -1] <= S[..., 0] * RESECTION_RANK_TOL):
        raise ValueError("X: expected points spanning projective 3-space but they are coplanar")
    N3 = np.swapaxes(Wt, -1, -2) / S[..., None, :]  # (..., 4, 4): X' = X N3
    Xn = X @ N3
    zero = np.zeros_like(Xn)
    r1 = np.concatenate([Xn, zero, -x[..., 0:1] * Xn], axis=-1)
    r2 = np.concatenate([zero, Xn, -x[..., 1:2] * Xn], axis=-1)
    M = np.concatenate([r1, r2], axis=-2)
    return M / np.linalg.norm(M, axis=-1, keepdims=True), N3


def resect(X: Any, x: Any) -> NDArray[np.float64]:
    """Linear (DLT) camera resection: P (..., 3, 4) of unit Frobenius norm from X (..., N, 4)
    and x (..., N, 2), N >= 6 (H&Z algorithm 7.1, rows normalised)."""
    X = as_array(X, "X", (None, 4), allow_object=False)
    x = as_array(x, "x", (None, 2), allow_object=False)
    M, N3 = _resection_system(X, x)
    _, _, Vt = thin_svd(M, compute_u=False)
    P = Vt[..., -1, :].reshape(X.shape[:-2] + (3, 4)) @ np.swapaxes(N3, -1, -2)
    return P / np.linalg.norm(P, axis=(-2, -1), keepdims=True)


def resection_inconsistency(X: Any, x: Any) -> NDArray[np.float64]:
    """How far a view's points are from any camera of the points X, relative: ``sigma_12 /
    sigma_11`` (...) of the resection's DLT system (Wedin's relative perturbation of its null
    vector, the camera; :func:`selfcal.images.epipolar_inconsistency` is the same for F)."""
    X = as_array(X, "X", (None, 4), allow_object=False)
    x = as_array(x, "x", (None, 2), allow_object=False)
    M, _ = _resection_system(X, x)
    _, sv, _ = thin_svd(M, compute_u=False)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(sv[..., -1] / sv[..., -2], dtype=np.float64)


def canonicalize(P: Any, *, normalize: bool = True) -> NDArray[np.float64]:
    """Cameras (..., n, 3, 4) in the projective frame where camera 1 is ``[I | 0]``.

    With ``P_1 = [M | m]`` (M invertible), ``G = [[M^-1, -M^-1 m], [0, 1]]`` gives
    ``P_1 G = [I | 0]``; every camera becomes ``P_k G`` (a change of projective frame, which
    leaves every image unchanged), the others scaled to unit Frobenius norm when ``normalize``
    (which changes the scales s'_k of eq. (3); ``normalize=False`` keeps them).
    """
    P = as_array(P, "P", (None, 3, 4), allow_object=False)
    M, m = P[..., 0, :, :3], P[..., 0, :, 3]
    det = np.linalg.det(M)
    if np.any(np.abs(det) <= CANONICAL_DET_TOL * np.linalg.norm(M, axis=(-2, -1)) ** 3):
        raise ValueError("P: expected camera 1 with an invertible left 3x3 block but it is singular")
    Minv = np.linalg.inv(M)
    G = np.zeros(P.shape[:-3] + (4, 4))
    G[..., :3, :3] = Minv
    G[..., :3, 3] = -(Minv @ m[..., None])[..., 0]
    G[..., 3, 3] = 1.0
    out = P @ G[..., None, :, :]
    if normalize:
        norms = np.linalg.norm(out, axis=(-2, -1), keepdims=True)
        norms[..., 0, :, :] = 1.0
        out = out / norms
    out[..., 0, :, :] = np.eye(3, 4)
    return out


def projective_reconstruction(
    F12: Any, x: Any, K_N: Any, *, refinements: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Projective cameras of all views, consistent across views.

    Canonical cameras from ``F12`` (H&Z result 9.14), linear triangulation from views 1 and 2,
    resection of views 3..n, then ``refinements`` rounds of (triangulate from all views,
    resect all views), then the frame where camera 1 is ``[I | 0]`` (:func:`canonicalize`).
    All in normalised image coordinates.

    Parameters
    ----------
    F12 : array_like (..., 3, 3)
        Fundamental matrix of the pair (1, 2) in pixels (``x_2^T F12 x_1 = 0``).
    x : array_like (..., n, N, 2)
        Pixels of N >= 6 points in all n >= 2 views.
    K_N : array_like (3, 3)
        The normalising intrinsics (:func:`normalizing_intrinsics`).
    refinements : int, optional
        Rounds of alternation, default :data:`RECONSTRUCTION_REFINEMENTS`.

    Returns
    -------
    P_N : ndarray (..., n, 3, 4)
        Cameras in normalised image coordinates, ``P_N[..., 0] = [I | 0]``, the others of unit
        Frobenius norm.
    P : ndarray (..., n, 3, 4)
        The same reconstruction in pixels, ``P = K_N P_N diag(K_N^-1, 1)``: camera 1 is
        ``[I | 0]`` again, the others of unit Frobenius norm.
    X : ndarray (..., N, 4)
        The points in the frame of ``P_N``.
    """
    x = as_array(x, "x", (None, None, 2), allow_object=False)
    K_N = as_array(K_N, "K_N", (3, 3), allow_object=False)
    rounds = RECONSTRUCTION_REFINEMENTS if refinements is None else int(refinements)
    Kinv = np.linalg.inv(K_N)
    xn = (homogeneous(x) @ Kinv.T)[..., :2]
    FN = K_N.T @ as_array(F12, "F12", (3, 3), allow_object=False) @ K_N
    P1, P2 = canonical_cameras_from_fundamental(FN)
    X = triangulate(np.stack([P1, P2], axis=-3), xn[..., :2, :, :])
    n = x.shape[-3]
    cams = [P1, P2] + [resect(X, xn[..., k, :, :]) for k in range(2, n)]
    P_N = np.stack(cams, axis=-3)
    for _ in range(rounds):
        X = triangulate(P_N, xn)
        P_N = np.stack([resect(X, xn[..., k, :, :]) for k in range(n)], axis=-3)
    P_N = canonicalize(P_N)
    X = triangulate(P_N, xn)
    T = np.eye(4)
    T[:3, :3] = Kinv
    P = K_N @ P_N @ T
    norms = np.linalg.norm(P, axis=(-2, -1), keepdims=True)
    norms[..., 0, :, :] = 1.0
    P = P / norms
    P[..., 0, :, :] = np.eye(3, 4)  # K_N [I | 0] diag(K_N^-1, 1), exactly
    return P_N, P, X


def fundamental_from_cameras(P_i: Any, P_j: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The fundamental matrix of two projective cameras and its epipole (H&Z result 9.1).

    Parameters
    ----------
    P_i, P_j : array_like (..., 3, 4)
        Cameras of views i and j (any projective frame).

    Returns
    -------
    F : ndarray (..., 3, 3)
        ``F = [e']_x P_j P_i^+`` of unit Frobenius norm (``x_j^T F x_i = 0``).
    e : ndarray (..., 3)
        ``e' = P_j c_i`` of unit norm, the image in view j of camera i's centre ``c_i`` (its
        null vector), the left null vector of F.
    """
    P_i = as_array(P_i, "P_i", (3, 4), allow_object=False)
    P_j = as_array(P_j, "P_j", (3, 4), allow_object=False)
    _, _, Vt = np.linalg.svd(P_i)
    e = (P_j @ Vt[..., 3, :, None])[..., 0]
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    F = cross_matrix(e) @ P_j @ np.linalg.pinv(P_i)
    return F / np.linalg.norm(F, axis=(-2, -1), keepdims=True), e
