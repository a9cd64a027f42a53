"""Two-view and projective geometry of the paper's simulation (section 3.3).

All functions broadcast over leading axes and use only arithmetic and ``matmul``, so they run
on float64 arrays and, unchanged, on object arrays of mpmath / SymPy / python-flint numbers
(the high-precision and exact tiers).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._validation import EPS, as_array, camera_matrix, first_index

__all__ = [
    "cross_matrix",
    "rotation_from_axis_angle",
    "inverse_intrinsics",
    "fundamental_from_motion",
    "epipole_from_motion",
    "kruppa_scale_from_intrinsics",
    "homography_from_plane",
    "projective_cameras_from_motion",
    "dual_quadric_from_homography",
    "check_rotations",
]

#: Largest entry of ``R^T R - I`` accepted for a rotation. Rodrigues' formula evaluates each
#: entry of R with about ten rounded operations on numbers of magnitude <= 1, so a computed
#: rotation is orthonormal to ~10 eps; 64 eps leaves margin and still rejects any matrix that
#: is not a rotation by more than rounding.
ORTHONORMALITY_TOL = 64 * EPS


def cross_matrix(v: Any) -> NDArray[Any]:
    """``[v]_x`` (..., 3, 3) with ``[v]_x w = v x w``, for v (..., 3)."""
    v = as_array(v, "v", (3,))
    zero = v[..., 0] * 0
    return np.stack(
        [
            np.stack([zero, -v[..., 2], v[..., 1]], axis=-1),
            np.stack([v[..., 2], zero, -v[..., 0]], axis=-1),
            np.stack([-v[..., 1], v[..., 0], zero], axis=-1),
        ],
        axis=-2,
    )


def _object_math(sample: Any) -> tuple[Any, Any, Any]:
    """``cos``, ``sin`` and ``sqrt`` in the arithmetic of ``sample``'s type: mpmath (at the
    current ``mp.prec``), python-flint ``arb`` (at ``flint.ctx.prec``) or SymPy (exact)."""
    import mpmath

    if isinstance(sample, mpmath.mpf):
        return mpmath.cos, mpmath.sin, mpmath.sqrt
    import flint

    if isinstance(sample, flint.arb):
        return (lambda x: x.cos()), (lambda x: x.sin()), (lambda x: x.sqrt())
    import sympy

    if isinstance(sample, sympy.Basic):
        return sympy.cos, sympy.sin, sympy.sqrt
    raise ValueError(
        "axis, angle: expected float64, or mpmath, python-flint arb or SymPy numbers but got"
        f" {type(sample).__name__} (rational types have no exact sqrt, cos or sin: build the"
        " rotation with selfcal.exact.rotation_from_cayley)"
    )


def rotation_from_axis_angle(axis: Any, angle: Any) -> NDArray[Any]:
    """Rodrigues' formula: rotations (..., 3, 3) about unit ``axis`` (..., 3) by ``angle`` (...).

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axes; normalised here, a zero axis is an error.
    angle : array_like, shape (...)
        Angles in radians, right-handed about the axis.

    Float64 in, float64 out. When either argument is an object array of mpmath, python-flint
    ``arb`` or SymPy numbers, the norm, cosine and sine are those numbers' own (at the current
    working precision) and float64 entries of the other argument are taken as exact.
    """
    axis = as_array(axis, "axis", (3,))
    angle = as_array(angle, "angle", ())
    if axis.dtype == object or angle.dtype == object:
        sample = (axis if axis.dtype == object else angle).flat[0]
        cos_, sin_, sqrt_ = _object_math(sample)
        zero = sample * 0  # a float64 entry plus this exact zero: the float, exactly
        axis, angle = axis.astype(object) + zero, angle.astype(object) + zero
        norm = np.frompyfunc(sqrt_, 1, 1)((axis * axis).sum(-1))
        cos, sin = np.frompyfunc(cos_, 1, 1), np.frompyfunc(sin_, 1, 1)
    else:
        norm = np.linalg.norm(axis, axis=-1)
        cos, sin = np.cos, np.sin
    if np.any(np.asarray(norm == 0, dtype=bool)):
        bad = axis[first_index(np.asarray(norm == 0, dtype=bool))]
        raise ValueError(f"axis: expected a nonzero rotation axis but got {bad}")
    u = axis / np.asarray(norm)[..., None]
    U = cross_matrix(u)
    c = np.asarray(cos(angle))[..., None, None]
    s = np.asarray(sin(angle))[..., None, None]
    outer = u[..., :, None] * u[..., None, :]
    return c * np.eye(3) + s * U + (1 - c) * outer


def check_rotations(R: NDArray[Any]) -> None:
    """Raise when a float64 ``R`` (..., 3, 3) is not a rotation to :data:`ORTHONORMALITY_TOL`."""
    if R.dtype == object:
        return
    defect = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-2, -1))
    det = np.linalg.det(R)
    bad = (defect > ORTHONORMALITY_TOL) | (det < 0)
    if np.any(bad):
        where = first_index(bad) if bad.ndim else ()
        raise ValueError(
            "R: expected rotation matrices (R^T R = I, det R = +1) but got max|R^T R - I| = "
            f"{float(defect[where]):.3g}, det R = {float(det[where]):.6g}"
            + (f" at index {where}" if where else "")
        )


def inverse_intrinsics(K: Any) -> NDArray[Any]:
    """``K^-1`` (..., 3, 3) of upper-triangular K with K33 = 1, in closed form."""
    K = camera_matrix(K)
    fx, skew, u = K[..., 0, 0], K[..., 0, 1], K[..., 0, 2]
    fy, v = K[..., 1, 1], K[..., 1, 2]
    zero, one = fx * 0, fx * 0 + 1
    return np.stack(
        [
            np.stack([one / fx, -skew / (fx * fy), (skew * v - u * fy) / (fx * fy)], axis=-1),
            np.stack([zero, one / fy, -v / fy], axis=-1),
            np.stack([zero, zero, one], axis=-1),
        ],
        axis=-2,
    )


def _translations(t: Any) -> NDArray[Any]:
    t = as_array(t, "t", (3,))
    zero = np.all(t == 0, axis=-1)
    if np.any(zero):
        where = first_index(zero) if zero.ndim else ()
        raise ValueError(
            "t: expected a nonzero translation but got t = (0, 0, 0)"
            + (f" at index {where}" if where else "")
            + ": a pure rotation has F = 0 and e' = 0, so every Kruppa row of that pair vanishes"
        )
    return t


def fundamental_from_motion(K: Any, R: Any, t: Any) -> NDArray[Any]:
    """``F = K^-T [t]_x R K^-1`` (section 3.3): maps image 1 to image k (``x_k^T F x_1 = 0``).

    Parameters
    ----------
    K : array_like, shape (..., 3, 3)
        Intrinsics, upper triangular, K33 != 0 (scaled to K33 = 1).
    R, t : array_like, shapes (..., 3, 3) and (..., 3)
        Motion of camera k relative to camera 1: camera k is ``K [R | t]`` when camera 1 is
        ``K [I | 0]``. A zero ``t`` is an error (F would vanish).
    """
    Kinv = inverse_intrinsics(K)
    R = as_array(R, "R", (3, 3))
    check_rotations(R)
    t = _translations(t)
    return np.swapaxes(Kinv, -1, -2) @ cross_matrix(t) @ R @ Kinv


def epipole_from_motion(K: Any, t: Any) -> NDArray[Any]:
    """``e' = K t`` (..., 3): the image in image k of camera 1's centre (section 3.3)."""
    K = camera_matrix(K)
    t = _translations(t)
    return (K @ t[..., None])[..., 0]


def kruppa_scale_from_intrinsics(K: Any) -> NDArray[Any]:
    """``s = 1 / det(K)^2`` (...): the scale of eq. (1) for F and e' as above (section 3.3)."""
    K = camera_matrix(K)
    det = K[..., 0, 0] * K[..., 1, 1] * K[..., 2, 2]
    return (det * 0 + 1) / (det * det)


def homography_from_plane(K: Any, a: Any, d: Any) -> NDArray[Any]:
    """``H = [[K^-1, 0], [a^T, d]]`` (..., 4, 4), projective to Euclidean (section 3.3).

    ``a`` (..., 3) is the plane at infinity in the projective frame and ``d`` (...) != 0.
    """
    Kinv = inverse_intrinsics(K)
    a = as_array(a, "a", (3,))
    d = as_array(d, "d", ())
    if np.any(d == 0):
        raise ValueError("d: expected d != 0 (H = [[K^-1, 0], [a^T, d]] is singular) but got 0")
    batch = np.broadcast_shapes(Kinv.shape[:-2], a.shape[:-1], d.shape)
    dtype = object if object in (Kinv.dtype, a.dtype, d.dtype) else np.float64
    H = np.zeros(batch + (4, 4), dtype=dtype)
    H[..., :3, :3] = Kinv
    H[..., 3, :3] = a
    H[..., 3, 3] = d
    if dtype is object:
        H[..., :3, 3] = Kinv[..., 0, 0] * 0
    return H


def projective_cameras_from_motion(K: Any, R: Any, t: Any, H: Any) -> NDArray[Any]:
    """``P = K [R | t] H`` (..., 3, 4): the projective cameras through H (section 3.3).

    With ``H`` from :func:`homography_from_plane`, camera 1 (``R = I, t = 0``) becomes
    ``[I | 0]`` and ``P Omega* P^T = K K^T`` exactly, so ``s' = 1``.
    """
    K = camera_matrix(K)
    R = as_array(R, "R", (3, 3))
    check_rotations(R)
    t = as_array(t, "t", (3,))
    H = as_array(H, "H", (4, 4))
    Rt = np.concatenate([R, np.broadcast_to(t[..., None], R.shape[:-1] + (1,))], axis=-1)
    return K @ Rt @ H


def _det3(M: NDArray[Any]) -> NDArray[Any]:
    return (
        M[..., 0, 0] * (M[..., 1, 1] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 1])
        - M[..., 0, 1] * (M[..., 1, 0] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 0])
        + M[..., 0, 2] * (M[..., 1, 0] * M[..., 2, 1] - M[..., 1, 1] * M[..., 2, 0])
    )


def _inverse4(M: NDArray[Any]) -> NDArray[Any]:
    """Inverse of (..., 4, 4): LAPACK for float64, the adjugate (exact arithmetic) for objects."""
    if M.dtype != object:
        det = np.linalg.det(M)
        if np.any(det == 0):
            raise ValueError("H: expected an invertible 4x4 homography but got det H = 0")
        return np.linalg.inv(M)
    cof = np.empty_like(M)
    keep = [[k for k in range(4) if k != i] for i in range(4)]
    for i in range(4):
        for j in range(4):
            minor = M[..., keep[i], :][..., :, keep[j]]
            cof[..., i, j] = _det3(minor) if (i + j) % 2 == 0 else -_det3(minor)
    # np.asarray: an unbatched object sum is a bare scalar, which cannot be indexed below
    det = np.asarray((M[..., 0, :] * cof[..., 0, :]).sum(axis=-1), dtype=object)
    if np.any(det == 0):
        raise ValueError("H: expected an invertible 4x4 homography but got det H = 0")
    return np.swapaxes(cof, -1, -2) / det[..., None, None]


def dual_quadric_from_homography(H: Any) -> NDArray[Any]:
    """``Omega* = H^-1 diag(1, 1, 1, 0) H^-T`` (..., 4, 4) for a homography H (..., 4, 4).

    ``H`` maps projective points to Euclidean ones (``X_E = H X_P``), so the canonical absolute
    dual quadric ``diag(1, 1, 1, 0)`` (rank 3, section 2.2) becomes ``H^-1 diag(1,1,1,0) H^-T``
    in the projective frame. With H from :func:`homography_from_plane` its upper-left 3x3 block
    (the image under camera 1 = [I | 0]) is ``K K^T``.
    """
    H = as_array(H, "H", (4, 4))
    A = _inverse4(H)[..., :, :3]
    return A @ np.swapaxes(A, -1, -2)


def homogeneous(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points (..., d) with a trailing coordinate 1 appended: (..., d + 1)."""
    return np.concatenate([x, np.ones(x.shape[:-1] + (1,))], axis=-1)
