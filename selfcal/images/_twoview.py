"""Fundamental matrices from point matches: OpenCV's eight-point and our normalised eight-point.

Convention of :mod:`selfcal`: for the pair (i, j), ``F`` maps image i to image j,
``x_j^T F x_i = 0``, and ``e'`` (the epipole in image j, the image of camera i's centre) is the
left null vector, ``e'^T F = 0``. OpenCV's ``findFundamentalMat(points_i, points_j)`` returns
the same F (``[p_j; 1]^T F [p_i; 1] = 0``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import homogeneous
from selfcal._svd import thin_svd
from selfcal._validation import as_array

__all__ = [
    "fundamental_from_points",
    "fundamental_from_points_opencv",
    "epipole_from_fundamental",
    "epipolar_inconsistency",
    "normalized_fundamental",
    "fundamental_distance",
]


def _matched_points(x_i: Any, x_j: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The two images' points as float arrays (..., N, 2) of one shape with N >= 8."""
    x_i = as_array(x_i, "x_i", (None, 2), allow_object=False)
    x_j = as_array(x_j, "x_j", (None, 2), allow_object=False)
    if x_i.shape != x_j.shape or x_i.shape[-2] < 8:
        raise ValueError(
            f"x_j: expected matching point arrays (..., N, 2) with N >= 8 but got {x_i.shape}"
            f" and {x_j.shape}"
        )
    return x_i, x_j


def _hartley_transform(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Similarity (..., 3, 3) moving the centroid of x (..., N, 2) to 0, mean distance sqrt 2."""
    c = x.mean(axis=-2)
    d = np.linalg.norm(x - c[..., None, :], axis=-1).mean(axis=-1)
    if np.any(d == 0):
        raise ValueError("points: expected distinct points but all points of a view coincide")
    k = np.sqrt(2.0) / d
    T = np.zeros(x.shape[:-2] + (3, 3))
    T[..., 0, 0] = k
    T[..., 1, 1] = k
    T[..., 0, 2] = -k * c[..., 0]
    T[..., 1, 2] = -k * c[..., 1]
    T[..., 2, 2] = 1.0
    return T



def normalized_fundamental(F: Any) -> NDArray[np.float64]:
    """F (..., 3, 3) scaled to unit Frobenius norm with its largest-magnitude entry positive."""
    F = as_array(F, "F", (3, 3), allow_object=False)
    flat = F.reshape(F.shape[:-2] + (9,))
    idx = np.argmax(np.abs(flat), axis=-1)
    sign = np.sign(np.take_along_axis(flat, idx[..., None], axis=-1))[..., None]
    norm = np.linalg.norm(flat, axis=-1)[..., None, None]
    return F * sign / norm


def fundamental_distance(F1: Any, F2: Any) -> NDArray[np.float64]:
    """``min_{+-} ||F1/||F1|| -+ F2/||F2||||_F`` (...): 0 when they agree up to scale."""
    a = np.asarray(F1, dtype=float)
    b = np.asarray(F2, dtype=float)
    a = a / np.linalg.norm(a, axis=(-2, -1), keepdims=True)
    b = b / np.linalg.norm(b, axis=(-2, -1), keepdims=True)
    return np.minimum(np.linalg.norm(a - b, axis=(-2, -1)), np.linalg.norm(a + b, axis=(-2, -1)))


def _eight_point(
    x_i: NDArray[np.float64], x_j: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """F (..., 3, 3) of the normalised eight-point algorithm and ``sigma_9 / sigma_8`` (...) of
    its Hartley-normalised design matrix."""
    Ti, Tj = _hartley_transform(x_i), _hartley_transform(x_j)
    pi = (Ti[..., None, :, :] @ homogeneous(x_i)[..., None])[..., 0]
    pj = (Tj[..., None, :, :] @ homogeneous(x_j)[..., None])[..., 0]
    # row of the linear system: kron(pj, pi) . vec(F) = 0 (F row-major)
    M = (pj[..., :, None] * pi[..., None, :]).reshape(pi.shape[:-1] + (9,))
    _, sv, Vt = thin_svd(M, compute_u=False)
    Fn = Vt[..., -1, :].reshape(pi.shape[:-2] + (3, 3))
    U, S, Wt = thin_svd(Fn)
    assert U is not None
    S[..., 2] = 0.0
    Fn = (U * S[..., None, :]) @ Wt
    F = np.swapaxes(Tj, -1, -2) @ Fn @ Ti
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = sv[..., -1] / sv[..., -2]
    return F / np.linalg.norm(F, axis=(-2, -1), keepdims=True), ratio


def fundamental_from_points(x_i: Any, x_j: Any) -> NDArray[np.float64]:
    """Normalised eight-point algorithm (Hartley 1997), batched.

    Parameters
    ----------
    x_i, x_j : array_like (..., N, 2), N >= 8
        Matching pixels in images i and j.

    Returns
    -------
    F : ndarray (..., 3, 3)
        Rank 2, unit Frobenius norm, ``x_j^T F x_i ~ 0``: the SVD null vector of the
        Hartley-normalised linear system, its smallest singular value set to 0, denormalised.
    """
    return _eight_point(*_matched_points(x_i, x_j))[0]


def epipolar_inconsistency(x_i: Any, x_j: Any) -> NDArray[np.float64]:
    """How far the matches are from any epipolar geometry, relative: ``sigma_9 / sigma_8`` (...)
    of the Hartley-normalised eight-point system.

    ``sigma_9`` is the residual of the best F and ``sigma_8`` the gap that separates it, so the
    ratio bounds the relative perturbation of F's null vector to first order (Wedin, BIT 1972):
    it is at the rounding level for exact matches and grows linearly with the pixel noise. The
    scale-free residual of the self-calibration equations is judged against it
    (:data:`selfcal.images._linear.RESIDUAL_NOISE_FACTOR`).

    Parameters
    ----------
    x_i, x_j : array_like (..., N, 2), N >= 8
    """
    return _eight_point(*_matched_points(x_i, x_j))[1]


def fundamental_from_points_opencv(x_i: Any, x_j: Any) -> NDArray[np.float64]:
    """OpenCV's ``cv2.findFundamentalMat(..., cv2.FM_8POINT)`` on each batch entry.

    Parameters and return as :func:`fundamental_from_points` (unit Frobenius norm).

    Raises
    ------
    ValueError
        When OpenCV returns no matrix (degenerate input), naming the batch index.
    """
    import cv2

    x_i, x_j = _matched_points(x_i, x_j)
    batch = x_i.shape[:-2]
    flat_i = x_i.reshape((-1,) + x_i.shape[-2:])
    flat_j = x_j.reshape((-1,) + x_j.shape[-2:])
    out = np.empty((flat_i.shape[0], 3, 3))
    for b in range(flat_i.shape[0]):
        F, _ = cv2.findFundamentalMat(flat_i[b], flat_j[b], cv2.FM_8POINT)
        if F is None or F.shape != (3, 3):
            where = np.unravel_index(b, batch) if batch else ()
            raise ValueError(
                f"points: OpenCV's eight-point returned no fundamental matrix at batch index"
                f" {tuple(int(i) for i in where)} (degenerate correspondences)"
            )
        out[b] = F / np.linalg.norm(F)
    return out.reshape(batch + (3, 3))


def epipole_from_fundamental(F: Any) -> NDArray[np.float64]:
    """Epipole ``e'`` (..., 3) in image j: the unit left null vector of F (``e'^T F = 0``).

    The sign makes the last coordinate non-negative (the epipole is a projective point; a
    fixed sign keeps the Kruppa scale ``s`` of eq. (1) from flipping sign between methods).
    """
    F = as_array(F, "F", (3, 3), allow_object=False)
    U, _, _ = np.linalg.svd(F)
    e = U[..., :, 2]
    return e * np.where(e[..., 2:3] < 0, -1.0, 1.0)
