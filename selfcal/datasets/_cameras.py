"""Known cameras and how well tracks agree with them: the factors K [R | t] of a camera, the
fundamental matrix of two cameras, the Sampson (first-order geometric) epipolar error and the
reprojection error of tracks (Hartley and Zisserman, sec. 6.2.4, 9.2.2, 11.4.3 and 12.2).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from selfcal._geometry import cross_matrix, homogeneous
from selfcal._validation import EPS

__all__ = [
    "fundamental_from_cameras",
    "krt_from_cameras",
    "reprojection_errors",
    "sampson_errors",
    "triangulate_tracks",
]

#: Smallest ratio of the smallest to the largest singular value of a camera's left 3x3 block
#: accepted as a finite camera: below a few thousand eps its factors K and R are rounding noise.
CAMERA_RCOND = 1e3 * EPS
#: Smallest relative size |P_j C_i| / (|P_j| |C_i|) of the epipole for two cameras to have an
#: epipolar geometry: where camera i's centre is camera j's to rounding (a few eps), F is
#: rounding noise.
EPIPOLE_RTOL = 1e3 * EPS


def _cameras(P: Any) -> NDArray[np.float64]:
    arr = np.asarray(P, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[1:] != (3, 4):
        raise ValueError(f"P: expected shape (n_images, 3, 4) but got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("P: expected finite cameras but some entries are NaN or infinite")
    return arr


def _tracks(x: Any, n_images: int) -> NDArray[np.float64]:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[0] != n_images or arr.shape[2] != 2:
        raise ValueError(
            f"x: expected shape ({n_images}, n_points, 2) (one row per camera) but got shape "
            f"{arr.shape}"
        )
    if np.any(np.isnan(arr[..., 0]) != np.isnan(arr[..., 1])) or np.any(np.isinf(arr)):
        raise ValueError("x: expected finite positions, both coordinates NaN where unseen")
    return arr


def krt_from_cameras(P: Any) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Factor finite cameras ``P_k = lambda_k K_k [R_k | t_k]`` (RQ of the left 3x3 block).

    Parameters
    ----------
    P : array_like (n_images, 3, 4)
        Finite cameras, any scale and sign.

    Returns
    -------
    K : ndarray (n_images, 3, 3)
        Upper triangular with a positive diagonal and ``K[2, 2] = 1``: ``(fx, skew, u0; 0, fy,
        v0; 0, 0, 1)`` in the units of the image coordinates of P.
    R : ndarray (n_images, 3, 3)
        Rotations (det +1).
    t : ndarray (n_images, 3)
        Translations: ``P_k`` is proportional to ``K_k [R_k | t_k]`` (lambda of either sign).
    """
    cameras = _cameras(P)
    K = np.empty((len(cameras), 3, 3))
    R = np.empty((len(cameras), 3, 3))
    t = np.empty((len(cameras), 3))
    for k, camera in enumerate(cameras):
        s = np.linalg.svd(camera[:, :3], compute_uv=False)
        if not s[-1] > CAMERA_RCOND * s[0]:
            raise ValueError(
                f"P[{k}]: expected a finite camera (a regular left 3x3 block) but its singular "
                f"values are {s}"
            )
        if np.linalg.det(camera[:, :3]) < 0:
            camera = -camera
        upper, rotation = scipy.linalg.rq(camera[:, :3])
        signs = np.sign(np.diag(upper))
        upper = upper * signs[None, :]
        rotation = signs[:, None] * rotation
        K[k] = upper / upper[2, 2]
        R[k] = rotation
        t[k] = np.linalg.solve(upper, camera[:, 3])
    return K, R, t


def fundamental_from_cameras(P_i: Any, P_j: Any) -> NDArray[np.float64]:
    """The fundamental matrix of two finite cameras, ``x_j^T F x_i = 0`` (H&Z, eq. (9.1)).

    ``F = [e_j]_x P_j P_i^+`` with ``e_j = P_j C_i`` the image of camera i's centre in view j.
    Two cameras with one centre have no epipolar geometry: a ``ValueError``.

    Parameters
    ----------
    P_i, P_j : array_like (3, 4)
        The cameras of views i and j.

    Returns
    -------
    F : ndarray (3, 3)
        Scaled to unit Frobenius norm.
    """
    pair = [np.asarray(P_i, dtype=np.float64), np.asarray(P_j, dtype=np.float64)]
    if any(P.shape != (3, 4) for P in pair):
        raise ValueError(
            f"P_i, P_j: expected two cameras (3, 4) but got shapes {pair[0].shape}, {pair[1].shape}"
        )
    cameras = _cameras(np.stack(pair))
    centre = np.linalg.svd(cameras[0])[2][-1]
    epipole = cameras[1] @ centre
    if _shares_centre(cameras[0], cameras[1]):
        raise ValueError(
            "P_i, P_j: expected cameras with distinct centres but camera i's centre is camera "
            f"j's (|P_j C_i| / |P_j| = {np.linalg.norm(epipole) / np.linalg.norm(cameras[1], 2):.3g})"
        )
    F = cross_matrix(epipole) @ cameras[1] @ np.linalg.pinv(cameras[0])
    return F / np.linalg.norm(F)


def _shares_centre(P_i: NDArray[np.float64], P_j: NDArray[np.float64]) -> bool:
    centre = np.linalg.svd(P_i)[2][-1]
    return not np.linalg.norm(P_j @ centre) > EPIPOLE_RTOL * np.linalg.norm(P_j, 2)


def sampson_errors(x: Any, P: Any, *, skip_shared_centres: bool = False) -> NDArray[np.float64]:
    """Sampson epipolar errors (px) of tracks under known cameras (H&Z, eq. (11.9)).

    For every pair of views i < j and every track seen in both, the first-order geometric
    distance of the match from ``F_ij = fundamental_from_cameras(P[i], P[j])``:
    ``|x_j^T F x_i| / sqrt((F x_i)_1^2 + (F x_i)_2^2 + (F^T x_j)_1^2 + (F^T x_j)_2^2)``.

    Parameters
    ----------
    x : array_like (n_images, n_points, 2)
        Tracks (px), NaN where unseen.
    P : array_like (n_images, 3, 4)
        Cameras in the same pixel frame.
    skip_shared_centres : bool
        Leave out the pairs of views whose cameras have one centre (no epipolar geometry;
        e.g. the Middlebury temple's views 1 and 11, one pose taken twice); by default such a
        pair seen by a common track is a ``ValueError`` naming it.

    Returns
    -------
    ndarray (m,)
        One error per (pair, track) seen in both views, pairs in the order (0, 1), (0, 2), ...,
        tracks in index order within a pair.

    Raises
    ------
    ValueError
        Where two views that see a common track have one camera centre (unless skipped).
    """
    cameras = _cameras(P)
    tracks = _tracks(x, len(cameras))
    seen = ~np.isnan(tracks[..., 0])
    errors = []
    for i in range(len(cameras)):
        for j in range(i + 1, len(cameras)):
            both = seen[i] & seen[j]
            if not np.any(both):
                continue
            if _shares_centre(cameras[i], cameras[j]):
                if skip_shared_centres:
                    continue
                raise ValueError(
                    f"P: views {i} and {j} see common tracks but their cameras have one centre "
                    "(no epipolar geometry); pass skip_shared_centres=True to leave such pairs out"
                )
            F = fundamental_from_cameras(cameras[i], cameras[j])
            xi = homogeneous(tracks[i, both])
            xj = homogeneous(tracks[j, both])
            Fxi = xi @ F.T
            Ftxj = xj @ F
            residual = np.sum(xj * Fxi, axis=1)
            norm = np.sqrt(Fxi[:, 0] ** 2 + Fxi[:, 1] ** 2 + Ftxj[:, 0] ** 2 + Ftxj[:, 1] ** 2)
            errors.append(np.abs(residual) / norm)
    return np.concatenate(errors) if errors else np.zeros(0)


def triangulate_tracks(x: Any, P: Any) -> NDArray[np.float64]:
    """Scene points of tracks by the linear (DLT) triangulation from all their views (H&Z,
    sec. 12.2), each view's two equations scaled to unit norm.

    Parameters
    ----------
    x : array_like (n_images, n_points, 2)
        Tracks (px), NaN where unseen.
    P : array_like (n_images, 3, 4)
        Cameras.

    Returns
    -------
    ndarray (n_points, 4)
        Homogeneous scene points (unit norm); NaN for a track seen in fewer than two views.
    """
    cameras = _cameras(P)
    tracks = _tracks(x, len(cameras))
    n_points = tracks.shape[1]
    rows = np.zeros((n_points, 2 * len(cameras), 4))
    # u P_3 - P_1 and v P_3 - P_2 for each view; zero rows where unseen
    seen = ~np.isnan(tracks[..., 0])
    filled = np.where(seen[..., None], tracks, 0.0)
    for k, camera in enumerate(cameras):
        for c in range(2):
            row = filled[k, :, c, None] * camera[2] - camera[c]
            norm = np.linalg.norm(row, axis=1, keepdims=True)
            rows[:, 2 * k + c] = np.where(seen[k, :, None], row / np.where(norm > 0, norm, 1), 0)
    X = np.linalg.svd(rows)[2][:, -1]
    X[np.count_nonzero(seen, axis=0) < 2] = np.nan
    return X


def reprojection_errors(x: Any, P: Any, X: Any = None) -> NDArray[np.float64]:
    """Reprojection errors (px): the distance of each observation from its point's image.

    Parameters
    ----------
    x : array_like (n_images, n_points, 2)
        Tracks (px), NaN where unseen.
    P : array_like (n_images, 3, 4)
        Cameras.
    X : array_like (n_points, 3) or (n_points, 4), optional
        Scene points (Euclidean or homogeneous); by default :func:`triangulate_tracks`.

    Returns
    -------
    ndarray (n_images, n_points)
        NaN where the track is unseen (or, triangulated, seen in fewer than two views).
    """
    cameras = _cameras(P)
    tracks = _tracks(x, len(cameras))
    if X is None:
        points = triangulate_tracks(tracks, cameras)
    else:
        points = np.asarray(X, dtype=np.float64)
        if points.ndim != 2 or points.shape[0] != tracks.shape[1] or points.shape[1] not in (3, 4):
            raise ValueError(
                f"X: expected shape ({tracks.shape[1]}, 3) or ({tracks.shape[1]}, 4) but got "
                f"shape {points.shape}"
            )
        if points.shape[1] == 3:
            points = homogeneous(points)
    projected = np.einsum("kij,nj->kni", cameras, points)
    image = projected[..., :2] / projected[..., 2:]
    return np.linalg.norm(image - tracks, axis=-1)
