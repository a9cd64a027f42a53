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

Sparsity. Each residual involves one camera and one point, so every iteration solves the
reduced camera system, the points eliminated block by block, and finds the point updates by
back-substitution (:mod:`selfcal.images._schur`; H&Z A6.3); the covariance and the condition
number come from the same elimination in square-root form. Cost and memory are linear in the
number of points. The iteration (:mod:`selfcal.images._levenberg`) runs many draws of one
capture at once, each with its own damping and stop (:func:`bundle_adjust_batch`). The dense
reference, with the arithmetic of the implementation these replaced, is
:mod:`selfcal.images._bundle_reference`.

Visibility. A point need not be seen in every image: ``x`` carries NaN for both coordinates
of an unseen observation, which has no residual; a point seen in fewer than two images is
dropped from the adjustment (:attr:`BundleAdjustment.dropped`; its coordinates are NaN).

Gauge. The images fix the reconstruction up to a similarity (7 dof: rotation, translation,
scale), so ``J^T J`` has a 7-dimensional null space. The iteration works in the gauge camera
1 = ``[I | 0]``, ``|t_2| = 1`` (``t_2`` moves on the unit sphere). The intrinsics are
*estimable* (invariant under the gauge group, sec. 5.2.3 on over-parametrisation): their
block of the covariance is the same for every gauge fixing and equals that of the
pseudo-inverse of the full ``J^T J`` (:func:`selfcal.images._bundle_covariance.ml_covariance`,
``gauge="pseudo-inverse"``).

The start is a metric reconstruction for the linear step's K (:mod:`selfcal.images._metric`: the
essential matrix of images 1 and 2, triangulation, calibrated resection of the other cameras),
or one the caller gives (:func:`reconstruction_in_gauge` puts cameras and points of any frame
into the gauge).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import cross_matrix
from selfcal._validation import EPS, as_array, first_index, positive_int
from selfcal.images._levenberg import (
    COST_ROUNDING_FACTOR,
    DAMPING_MAX,
    DAMPING_MIN,
    DAMPING_START,
    MAX_ITERATIONS,
    PRECHECK_RTOL,
    STEP_FLOOR_FACTOR,
    Iterates,
    levenberg_marquardt,
    scaled_singular_values,
)
from selfcal.images._metric import (
    MetricReconstruction,
    checked_intrinsics,
    metric_reconstruction,
)
from selfcal.images._priors import Priors, checked_priors, intrinsics_basis, intrinsics_on_priors
from selfcal.images._schur import (
    PARAMS,
    free_slots,
    jacobian_blocks,
    project,
    rotations_from_vectors,
    tangent_bases,
)

__all__ = [
    "BundleAdjustment",
    "checked_tracks",
    "reconstruction_in_gauge",
    "reprojection_residuals",
    "reprojection_jacobian",
    "similarity_null_space",
    "bundle_adjust",
    "bundle_adjust_batch",
    "MAX_ITERATIONS",
    "STEP_FLOOR_FACTOR",
    "PRECHECK_RTOL",
    "DAMPING_START",
    "DAMPING_MIN",
    "DAMPING_MAX",
    "COST_ROUNDING_FACTOR",
    "SINGULAR_RTOL",
    "GAUGE_DIMENSION",
    "MIN_VIEWS",
]

#: The column-scaled, gauge-fixed Jacobian is singular when its smallest singular value is below
#: ``sqrt(eps)`` of its largest: the normal equations then have a condition number above
#: 1/eps and no digit of the step or of the covariance is determined (a critical motion, two
#: images, coplanar points).
SINGULAR_RTOL = float(np.sqrt(EPS))


#: The similarity group of 3-space: 3 rotations, 3 translations, 1 scale.
GAUGE_DIMENSION = 7


#: A point enters the adjustment when it is seen in at least this many images: one image fixes
#: only its ray.
MIN_VIEWS = 2

#: A given start must be in the gauge: ``R_1 = I``, ``t_1 = 0``, ``|t_2| = 1`` to this many eps.
START_GAUGE_TOL = 64 * EPS

#: A given start's rotations must be orthonormal, ``|R_k^T R_k - I| <=`` this: the iteration's
#: own rotations (products of at most :data:`MAX_ITERATIONS` Rodrigues updates, each orthonormal
#: to a few eps) stay within ~1e-13; a matrix off by more would carry a shear into every
#: projection, moving the minimum by more than the stop floor (~1e-10 relative).
START_ROTATION_TOL = 1e-12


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
        Cameras and points at the last iterate (NaN points where dropped).
    rms : float
        Reprojection RMS over the m residuals (``2 n N`` when every point is seen in every
        image), px.
    iterations : int
        Levenberg-Marquardt iterations taken (accepted and rejected steps).
    converged : bool
        The stop rule (:data:`STEP_FLOOR_FACTOR`) was met within the iteration cap.
    valid : bool
        Converged, the gauge-fixed Jacobian is not singular (:data:`SINGULAR_RTOL`), every
        seen point is in front of the cameras that see it and ``fx, fy > 0``.
    reason : str
        Why not ``valid`` ("" when valid).
    kappa : float
        Condition number of the column-scaled, gauge-fixed Jacobian at the last iterate.
    seen : ndarray (n, N) of bool, optional
        The observations the adjustment used (None: every point in every image).
    dropped : int
        Points seen in fewer than :data:`MIN_VIEWS` images, left out of the adjustment.
    basis : ndarray (5, 5), optional
        The priors' :func:`intrinsics_basis` the intrinsics moved in (None: all five free).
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
    seen: NDArray[np.bool_] | None = None
    dropped: int = 0
    basis: NDArray[np.float64] | None = None

    def observations(self) -> NDArray[np.bool_]:
        """The observations used (n, N)."""
        if self.seen is not None:
            return self.seen
        return np.ones((self.reconstruction.R.shape[0], self.reconstruction.X.shape[0]), dtype=bool)


def _intrinsics(params: NDArray[np.float64]) -> NDArray[np.float64]:
    fx, fy, skew, u0, v0 = params
    return np.array([[fx, skew, u0], [0.0, fy, v0], [0.0, 0.0, 1.0]])


def _params(K: NDArray[np.float64]) -> NDArray[np.float64]:
    K = K / K[2, 2]
    return np.array([K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]])


def _tangent_basis(t2: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal basis (3, 2) of the plane orthogonal to the unit vector ``t2``."""
    return tangent_bases(t2[None])[0]


def _rotation_from_vector(omega: NDArray[np.float64]) -> NDArray[np.float64]:
    return rotations_from_vectors(np.asarray(omega, dtype=np.float64)[None])[0]


def checked_tracks(x: Any) -> NDArray[np.float64]:
    """Pixels x as float64 (..., n, N, 2), n >= 2 images and N >= 8 points, NaN in both
    coordinates where a point is not seen, or a ValueError."""
    arr = np.asarray(x)
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"x: expected a real numeric array but got dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=False)
    if arr.ndim < 3 or arr.shape[-1] != 2:
        raise ValueError(f"x: expected shape (..., n_images, n_points, 2) but got shape {arr.shape}")
    positive_int(arr.shape[-3], "x: number of images", 2)
    positive_int(arr.shape[-2], "x: number of points", 8)
    if np.any(np.isinf(arr)):
        bad = first_index(np.isinf(arr))
        raise ValueError(f"x: expected finite pixels or NaN (unseen) but got {arr[bad]} at index {bad}")
    nan = np.isnan(arr)
    if np.any(nan[..., 0] != nan[..., 1]):
        bad = first_index(nan[..., 0] != nan[..., 1])
        raise ValueError(
            f"x: expected both coordinates NaN for an unseen point but got {arr[bad].tolist()} at"
            f" index {bad}"
        )
    return arr


def _visibility(x: NDArray[np.float64]) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """The observations used (..., n, N) and the kept points (..., N): seen in >= MIN_VIEWS."""
    seen = ~np.isnan(x[..., 0])
    kept = seen.sum(axis=-2) >= MIN_VIEWS
    return seen & kept[..., None, :], kept


def reconstruction_in_gauge(R: Any, t: Any, X: Any) -> MetricReconstruction:
    """Cameras ``[R_k | t_k]`` (n >= 2) and points X of any metric frame, moved into the gauge
    of the bundle adjustment (camera 1 = ``[I | 0]``, ``|t_2| = 1``) by the similarity
    ``X -> s (R_1 X + t_1)`` with the cameras moved to leave every image unchanged.

    Parameters
    ----------
    R : array_like (n, 3, 3)
        Rotations (world -> camera k).
    t : array_like (n, 3)
    X : array_like (N, 3)
        Points (NaN rows pass through: points left out).
    """
    R = as_array(R, "R", (None, 3, 3), allow_object=False)
    t = as_array(t, "t", (None, 3), allow_object=False)
    X = np.asarray(X, dtype=np.float64)
    if R.ndim != 3 or t.shape != (R.shape[0], 3) or R.shape[0] < 2 or X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(
            f"R, t, X: expected (n, 3, 3), (n, 3), (N, 3) with n >= 2 but got {R.shape}, {t.shape},"
            f" {X.shape}"
        )
    rel = R @ R[0].T
    t_rel = t - rel @ t[0]
    length = float(np.linalg.norm(t_rel[1]))
    if not length > 0:
        raise ValueError("t: expected distinct centres of cameras 1 and 2 (the gauge's scale) but they coincide")
    return MetricReconstruction(R=rel, t=t_rel / length, X=(X @ R[0].T + t[0]) / length)


def reprojection_residuals(
    params: Any, reconstruction: MetricReconstruction, x: Any
) -> NDArray[np.float64]:
    """Projected minus observed pixels (2 n N,), in the order of ``x.reshape(-1)``; zero where
    x is NaN (an unseen point), NaN where a seen point has no coordinates (NaN: dropped).

    Parameters
    ----------
    params : array_like (5,)
        ``(fx, fy, skew, u0, v0)``; camera k projects as ``K [R_k | t_k]``.
    reconstruction : MetricReconstruction
    x : array_like (n, N, 2)
        Observed pixels, NaN where unseen.
    """
    theta = as_array(params, "params", (PARAMS,), allow_object=False)
    x = checked_tracks(x)
    seen = ~np.isnan(x[..., 0])
    rec = reconstruction
    pix, _, _ = project(theta[None], rec.R[None], rec.t[None], rec.X[None], seen[None])
    return np.where(seen[..., None], pix[0] - np.nan_to_num(x), 0.0).reshape(-1)


def reprojection_jacobian(
    params: Any,
    reconstruction: MetricReconstruction,
    *,
    gauge: str = "fixed",
    seen: Any = None,
) -> NDArray[np.float64]:
    """Analytic Jacobian of :func:`reprojection_residuals` (2 n N, P), formed densely from the
    blocks of :func:`selfcal.images._schur.jacobian_blocks` (for checks on small captures).

    Columns: ``(fx, fy, skew, u0, v0)``; per camera a rotation increment ``omega`` (angle-axis,
    ``R <- exp([omega]_x) R``) and a translation increment; per point its 3 coordinates.
    ``gauge="free"``: every camera, P = 5 + 6 n + 3 N (a 7-dimensional null space, the
    similarity). ``gauge="fixed"``: camera 1 is held at ``[I | 0]`` and ``t_2`` moves on the
    unit sphere (two columns ``J_t2 B`` with B an orthonormal basis orthogonal to ``t_2``),
    P = 5 + 6 n + 3 N - 7. ``seen`` (n, N): rows of unseen observations are zero (default:
    every point seen).
    """
    theta = as_array(params, "params", (PARAMS,), allow_object=False)
    R, t, X = reconstruction.R, reconstruction.t, reconstruction.X
    n, N = R.shape[0], X.shape[0]
    mask = np.ones((n, N), dtype=bool) if seen is None else np.asarray(seen, dtype=bool)
    free = free_slots(n, gauge)
    JK, Jc, Jp = (b[0] for b in jacobian_blocks(theta[None], R[None], t[None], X[None], mask[None], gauge))
    J = np.zeros((n, N, 2, PARAMS + 6 * n + 3 * N))
    J[..., :PARAMS] = JK
    for k in range(n):
        J[k, :, :, PARAMS + 6 * k : PARAMS + 6 * k + 6] = Jc[k]
    j = np.arange(N)
    for c in range(3):
        J[:, j, :, PARAMS + 6 * n + 3 * j + c] = np.moveaxis(Jp[..., c], 1, 0)
    columns = np.concatenate([free, PARAMS + 6 * n + np.arange(3 * N)])
    return J.reshape(2 * n * N, -1)[:, columns]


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


def _validated_start(
    start: MetricReconstruction, x: NDArray[np.float64], kept: NDArray[np.bool_] | None = None
) -> MetricReconstruction:
    """A given start checked against x (n, N, 2): shapes, the gauge, rotations, and finite
    points where ``kept`` (default: every point); points not kept become NaN."""
    n, N = x.shape[:2]
    R = as_array(start.R, "start.R", (n, 3, 3), allow_object=False)
    t = as_array(start.t, "start.t", (n, 3), allow_object=False)
    X = np.asarray(start.X, dtype=np.float64)
    if R.ndim != 3 or t.ndim != 2:
        raise ValueError(f"start: expected R ({n}, 3, 3), t ({n}, 3) but got {R.shape}, {t.shape}")
    if X.shape != (N, 3):
        raise ValueError(f"start.X: expected shape ({N}, 3) but got shape {X.shape}")
    kept = np.ones(N, dtype=bool) if kept is None else kept
    if not np.all(np.isfinite(X[kept])):
        bad = int(np.flatnonzero(~np.all(np.isfinite(X), axis=1) & kept)[0])
        raise ValueError(f"start.X: expected finite points but point {bad} (seen in >= 2 images) is {X[bad]}")
    gauge_error = max(
        float(np.max(np.abs(R[0] - np.eye(3)))),
        float(np.max(np.abs(t[0]))),
        abs(float(np.linalg.norm(t[1])) - 1.0),
    )
    if gauge_error > START_GAUGE_TOL:
        raise ValueError(
            "start: expected camera 1 = [I | 0] and |t_2| = 1 (the gauge of the bundle) but they"
            f" are off by {gauge_error:.3g} (reconstruction_in_gauge moves a start into it)"
        )
    shear = float(np.max(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3))))
    if shear > START_ROTATION_TOL or not np.all(np.linalg.det(R) > 0):
        raise ValueError(f"start.R: expected rotations but R^T R - I is off by {shear:.3g} (or det R < 0)")
    return MetricReconstruction(R=R, t=t, X=np.where(kept[:, None], X, np.nan))


def _results(
    x: NDArray[np.float64],
    seen: NDArray[np.bool_],
    kept: NDArray[np.bool_],
    s: Iterates,
    r: NDArray[np.float64],
    iterations: NDArray[np.int_],
    converged: NDArray[np.bool_],
) -> list[BundleAdjustment]:
    T = x.shape[0]
    basis = s.basis
    largest, smallest = scaled_singular_values(s, np.arange(T), seen, kept)
    _, Xc, _ = project(s.theta, s.R, s.t, s.X, seen)
    out = []
    for i in range(T):
        kappa = float(largest[i] / smallest[i]) if smallest[i] > 0 else float("inf")
        rms = float(np.sqrt(np.sum(r[i] ** 2) / (2 * seen[i].sum())))
        theta = s.theta[i]
        reason = ""
        if not converged[i]:
            reason = (
                f"the bundle adjustment did not converge in {iterations[i]} iterations (reprojection"
                f" RMS {rms:.3g} px, condition number {kappa:.3g} at the last iterate): the start K is"
                " too far from the estimate, or the images do not determine K"
            )
        elif not smallest[i] > SINGULAR_RTOL * largest[i]:
            reason = (
                f"the bundle adjustment's normal equations are singular (condition number {kappa:.3g}"
                " of the scaled Jacobian): the images do not determine K (a critical motion, too few"
                " images or a degenerate scene)"
            )
        elif not np.all(Xc[i][seen[i]][:, 2] > 0):
            reason = "the bundle adjustment put a point behind a camera that sees it"
        elif not (theta[0] > 0 and theta[1] > 0):
            reason = f"the bundle adjustment gave non-positive focal lengths {theta[0]}, {theta[1]}"
        valid = reason == ""
        params = theta.copy() if valid else np.full(PARAMS, np.nan)
        X = np.where(kept[i][:, None], s.X[i], np.nan)
        out.append(BundleAdjustment(
            K=_intrinsics(params),
            params=params,
            reconstruction=MetricReconstruction(R=s.R[i].copy(), t=s.t[i].copy(), X=X),
            rms=rms,
            iterations=int(iterations[i]),
            converged=bool(converged[i]),
            valid=valid,
            reason=reason,
            kappa=kappa,
            seen=None if np.all(seen[i]) else seen[i].copy(),
            dropped=int(np.sum(~kept[i])),
            basis=None if basis is None else basis[i].copy(),
        ))
    return out


def _adjusted(
    x: NDArray[np.float64], K: Sequence[NDArray[np.float64]], starts: Sequence[MetricReconstruction], cap: int,
    basis: NDArray[np.float64] | None = None,
) -> list[BundleAdjustment]:
    """Adjust T draws x (T, n, N, 2) from their start intrinsics and reconstructions (the
    intrinsics moving in ``basis`` (5, 5), :func:`intrinsics_basis`, when given)."""
    seen, kept = _visibility(x)
    T = x.shape[0]
    s = Iterates(
        basis=None if basis is None else np.broadcast_to(basis, (T, PARAMS, PARAMS)).copy(),
        theta=np.stack([_params(k) for k in K]),
        R=np.stack([st.R for st in starts]),
        t=np.stack([st.t for st in starts]),
        X=np.where(kept[..., None], np.nan_to_num(np.stack([st.X for st in starts])), 0.0),
    )
    observed = np.where(seen[..., None], np.nan_to_num(x), 0.0)
    r, iterations, converged = levenberg_marquardt(observed, seen, kept, s, cap)
    return _results(observed, seen, kept, s, r, iterations, converged)


def _start(x: NDArray[np.float64], K: NDArray[np.float64], start: MetricReconstruction | None,
           kept: NDArray[np.bool_]) -> MetricReconstruction:
    if start is not None:
        return _validated_start(start, x, kept)
    if np.any(np.isnan(x)):
        raise ValueError(
            "start: x has unseen points (NaN) and the default start (metric_reconstruction) needs"
            " every point in every image: pass start (reconstruction_in_gauge)"
        )
    return metric_reconstruction(x, K)


def _enough_points(kept: NDArray[np.bool_]) -> None:
    if int(kept.sum()) < 8:
        raise ValueError(
            f"x: expected at least 8 points seen in >= {MIN_VIEWS} images but got {int(kept.sum())}"
        )


def bundle_adjust(
    x: Any,
    K: Any,
    *,
    start: MetricReconstruction | None = None,
    max_iterations: int = MAX_ITERATIONS,
    priors: Priors | None = None,
) -> BundleAdjustment:
    """The maximum-likelihood intrinsics: a metric bundle adjustment (H&Z sec. 18.1, A6.2).

    Minimises the sum of squared reprojection errors in pixels over ``(fx, fy, skew, u0, v0)``,
    the rotations and translations of cameras 2..n and the points (camera 1 = ``K [I | 0]``,
    ``|t_2| = 1``) by Levenberg-Marquardt with Marquardt's scaling and the analytic Jacobian,
    every step from the reduced camera system (the points eliminated block by block,
    :mod:`selfcal.images._schur`; H&Z A6.3).

    Parameters
    ----------
    x : array_like (n, N, 2)
        Observed pixels of N >= 8 points in n >= 2 images (n >= 3 for K to be determined); NaN
        (both coordinates) where a point is not seen. A point seen in fewer than
        :data:`MIN_VIEWS` images is dropped; at least 8 must remain.
    K : array_like (3, 3)
        Start intrinsics (e.g. the linear Kruppa or dual-quadric estimate).
    start : MetricReconstruction, optional
        Start cameras and points in the gauge (:func:`reconstruction_in_gauge`); default
        :func:`metric_reconstruction` of ``x`` for ``K`` (every point seen in every image).
    max_iterations : int
        Iteration cap (:data:`MAX_ITERATIONS`).
    priors : selfcal.images.Priors, optional
        Hold what they fix (zero skew, the principal point) and tie fy to fx (square pixels):
        the start K is moved onto them (:func:`intrinsics_on_priors`) and only the free
        intrinsics are adjusted; their covariance is 0 for a held parameter.

    Returns
    -------
    BundleAdjustment
        ``valid`` False (K and params NaN, ``reason`` saying why) when the iteration did not
        converge, the gauge-fixed Jacobian is singular (K not determined by the images), a
        point is behind a camera that sees it or a focal length is not positive.

    Raises
    ------
    ValueError
        Wrong shapes, infinite input or a point with one coordinate NaN, a K that is not upper
        triangular with positive focal lengths, fewer than 8 points seen in two images, a
        start outside the gauge, or no start reconstruction (no motion of E with the points in
        front; unseen points without a start).
    """
    x = checked_tracks(x)
    if x.ndim != 3:
        raise ValueError(f"x: expected shape (n_images, n_points, 2) but got shape {x.shape}")
    priors = checked_priors(priors)
    K0 = intrinsics_on_priors(checked_intrinsics(K), priors)
    cap = positive_int(max_iterations, "max_iterations", 1)
    _, kept = _visibility(x)
    _enough_points(kept)
    return _adjusted(x[None], [K0], [_start(x, K0, start, kept)], cap, intrinsics_basis(priors))[0]


def _refused(reason: str, n: int, N: int) -> BundleAdjustment:
    nan = np.full(PARAMS, np.nan)
    rec = MetricReconstruction(R=np.full((n, 3, 3), np.nan), t=np.full((n, 3), np.nan), X=np.full((N, 3), np.nan))
    return BundleAdjustment(K=_intrinsics(nan), params=nan, reconstruction=rec, rms=float("nan"), iterations=0,
                            converged=False, valid=False, reason=reason, kappa=float("nan"))


def bundle_adjust_batch(
    x: Any,
    K: Any,
    *,
    starts: Sequence[MetricReconstruction] | None = None,
    max_iterations: int = MAX_ITERATIONS,
    priors: Priors | None = None,
) -> list[BundleAdjustment]:
    """:func:`bundle_adjust` of T draws of one capture at once: one Levenberg-Marquardt
    iteration for all, each draw with its own damping, visibility, floor and stop, so each
    result is that of its own :func:`bundle_adjust` (to rounding).

    Parameters
    ----------
    x : array_like (T, n, N, 2)
        The draws' pixels (NaN where unseen).
    K : array_like (T, 3, 3) or (3, 3)
        Start intrinsics, per draw or shared.
    starts : sequence of T MetricReconstruction, optional
        Start reconstructions; default :func:`metric_reconstruction` of each draw.
    max_iterations : int
    priors : selfcal.images.Priors, optional
        As for :func:`bundle_adjust`, for every draw.

    Returns
    -------
    list of BundleAdjustment
        One per draw. A draw whose start cannot be built or checked (a ValueError of
        :func:`bundle_adjust`) is not valid, with that error as its ``reason``.
    """
    x = checked_tracks(x)
    if x.ndim != 4:
        raise ValueError(f"x: expected shape (draws, n_images, n_points, 2) but got shape {x.shape}")
    T, n, N = x.shape[:3]
    K_all = as_array(K, "K", (3, 3), allow_object=False)
    K_all = np.broadcast_to(K_all, (T, 3, 3)) if K_all.ndim == 2 else K_all
    if K_all.shape != (T, 3, 3):
        raise ValueError(f"K: expected shape (3, 3) or ({T}, 3, 3) but got shape {K_all.shape}")
    if starts is not None and len(starts) != T:
        raise ValueError(f"starts: expected {T} reconstructions but got {len(starts)}")
    cap = positive_int(max_iterations, "max_iterations", 1)
    priors = checked_priors(priors)
    _, kept = _visibility(x)
    out: list[BundleAdjustment | None] = [None] * T
    good, K_good, start_good = [], [], []
    for i in range(T):
        try:
            K0 = intrinsics_on_priors(checked_intrinsics(K_all[i]), priors)
            _enough_points(kept[i])
            start = _start(x[i], K0, None if starts is None else starts[i], kept[i])
        except ValueError as exc:
            out[i] = _refused(str(exc), n, N)
            continue
        good.append(i)
        K_good.append(K0)
        start_good.append(start)
    if good:
        for i, fit in zip(good, _adjusted(x[good], K_good, start_good, cap, intrinsics_basis(priors)), strict=True):
            out[i] = fit
    return [fit for fit in out if fit is not None]


def _require_valid(result: BundleAdjustment) -> None:
    if not result.valid:
        raise ValueError(f"result: expected a valid bundle adjustment but {result.reason}")
