"""A metric reconstruction from the images for given intrinsics: the start of the bundle
adjustment (:mod:`selfcal.images._bundle`).

``E = K^T F12 K`` from the eight-point F of images 1 and 2 (Hartley and Zisserman, "Multiple
View Geometry", 2nd ed., eq. 9.12), its four decompositions into (R, t) with the cheirality
test (result 9.19, sec. 9.6.2), linear triangulation (sec. 12.2), every further camera resected
by the linear DLT in calibrated coordinates ``K^-1 x`` (sec. 7.1) with its left block replaced
by the nearest rotation (SVD), and the points triangulated again from all views. Gauge: camera
1 = ``K [I | 0]``, ``|t_2| = 1``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import homogeneous
from selfcal._validation import EPS, as_array, positive_int
from selfcal.images._reconstruct import resect, triangulate
from selfcal.images._twoview import fundamental_from_points

__all__ = [
    "MetricReconstruction",
    "checked_views",
    "checked_intrinsics",
    "calibrated_points",
    "essential_from_fundamental",
    "motion_from_essential",
    "metric_reconstruction",
]


@dataclasses.dataclass(frozen=True)
class MetricReconstruction:
    """Cameras ``K [R_k | t_k]`` and points of a metric reconstruction (gauge: camera 1 =
    ``K [I | 0]``, ``|t_2| = 1``).

    Attributes
    ----------
    R : ndarray (n, 3, 3)
        Rotations (world -> camera k), ``R[0] = I``.
    t : ndarray (n, 3)
        Translations, ``t[0] = 0``, ``|t[1]| = 1``.
    X : ndarray (N, 3)
        Points in camera 1's frame.
    """

    R: NDArray[np.float64]
    t: NDArray[np.float64]
    X: NDArray[np.float64]



def calibrated_points(x: NDArray[np.float64], K: NDArray[np.float64]) -> NDArray[np.float64]:
    """``K^-1 x`` (..., 2) in inhomogeneous coordinates for pixels x (..., 2), K (3, 3)."""
    y = homogeneous(x) @ np.linalg.inv(K).T
    return y[..., :2] / y[..., 2:3]


def checked_views(x: Any) -> NDArray[np.float64]:
    """Pixels x as float64 (n, N, 2) with n >= 2 images and N >= 8 points, or a ValueError."""
    x = as_array(x, "x", (None, None, 2), allow_object=False)
    if x.ndim != 3:
        raise ValueError(f"x: expected shape (n_images, n_points, 2) but got shape {x.shape}")
    positive_int(x.shape[0], "x: number of images", 2)
    positive_int(x.shape[1], "x: number of points", 8)
    return x


def checked_intrinsics(K: Any) -> NDArray[np.float64]:
    """K (3, 3) scaled to K33 = 1, upper triangular with positive focal lengths, or a ValueError."""
    K = as_array(K, "K", (3, 3), allow_object=False)
    if K.ndim != 2 or K[2, 2] == 0 or K[2, 0] != 0 or K[2, 1] != 0 or K[1, 0] != 0:
        raise ValueError(f"K: expected upper triangular intrinsics (3, 3) with K33 != 0 but got {K.tolist()}")
    K = K / K[2, 2]
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise ValueError(f"K: expected positive focal lengths but got fx={K[0, 0]}, fy={K[1, 1]}")
    return K


def essential_from_fundamental(F: Any, K: Any) -> NDArray[np.float64]:
    """``E = K^T F K`` (3, 3) of unit Frobenius norm for constant intrinsics K (H&Z eq. 9.12).

    Parameters
    ----------
    F : array_like (3, 3)
        Fundamental matrix of the pair (1, 2), ``x_2^T F x_1 = 0`` in pixels.
    K : array_like (3, 3)
        Intrinsics.
    """
    F = as_array(F, "F", (3, 3), allow_object=False)
    K = checked_intrinsics(K)
    E = K.T @ F @ K
    return E / np.linalg.norm(E)


def motion_from_essential(
    E: Any, y1: Any, y2: Any
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The motion ``(R, t)`` of camera 2 (camera 1 = ``[I | 0]``) with the points in front of both.

    The four decompositions ``R = U W V^T`` or ``U W^T V^T``, ``t = +-u_3`` of E (H&Z result
    9.19); the one that puts the most triangulated points in front of both cameras (the
    cheirality test, sec. 9.6.2).

    Parameters
    ----------
    E : array_like (3, 3)
        Essential matrix, ``y_2^T E y_1 = 0``.
    y1, y2 : array_like (N, 2)
        Calibrated image points ``K^-1 x`` of images 1 and 2.

    Returns
    -------
    R : ndarray (3, 3)
    t : ndarray (3,), unit norm
    X : ndarray (N, 4)
        The points triangulated with ``[I | 0]``, ``[R | t]`` (homogeneous, unit norm).

    Raises
    ------
    ValueError
        When no decomposition puts more than half of the points in front of both cameras
        (the points do not come from one rigid scene seen by cameras with this K).
    """
    E = as_array(E, "E", (3, 3), allow_object=False)
    y = np.stack([as_array(y1, "y1", (None, 2)), as_array(y2, "y2", (None, 2))])
    U, _, Vt = np.linalg.svd(E)
    if np.linalg.det(U) < 0:
        U = -U
    if np.linalg.det(Vt) < 0:
        Vt = -Vt
    W = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    best: tuple[int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None = None
    P1 = np.eye(3, 4)
    for R in (U @ W @ Vt, U @ W.T @ Vt):
        for t in (U[:, 2], -U[:, 2]):
            P2 = np.concatenate([R, t[:, None]], axis=1)
            X = triangulate(np.stack([P1, P2]), y)
            w = X[:, 3]
            in_front = int(np.sum((X[:, 2] * w > 0) & ((X @ P2.T)[:, 2] * w > 0)))
            if best is None or in_front > best[0]:
                best = (in_front, R, t, X)
    assert best is not None
    in_front, R, t, X = best
    if 2 * in_front <= X.shape[0]:
        raise ValueError(
            f"E: expected a motion with the points in front of both cameras but the best of the"
            f" four decompositions has {in_front} of {X.shape[0]} in front"
        )
    return R, t, X


def _dehomogenized(X: NDArray[np.float64]) -> NDArray[np.float64]:
    w = X[..., 3:4]
    if np.any(np.abs(w) <= EPS * np.linalg.norm(X, axis=-1, keepdims=True)):
        raise ValueError("X: expected finite points but a triangulated point is at infinity")
    return X[..., :3] / w


def metric_reconstruction(x: Any, K: Any) -> MetricReconstruction:
    """A metric reconstruction from the images for given intrinsics K (the bundle's start).

    ``E = K^T F12 K`` with F12 the normalised eight-point F of images 1 and 2
    (:func:`selfcal.images._twoview.fundamental_from_points`), its motion by the cheirality test
    (:func:`motion_from_essential`), the points triangulated from images 1 and 2; every further
    camera resected linearly in calibrated coordinates (:func:`selfcal.images._reconstruct.resect`),
    its sign set so that its left block has a positive determinant, the block replaced by the
    nearest rotation (SVD) and the translation divided by the block's mean singular value; then
    the points triangulated again from all views.

    Parameters
    ----------
    x : array_like (n, N, 2)
        Pixels of N >= 8 points in n >= 2 images.
    K : array_like (3, 3)
        Intrinsics estimate, K33 != 0.

    Returns
    -------
    MetricReconstruction
        Gauge: camera 1 = ``[I | 0]``, ``|t_2| = 1``.
    """
    x = checked_views(x)
    K = checked_intrinsics(K)
    y = calibrated_points(x, K)
    E = essential_from_fundamental(fundamental_from_points(x[0], x[1]), K)
    R2, t2, Xh = motion_from_essential(E, y[0], y[1])
    rotations, translations = [np.eye(3), R2], [np.zeros(3), t2]
    for k in range(2, x.shape[0]):
        P = resect(Xh, y[k])
        if np.linalg.det(P[:, :3]) < 0:
            P = -P
        U, S, Vt = np.linalg.svd(P[:, :3])
        rotations.append(U @ Vt)
        translations.append(P[:, 3] / S.mean())
    R, t = np.stack(rotations), np.stack(translations)
    cameras = np.concatenate([R, t[..., None]], axis=-1)
    X = _dehomogenized(triangulate(cameras, y))
    return MetricReconstruction(R=R, t=t, X=X)
