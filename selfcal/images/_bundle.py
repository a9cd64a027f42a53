"""Maximum-likelihood self-calibration: the metric bundle adjustment and its covariance.

The linear self-calibration steps (Kruppa, eq. (1), (2); dual quadric, eq. (3), (4)) are
overdetermined algebraic least-squares problems: their estimates, and the first-order
covariance propagated through them (:mod:`selfcal.images._covariance`), depend on the projective
frame and the image normalisation they are solved in. The maximum-likelihood estimate under
independent isotropic Gaussian pixel noise does not: it minimises the reprojection error in
pixels over the intrinsics ``(fx, fy, skew, u0, v0)`` (constant over the images), every
camera's rotation and translation and every point (a metric bundle adjustment, Hartley and
Zisserman, "Multiple View Geometry", 2nd ed., sec. 18.1, with the Levenberg-Marquardt
iteration of appendix A6.2), and its first-order covariance ``sigma^2 (J^T J)^+`` depends on
the pixel data alone (sec. 5.2; it attains the Cramer-Rao bound to first order).

Gauge. The images fix the reconstruction up to a similarity (7 dof: rotation, translation,
scale), so ``J^T J`` has a 7-dimensional null space. The iteration works in the gauge camera
1 = ``[I | 0]``, ``|t_2| = 1`` (``t_2`` moves on the unit sphere). The intrinsics are
*estimable* (invariant under the gauge group, sec. 5.2.3 on over-parametrisation): their
block of the covariance is the same for every gauge fixing and equals that of the
pseudo-inverse of the full ``J^T J`` (:func:`ml_covariance`, ``gauge="pseudo-inverse"``).

The start is a metric reconstruction for the linear step's K (:mod:`selfcal.images._metric`: the
essential matrix of images 1 and 2, triangulation, calibrated resection of the other cameras).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import cross_matrix, rotation_from_axis_angle
from selfcal._validation import EPS, as_array, positive_int
from selfcal.images._metric import (
    MetricReconstruction,
    checked_intrinsics,
    checked_views,
    metric_reconstruction,
)

__all__ = [
    "BundleAdjustment",
    "reprojection_residuals",
    "reprojection_jacobian",
    "similarity_null_space",
    "bundle_adjust",
    "ml_covariance",
    "ml_jacobian",
    "MAX_ITERATIONS",
]

#: Cap on Levenberg-Marquardt iterations (accepted and rejected steps). Measured at 0.5 px
#: noise from the linear Kruppa start: median 14 iterations (OTHER_RIG of
#: :mod:`selfcal.beyond._scene`) and 28 (PAPER_RIG), one start 23 % off in f took 112; starts
#: off by more than ~60 % in f end in other minima, which a cap of 1000 does not change. A run
#: that has not stopped by the cap is reported as not converged.
MAX_ITERATIONS = 200

#: Stop rule: the undamped Gauss-Newton step, each parameter's change measured in pixels (the
#: step times the Jacobian's column norm), is below ``STEP_FLOOR_FACTOR * eps * kappa * max |x|``,
#: and it is taken as the last step. ``eps * max |x|`` is the rounding of a projected pixel; the
#: conditioning ``kappa`` of the column-scaled Jacobian carries it into the parameters (the
#: rounding floor of the steps measured at the minimum: ~0.1 eps kappa max |x|); the factor
#: leaves room for the ~sqrt(2 n N) rounded terms of each normal equation. Gauss-Newton
#: contracts the remaining error by the residuals' relative curvature (measured 1e-3 .. 4e-2 per
#: step at 0.5 px), so after that step the estimate is within ~10 eps kappa max |x| of the
#: minimum.
STEP_FLOOR_FACTOR = 256

#: The conditioning needed by the stop rule (one SVD) is computed only once a step is below
#: ``sqrt(eps) * max |x|``: far above any floor the rule cannot fire.
PRECHECK_RTOL = float(np.sqrt(EPS))

#: Levenberg-Marquardt damping (Marquardt's scaling: ``lambda`` times the diagonal of
#: ``J^T J``, H&Z A6.2) at the start; it then follows Nielsen's gain-ratio rule.
DAMPING_START = 1e-3
#: Floor of the damping: below ~eps relative to the unit diagonal it no longer changes the step.
DAMPING_MIN = EPS
#: Damping above this (relative to the unit diagonal) means no descent direction was found:
#: the step is ~1e-12 of the gradient step, below any rounding floor.
DAMPING_MAX = 1e12

#: A step is accepted when it lowers the cost ``||r||^2``, or raises it by no more than the
#: cost's own rounding: every residual is a difference of pixels of magnitude <= max |x|, so
#: it carries ~eps max |x| of rounding and the cost ``2 ||r|| sqrt(2 n N) eps max |x|``; the
#: factor 4 covers the few operations of a projection. Near the minimum the cost cannot
#: resolve steps above the rounding floor of the parameters (its change is quadratic in the
#: step), so this rounding, not eps times the cost, decides there.
COST_ROUNDING_FACTOR = 4

#: The column-scaled, gauge-fixed Jacobian is singular when its smallest singular value is below
#: ``sqrt(eps)`` of its largest: the normal equations then have a condition number above
#: 1/eps and no digit of the step or of the covariance is determined (a critical motion, two
#: images, coplanar points).
SINGULAR_RTOL = float(np.sqrt(EPS))

#: The full (gauge-free) Jacobian has exactly 7 singular values at the rounding floor (the
#: similarity): they must lie below ``NULL_RTOL`` of the largest and the 8th above it, or the
#: null space is not the gauge's alone. ``NULL_RTOL = sqrt(eps)``: the gauge directions are
#: annihilated to rounding (measured ~1e-16 of the largest), the estimable ones lie above it
#: unless the normal equations lose every digit (measured: the 8th ~2e-6 of the largest for
#: the unscaled Jacobian of both rigs).
NULL_RTOL = float(np.sqrt(EPS))

#: The similarity group of 3-space: 3 rotations, 3 translations, 1 scale.
GAUGE_DIMENSION = 7

PARAMS = 5


@dataclasses.dataclass(frozen=True)
class BundleAdjustment:
    """Result of :func:`bundle_adjust`.

    Attributes
    ----------
    K : ndarray (3, 3)
        The maximum-likelihood intrinsics, K33 = 1 (NaN when not ``valid``).
    params : ndarray (5,)
        ``(fx, fy, skew, u0, v0)`` in pixels (NaN when not ``valid``).
    reconstruction : MetricReconstruction
        Cameras and points at the last iterate.
    rms : float
        Reprojection RMS over the 2 n N coordinates (px).
    iterations : int
        Levenberg-Marquardt iterations taken (accepted and rejected steps).
    converged : bool
        The stop rule (:data:`STEP_FLOOR_FACTOR`) was met within the iteration cap.
    valid : bool
        Converged, the gauge-fixed Jacobian is not singular (:data:`SINGULAR_RTOL`), every
        point is in front of every camera and ``fx, fy > 0``.
    reason : str
        Why not ``valid`` ("" when valid).
    kappa : float
        Condition number of the column-scaled, gauge-fixed Jacobian at the last iterate.
    """

    K: NDArray[np.float64]
    params: NDArray[np.float64]
    reconstruction: MetricReconstruction
    rms: float
    iterations: int
    converged: bool
    valid: bool
    reason: str
    kappa: float


def _intrinsics(params: NDArray[np.float64]) -> NDArray[np.float64]:
    fx, fy, skew, u0, v0 = params
    return np.array([[fx, skew, u0], [0.0, fy, v0], [0.0, 0.0, 1.0]])


def _params(K: NDArray[np.float64]) -> NDArray[np.float64]:
    K = K / K[2, 2]
    return np.array([K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]])


def _projection(
    params: NDArray[np.float64], R: NDArray[np.float64], t: NDArray[np.float64], X: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Pixels (n, N, 2), camera coordinates (n, N, 3) and normalised points (n, N, 2)."""
    Xc = np.einsum("kab,jb->kja", R, X) + t[:, None, :]
    m = Xc[..., :2] / Xc[..., 2:3]
    fx, fy, skew, u0, v0 = params
    u = fx * m[..., 0] + skew * m[..., 1] + u0
    v = fy * m[..., 1] + v0
    return np.stack([u, v], axis=-1), Xc, m


def reprojection_residuals(
    params: Any, reconstruction: MetricReconstruction, x: Any
) -> NDArray[np.float64]:
    """Projected minus observed pixels (2 n N,), in the order of ``x.reshape(-1)``.

    Parameters
    ----------
    params : array_like (5,)
        ``(fx, fy, skew, u0, v0)``; camera k projects as ``K [R_k | t_k]``.
    reconstruction : MetricReconstruction
    x : array_like (n, N, 2)
        Observed pixels.
    """
    theta = as_array(params, "params", (PARAMS,), allow_object=False)
    x = checked_views(x)
    pix, _, _ = _projection(theta, reconstruction.R, reconstruction.t, reconstruction.X)
    return (pix - x).reshape(-1)


def _tangent_basis(t2: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal basis (3, 2) of the plane orthogonal to the unit vector ``t2``."""
    _, _, Vt = np.linalg.svd(t2[None, :])
    return Vt[1:].T


def reprojection_jacobian(
    params: Any, reconstruction: MetricReconstruction, *, gauge: str = "fixed"
) -> NDArray[np.float64]:
    """Analytic Jacobian of :func:`reprojection_residuals` (2 n N, P).

    Columns: ``(fx, fy, skew, u0, v0)``; per camera a rotation increment ``omega`` (angle-axis,
    ``R <- exp([omega]_x) R``) and a translation increment; per point its 3 coordinates.
    ``gauge="free"``: every camera, P = 5 + 6 n + 3 N (a 7-dimensional null space, the
    similarity). ``gauge="fixed"``: camera 1 is held at ``[I | 0]`` and ``t_2`` moves on the
    unit sphere (two columns ``J_t2 B`` with B an orthonormal basis orthogonal to ``t_2``),
    P = 5 + 6 n + 3 N - 7.
    """
    if gauge not in ("fixed", "free"):
        raise ValueError(f"gauge: expected 'fixed' or 'free' but got {gauge!r}")
    theta = as_array(params, "params", (PARAMS,), allow_object=False)
    R, t, X = reconstruction.R, reconstruction.t, reconstruction.X
    n, N = R.shape[0], X.shape[0]
    _, Xc, m = _projection(theta, R, t, X)
    fx, fy, skew = theta[0], theta[1], theta[2]
    A = np.array([[fx, skew], [0.0, fy]])
    inv_z = 1.0 / Xc[..., 2]
    dm = np.zeros((n, N, 2, 3))
    dm[..., 0, 0] = inv_z
    dm[..., 1, 1] = inv_z
    dm[..., 0, 2] = -m[..., 0] * inv_z
    dm[..., 1, 2] = -m[..., 1] * inv_z
    G = np.einsum("ab,kjbc->kjac", A, dm)  # d pixel / d camera coordinates (n, N, 2, 3)
    J = np.zeros((n, N, 2, PARAMS + 6 * n + 3 * N))
    J[..., 0, 0] = m[..., 0]
    J[..., 0, 2] = m[..., 1]
    J[..., 0, 3] = 1.0
    J[..., 1, 1] = m[..., 1]
    J[..., 1, 4] = 1.0
    rotated = Xc - t[:, None, :]  # R_k X_j
    d_omega = -np.einsum("kjac,kjcd->kjad", G, cross_matrix(rotated))
    d_point = np.einsum("kjac,kcd->kjad", G, R)
    for k in range(n):
        col = PARAMS + 6 * k
        J[k, :, :, col : col + 3] = d_omega[k]
        J[k, :, :, col + 3 : col + 6] = G[k]
    cols = PARAMS + 6 * n + 3 * np.arange(N)
    for c in range(3):
        J[:, np.arange(N), :, cols + c] = np.moveaxis(d_point[..., c], 1, 0)
    J = J.reshape(2 * n * N, -1)
    if gauge == "free":
        return J
    t2 = PARAMS + 6 + 3
    keep_K = J[:, :PARAMS]
    cam2_rotation = J[:, PARAMS + 6 : PARAMS + 9]
    cam2_translation = J[:, t2 : t2 + 3] @ _tangent_basis(t[1])
    rest = J[:, PARAMS + 12 :]
    return np.concatenate([keep_K, cam2_rotation, cam2_translation, rest], axis=1)


def similarity_null_space(reconstruction: MetricReconstruction) -> NDArray[np.float64]:
    """The 7 gauge directions (5 + 6 n + 3 N, 7) of the ``gauge="free"`` parameters.

    The similarity ``X -> (1 + s) exp([a]_x) X + b`` with the cameras moved to leave every image
    unchanged: ``omega_k = -R_k a``, ``dt_k = s t_k - R_k b``, ``dX_j = s X_j + a x X_j + b``;
    K unchanged. Columns: ``a`` (3), ``b`` (3), ``s`` (1).
    """
    R, t, X = reconstruction.R, reconstruction.t, reconstruction.X
    n, N = R.shape[0], X.shape[0]
    out = np.zeros((PARAMS + 6 * n + 3 * N, GAUGE_DIMENSION))
    for k in range(n):
        col = PARAMS + 6 * k
        out[col : col + 3, 0:3] = -R[k]
        out[col + 3 : col + 6, 3:6] = -R[k]
        out[col + 3 : col + 6, 6] = t[k]
    rows = PARAMS + 6 * n + np.arange(3 * N).reshape(N, 3)
    for j in range(N):
        out[rows[j], 0:3] = -cross_matrix(X[j])
        out[rows[j], 3:6] = np.eye(3)
        out[rows[j], 6] = X[j]
    return out


def _rotation_from_vector(omega: NDArray[np.float64]) -> NDArray[np.float64]:
    angle = float(np.linalg.norm(omega))
    if angle == 0.0:
        return np.eye(3)
    return np.asarray(rotation_from_axis_angle(omega, angle), dtype=np.float64)


def _updated(
    theta: NDArray[np.float64], rec: MetricReconstruction, step: NDArray[np.float64]
) -> tuple[NDArray[np.float64], MetricReconstruction]:
    """Apply a gauge-fixed step (the columns of ``reprojection_jacobian(gauge="fixed")``)."""
    n, N = rec.R.shape[0], rec.X.shape[0]
    R, t = rec.R.copy(), rec.t.copy()
    R[1] = _rotation_from_vector(step[PARAMS : PARAMS + 3]) @ R[1]
    t2 = t[1] + _tangent_basis(t[1]) @ step[PARAMS + 3 : PARAMS + 5]
    t[1] = t2 / np.linalg.norm(t2)
    base = PARAMS + 5
    for k in range(2, n):
        col = base + 6 * (k - 2)
        R[k] = _rotation_from_vector(step[col : col + 3]) @ R[k]
        t[k] = t[k] + step[col + 3 : col + 6]
    X = rec.X + step[base + 6 * (n - 2) :].reshape(N, 3)
    return theta + step[:PARAMS], MetricReconstruction(R=R, t=t, X=X)


def _scaled_svd(
    J: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Column norms d and the SVD ``J / d = U S V^T``."""
    d = np.linalg.norm(J, axis=0)
    d = np.where(d > 0, d, 1.0)
    U, S, Vt = np.linalg.svd(J / d, full_matrices=False)
    return d, U, S, Vt


#: A given start must be in the gauge: ``R_1 = I``, ``t_1 = 0``, ``|t_2| = 1`` to this many eps.
START_GAUGE_TOL = 64 * EPS


def _validated_start(start: MetricReconstruction, x: NDArray[np.float64]) -> MetricReconstruction:
    n, N = x.shape[:2]
    R = as_array(start.R, "start.R", (n, 3, 3), allow_object=False)
    t = as_array(start.t, "start.t", (n, 3), allow_object=False)
    X = as_array(start.X, "start.X", (N, 3), allow_object=False)
    if R.ndim != 3 or t.ndim != 2 or X.ndim != 2:
        raise ValueError(
            f"start: expected R ({n}, 3, 3), t ({n}, 3), X ({N}, 3) but got {R.shape}, {t.shape},"
            f" {X.shape}"
        )
    gauge_error = max(
        float(np.max(np.abs(R[0] - np.eye(3)))),
        float(np.max(np.abs(t[0]))),
        abs(float(np.linalg.norm(t[1])) - 1.0),
    )
    if gauge_error > START_GAUGE_TOL:
        raise ValueError(
            "start: expected camera 1 = [I | 0] and |t_2| = 1 (the gauge of the bundle) but they"
            f" are off by {gauge_error:.3g}"
        )
    return MetricReconstruction(R=R, t=t, X=X)


def bundle_adjust(
    x: Any,
    K: Any,
    *,
    start: MetricReconstruction | None = None,
    max_iterations: int = MAX_ITERATIONS,
) -> BundleAdjustment:
    """The maximum-likelihood intrinsics: a metric bundle adjustment (H&Z sec. 18.1, A6.2).

    Minimises the sum of squared reprojection errors in pixels over ``(fx, fy, skew, u0, v0)``,
    the rotations and translations of cameras 2..n and the points (camera 1 = ``K [I | 0]``,
    ``|t_2| = 1``) by Levenberg-Marquardt with Marquardt's scaling and the analytic Jacobian
    (:func:`reprojection_jacobian`), the normal equations solved densely.

    Parameters
    ----------
    x : array_like (n, N, 2)
        Observed pixels of N >= 8 points in n >= 2 images (n >= 3 for K to be determined).
    K : array_like (3, 3)
        Start intrinsics (e.g. the linear Kruppa or dual-quadric estimate).
    start : MetricReconstruction, optional
        Start cameras and points; default :func:`metric_reconstruction` of ``x`` for ``K``.
    max_iterations : int
        Iteration cap (:data:`MAX_ITERATIONS`).

    Returns
    -------
    BundleAdjustment
        ``valid`` False (K and params NaN, ``reason`` saying why) when the iteration did not
        converge, the gauge-fixed Jacobian is singular (K not determined by the images), a
        point is behind a camera or a focal length is not positive.

    Raises
    ------
    ValueError
        Wrong shapes or non-finite input, a K that is not upper triangular with positive focal
        lengths, or no start reconstruction (no motion of E with the points in front).
    """
    x = checked_views(x)
    K0 = checked_intrinsics(K)
    cap = positive_int(max_iterations, "max_iterations", 1)
    rec = metric_reconstruction(x, K0) if start is None else _validated_start(start, x)
    theta = _params(K0)
    scale = float(np.max(np.abs(x)))
    r = reprojection_residuals(theta, rec, x)
    cost = float(r @ r)
    damping, growth = DAMPING_START, 2.0
    converged, accepted = False, True
    iterations = 0
    while iterations < cap and not converged and damping <= DAMPING_MAX:
        if accepted:
            J = reprojection_jacobian(theta, rec)
            d = np.linalg.norm(J, axis=0)
            d = np.where(d > 0, d, 1.0)
            Js = J / d
            H = Js.T @ Js
            g = Js.T @ r
            floor = None
        iterations += 1
        try:
            step_s = -np.linalg.solve(H + damping * np.diag(np.diag(H)), g)
        except np.linalg.LinAlgError:
            step_s = np.full_like(g, np.nan)
        size = float(np.max(np.abs(step_s)))
        if floor is None and size <= PRECHECK_RTOL * scale:
            S = np.linalg.svd(Js, compute_uv=False)
            floor = STEP_FLOOR_FACTOR * EPS * scale * (S[0] / S[-1] if S[-1] > 0 else np.inf)
        if floor is not None and size <= floor:
            # a damped step may be shorter than the Gauss-Newton step: the floor is reached
            # when the undamped step is at the floor; it is taken as the last step (a step the
            # cost cannot resolve leaves the estimate where it is, at the floor as well)
            newton = -np.linalg.lstsq(H, g, rcond=None)[0]
            if np.max(np.abs(newton)) <= floor:
                step_s, converged = newton, True
        new_theta, new_rec = _updated(theta, rec, step_s / d)
        new_r = reprojection_residuals(new_theta, new_rec, x)
        new_cost = float(new_r @ new_r)
        rounding = COST_ROUNDING_FACTOR * EPS * scale * np.sqrt(cost * r.size)
        accepted = bool(np.isfinite(new_cost) and new_cost <= cost + rounding)
        if accepted:
            predicted = -float(2 * g @ step_s + step_s @ H @ step_s)
            # a decrease the cost cannot resolve: the linear model is trusted at this scale
            gain = (cost - new_cost) / predicted if predicted > rounding else 1.0
            # Nielsen's update (Madsen, Nielsen and Tingleff, "Methods for non-linear least
            # squares problems", 2004, sec. 3.2): smooth in the gain ratio
            damping = max(damping * max(1 / 3, 1 - (2 * gain - 1) ** 3), DAMPING_MIN)
            growth = 2.0
            theta, rec, r, cost = new_theta, new_rec, new_r, new_cost
        else:
            damping *= growth
            growth *= 2
    return _result(x, theta, rec, r, iterations, converged)


def _result(
    x: NDArray[np.float64],
    theta: NDArray[np.float64],
    rec: MetricReconstruction,
    r: NDArray[np.float64],
    iterations: int,
    converged: bool,
) -> BundleAdjustment:
    J = reprojection_jacobian(theta, rec)
    S = np.linalg.svd(J / np.where(np.any(J != 0, axis=0), np.linalg.norm(J, axis=0), 1.0), compute_uv=False)
    kappa = float(S[0] / S[-1]) if S[-1] > 0 else float("inf")
    _, Xc, _ = _projection(theta, rec.R, rec.t, rec.X)
    rms = float(np.sqrt(np.mean(r**2)))
    reason = ""
    if not converged:
        reason = (
            f"the bundle adjustment did not converge in {iterations} iterations (reprojection RMS"
            f" {rms:.3g} px, condition number {kappa:.3g} at the last iterate): the start K is too"
            " far from the estimate, or the images do not determine K"
        )
    elif not S[-1] > SINGULAR_RTOL * S[0]:
        reason = (
            f"the bundle adjustment's normal equations are singular (condition number {kappa:.3g}"
            " of the scaled Jacobian): the images do not determine K (a critical motion, too few"
            " images or a degenerate scene)"
        )
    elif not np.all(Xc[..., 2] > 0):
        reason = "the bundle adjustment put a point behind a camera"
    elif not (theta[0] > 0 and theta[1] > 0):
        reason = f"the bundle adjustment gave non-positive focal lengths {theta[0]}, {theta[1]}"
    valid = reason == ""
    params = theta if valid else np.full(PARAMS, np.nan)
    return BundleAdjustment(
        K=_intrinsics(params),
        params=params,
        reconstruction=rec,
        rms=rms,
        iterations=iterations,
        converged=converged,
        valid=valid,
        reason=reason,
        kappa=kappa,
    )


def _require_valid(result: BundleAdjustment) -> None:
    if not result.valid:
        raise ValueError(f"result: expected a valid bundle adjustment but {result.reason}")


def ml_jacobian(result: BundleAdjustment) -> NDArray[np.float64]:
    """``d params / d x`` (5, 2 n N) of the maximum-likelihood estimate to first order.

    At the minimum ``J^T r = 0`` with ``r = f(p) - x``; to first order (Gauss-Newton: the
    residuals' curvature neglected, exact at zero noise) ``dp = (J^T J)^-1 J^T dx`` in the
    fixed gauge; its K rows. Columns in the order of ``x.reshape(-1)``.
    """
    _require_valid(result)
    J = reprojection_jacobian(result.params, result.reconstruction)
    d, U, S, Vt = _scaled_svd(J)
    return np.asarray((Vt.T[:PARAMS] / d[:PARAMS, None]) @ (U / S).T, dtype=np.float64)


def ml_covariance(result: BundleAdjustment, sigma: float = 1.0, *, gauge: str = "fixed") -> NDArray[np.float64]:
    """First-order covariance (5, 5) of the maximum-likelihood ``(fx, fy, skew, u0, v0)`` (px^2).

    ``sigma^2 [(J^T J)^+]_KK`` for independent isotropic pixel noise of standard deviation
    ``sigma`` (H&Z sec. 5.2), J the reprojection Jacobian at the estimate. K is estimable
    (invariant under the similarity gauge), so this block is the same for every gauge fixing:
    ``gauge="fixed"`` inverts the normal equations of the fixed gauge (camera 1 = ``[I | 0]``,
    ``|t_2| = 1``, column-scaled, by SVD); ``gauge="pseudo-inverse"`` takes the Moore-Penrose
    pseudo-inverse of the full ``J^T J`` (every camera free), its 7-dimensional null space
    (:data:`GAUGE_DIMENSION`) removed.

    Raises
    ------
    ValueError
        An invalid ``result``; for ``"pseudo-inverse"``, a null space that is not 7-dimensional
        (:data:`NULL_RTOL`).
    """
    _require_valid(result)
    theta, rec = result.params, result.reconstruction
    if gauge == "fixed":
        d, _, S, Vt = _scaled_svd(reprojection_jacobian(theta, rec))
        V = Vt.T[:PARAMS] / d[:PARAMS, None]
        return np.asarray(sigma**2 * (V / S**2) @ V.T, dtype=np.float64)
    if gauge == "pseudo-inverse":
        J = reprojection_jacobian(theta, rec, gauge="free")
        _, S, Vt = np.linalg.svd(J, full_matrices=False)
        kept = S.size - GAUGE_DIMENSION
        if not (S[kept - 1] > NULL_RTOL * S[0] and S[kept] <= NULL_RTOL * S[0]):
            raise ValueError(
                f"J: expected a {GAUGE_DIMENSION}-dimensional null space (the similarity) but the"
                f" singular values around it are {S[kept - 1]:.3g}, {S[kept]:.3g} of {S[0]:.3g}"
            )
        V = Vt[:kept, :PARAMS].T
        return np.asarray(sigma**2 * (V / S[:kept] ** 2) @ V.T, dtype=np.float64)
    raise ValueError(f"gauge: expected 'fixed' or 'pseudo-inverse' but got {gauge!r}")
