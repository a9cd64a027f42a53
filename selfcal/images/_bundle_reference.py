"""The dense reference of the metric bundle adjustment (:mod:`selfcal.images._bundle`).

Levenberg-Marquardt on every parameter at once, the points included: the Jacobian (2 n N, P)
and the normal equations (P, P), P = 5 + 6 n + 3 N - 7, formed and solved densely; the
covariance and ``d params / d x`` from the SVD of the whole column-scaled Jacobian. This is the
bundle adjustment as it was before the points were eliminated block by block (the reduced
camera system of :mod:`selfcal.images._schur`), kept with its arithmetic unchanged and with the
same stop rules and named tolerances (imported from :mod:`selfcal.images._levenberg` and
:mod:`selfcal.images._bundle`): the
reference that ``tests/test_bundle.py`` compares the minima, the covariance and the derivative
with, and that ``bench/bundle.py`` times the reduced camera system against. Its cost grows as
``(3 N)^3`` per iteration and its memory as ``(3 N)^2``: for small captures only (every point
seen in every image).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import cross_matrix
from selfcal._validation import EPS, as_array, positive_int
from selfcal.images._bundle import (
    PARAMS,
    SINGULAR_RTOL,
    BundleAdjustment,
    _intrinsics,
    _params,
    _require_valid,
    _rotation_from_vector,
    _tangent_basis,
    _validated_start,
)
from selfcal.images._bundle_covariance import check_gauge_null_space
from selfcal.images._levenberg import (
    COST_ROUNDING_FACTOR,
    DAMPING_MAX,
    DAMPING_MIN,
    DAMPING_START,
    MAX_ITERATIONS,
    PRECHECK_RTOL,
    STEP_FLOOR_FACTOR,
)
from selfcal.images._metric import (
    MetricReconstruction,
    checked_intrinsics,
    checked_views,
    metric_reconstruction,
)

__all__ = [
    "dense_residuals",
    "dense_jacobian",
    "dense_bundle_adjust",
    "dense_ml_covariance",
    "dense_ml_jacobian",
]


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


def dense_residuals(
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


def dense_jacobian(
    params: Any, reconstruction: MetricReconstruction, *, gauge: str = "fixed"
) -> NDArray[np.float64]:
    """Analytic Jacobian of :func:`dense_residuals` (2 n N, P), formed densely.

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


def _updated(
    theta: NDArray[np.float64], rec: MetricReconstruction, step: NDArray[np.float64]
) -> tuple[NDArray[np.float64], MetricReconstruction]:
    """Apply a gauge-fixed step (the columns of ``dense_jacobian(gauge="fixed")``)."""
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


def dense_bundle_adjust(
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
    (:func:`dense_jacobian`), the normal equations solved densely.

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
    r = dense_residuals(theta, rec, x)
    cost = float(r @ r)
    damping, growth = DAMPING_START, 2.0
    converged, accepted = False, True
    iterations = 0
    while iterations < cap and not converged and damping <= DAMPING_MAX:
        if accepted:
            J = dense_jacobian(theta, rec)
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
        new_r = dense_residuals(new_theta, new_rec, x)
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
    J = dense_jacobian(theta, rec)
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


def dense_ml_jacobian(result: BundleAdjustment) -> NDArray[np.float64]:
    """``d params / d x`` (5, 2 n N) of the maximum-likelihood estimate to first order.

    At the minimum ``J^T r = 0`` with ``r = f(p) - x``; to first order (Gauss-Newton: the
    residuals' curvature neglected, exact at zero noise) ``dp = (J^T J)^-1 J^T dx`` in the
    fixed gauge; its K rows. Columns in the order of ``x.reshape(-1)``.
    """
    _require_valid(result)
    J = dense_jacobian(result.params, result.reconstruction)
    d, U, S, Vt = _scaled_svd(J)
    return np.asarray((Vt.T[:PARAMS] / d[:PARAMS, None]) @ (U / S).T, dtype=np.float64)


def dense_ml_covariance(result: BundleAdjustment, sigma: float = 1.0, *, gauge: str = "fixed") -> NDArray[np.float64]:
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
        d, _, S, Vt = _scaled_svd(dense_jacobian(theta, rec))
        V = Vt.T[:PARAMS] / d[:PARAMS, None]
        return np.asarray(sigma**2 * (V / S**2) @ V.T, dtype=np.float64)
    if gauge == "pseudo-inverse":
        J = dense_jacobian(theta, rec, gauge="free")
        _, S, Vt = np.linalg.svd(J, full_matrices=False)
        kept = check_gauge_null_space(S)
        V = Vt[:kept, :PARAMS].T
        return np.asarray(sigma**2 * (V / S[:kept] ** 2) @ V.T, dtype=np.float64)
    raise ValueError(f"gauge: expected 'fixed' or 'pseudo-inverse' but got {gauge!r}")
