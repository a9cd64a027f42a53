"""Self-calibration from image points, with the first-order covariance of the intrinsics.

:func:`calibrate_images` runs one of the image-based routes of :mod:`selfcal.images._linear` end to
end (normalised eight-point F of every pair, epipoles, a projective reconstruction for the
dual quadric, the linear Kruppa (paper eq. (1), (2)) or dual-quadric (eq. (3), (4)) step with
its scales estimated, optionally the nonlinear refinement) and, given the pixel noise level,
the covariance of ``(fx, fy, skew, u0, v0)`` propagated to first order through the whole chain
(:mod:`selfcal.images._covariance`; Hartley and Zisserman, sec. 5.2). With ``bundle=True`` the linear
step's K starts a metric bundle adjustment (:mod:`selfcal.images._bundle`; H&Z sec. 18.1) and the
covariance is that of the maximum-likelihood estimate, which depends on the pixels alone.
Partial tracks with outliers (NaN where a point is unseen) go the robust route of
:mod:`selfcal.images._calibrate_tracks`; the result type and the steps both routes share are in
:mod:`selfcal.images._calibration`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._simulate import image_pairs
from selfcal.images._bundle import (
    BundleAdjustment,
    bundle_adjust_batch,
)
from selfcal.images._bundle_covariance import ml_jacobian
from selfcal.images._calibrate_tracks import calibrated_tracks
from selfcal.images._calibration import (
    IMAGE_METHODS,
    MIN_IMAGES,
    MIN_POINTS,
    ImageCalibration,
    bundle_starts,
    image_size_of,
    propagated_covariance,
    with_priors,
)
from selfcal.images._covariance import parameters_jacobian
from selfcal.images._priors import (
    Priors,
    checked_priors,
)
from selfcal.images._quadric import plane_from_dual_quadric
from selfcal.images._reconstruct import (
    normalizing_intrinsics,
)
from selfcal.images._refine import refine_kruppa, refine_quadric
from selfcal.images._route import (
    linear_route,
    refusal,
)

__all__ = ["calibrate_images"]

def _validated_points(x: Any) -> NDArray[np.float64]:
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"x: expected an array of pixel coordinates but got {type(x).__name__}") from exc
    if arr.ndim < 3 or arr.shape[-1] != 2:
        raise ValueError(
            f"x: expected shape (..., n_images, n_points, 2) but got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError("x: expected finite pixel coordinates but some are NaN or infinite")
    if arr.shape[-3] < MIN_IMAGES:
        raise ValueError(f"x: expected at least {MIN_IMAGES} images but got {arr.shape[-3]}")
    if arr.shape[-2] < MIN_POINTS:
        raise ValueError(
            f"x: expected at least {MIN_POINTS} points in every image but got {arr.shape[-2]}"
        )
    return arr


def _has_unseen(x: Any) -> bool:
    """Whether the pixels hold a NaN (an unseen point); False where they are not numbers (the
    plain route's validation then says what is wrong)."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    return bool(np.any(np.isnan(arr)))


def _validated_tracks(x: Any) -> NDArray[np.float64]:
    """Partial tracks (n, N, 2), NaN in both coordinates where unseen, or an error."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"x: expected an array of pixel coordinates but got {type(x).__name__}") from exc
    if arr.ndim != 3 or arr.shape[-1] != 2:
        raise ValueError(
            f"x: expected tracks of one capture, shape (n_images, n_points, 2), but got shape {arr.shape}"
        )
    if np.any(np.isinf(arr)):
        raise ValueError("x: expected finite pixel coordinates or NaN (unseen) but some are infinite")
    nan = np.isnan(arr)
    if np.any(nan[..., 0] != nan[..., 1]):
        raise ValueError("x: expected both coordinates NaN for an unseen point but some have one")
    if arr.shape[0] < MIN_IMAGES:
        raise ValueError(f"x: expected at least {MIN_IMAGES} images but got {arr.shape[0]}")
    seen = ~nan[..., 0]
    if int(np.sum(seen.sum(axis=0) >= 2)) < MIN_POINTS:
        raise ValueError(
            f"x: expected at least {MIN_POINTS} points seen in two images but got"
            f" {int(np.sum(seen.sum(axis=0) >= 2))}"
        )
    return arr


def _validated_sigma(sigma: Any) -> float | None:
    if sigma is None:
        return None
    if isinstance(sigma, bool) or not isinstance(sigma, (int, float, np.integer, np.floating)):
        raise TypeError(f"sigma: expected None or a pixel noise level (float) but got {sigma!r}")
    value = float(sigma)
    if not (np.isfinite(value) and value >= 0):
        raise ValueError(f"sigma: expected a finite pixel noise level >= 0 but got {sigma!r}")
    return value


def _bundled(
    arr: NDArray[np.float64],
    method: str,
    noise: float | None,
    image_size: tuple[float, float] | None,
    normalized: bool,
    priors: Priors | None = None,
) -> ImageCalibration:
    """:func:`calibrate_images` with ``bundle=True``: the linear step (no covariance) starts
    the bundle adjustment of every trial (from each of its candidates, :func:`bundle_starts`,
    the one of least reprojection error kept)."""
    batch = arr.shape[:-3]
    n, N = arr.shape[-3:-1]
    flat = arr.reshape((-1, n, N, 2))
    T = flat.shape[0]
    size = image_size_of(arr, image_size)
    K_N = normalizing_intrinsics(*size)
    route = linear_route(flat, method, K_N, normalized)
    if priors is not None:
        route = with_priors(route, method, priors, size, K_N, normalized)
    lin = route.linear
    starts = bundle_starts(route, K_N, normalized)
    trial, slot = np.nonzero(np.all(np.isfinite(starts), axis=(-2, -1)))
    if batch == () and trial.size == 0:
        raise ValueError(refusal(method, lin, route.inconsistency[0], flat[0], K_N, normalized))
    fits = bundle_adjust_batch(flat[trial], starts[trial, slot], priors=priors) if trial.size else []
    best: dict[int, BundleAdjustment] = {}
    for t, fit in zip(trial.tolist(), fits, strict=True):
        if fit.valid and (t not in best or fit.rms < best[t].rms):
            best[t] = fit
    if batch == () and not best:
        reasons = "; ".join(sorted({fit.reason for fit in fits}))
        raise ValueError(f"x: {reasons}")
    K = np.full((T, 3, 3), np.nan)
    params = np.full((T, 5), np.nan)
    jac = np.full((T, 5, 2 * n * N), np.nan)
    status = np.where(np.isin(lin.status, ("ambiguous", "near-critical")), "ok", lin.status)
    status = np.asarray(status, dtype=object)
    for t in range(T):
        if t in best:
            K[t], params[t] = best[t].K, best[t].params
            if noise is not None:
                jac[t] = ml_jacobian(best[t])
        elif status[t] == "ok":
            status[t] = "bundle"
    valid = np.array([t in best for t in range(T)])
    covariance = std = jacobian = None
    if noise is not None:
        covariance, std, jacobian = propagated_covariance(jac, noise, batch)
    return ImageCalibration(
        K=K.reshape(batch + (3, 3)),
        params=params.reshape(batch + (5,)),
        covariance=covariance,
        std=std,
        jacobian=jacobian,
        valid=valid.reshape(batch),
        method=method,
        refined=False,
        bundled=True,
        status=status.astype(str).reshape(batch),
        residual=lin.residual.reshape(batch),
        inconsistency=route.inconsistency.reshape(batch),
        gap=lin.gap.reshape(batch),
        start=np.array(lin.start, dtype=str).reshape(batch),
        priors=() if priors is None else priors.names,
    )


def calibrate_images(
    x: Any,
    method: str = "kruppa",
    sigma: float | None = None,
    *,
    refine: bool = False,
    image_size: tuple[float, float] | None = None,
    normalized: bool = True,
    bundle: bool = False,
    priors: Priors | None = None,
    robust: bool | None = None,
    threshold: float | None = None,
) -> ImageCalibration:
    """Self-calibrate constant intrinsics from the images of the same points.

    Parameters
    ----------
    x : array_like (..., n_images, n_points, 2)
        Pixel coordinates of the same N >= 8 points in n >= 3 images; leading axes are
        independent problems (trials).
    method : {"kruppa", "quadric", "quadric_rank3"}
        ``"kruppa"``: F of every pair (i, j) (eight-point, Hartley-normalised), its epipole, the
        linear Kruppa step with the pair scales estimated (paper eq. (1), (2)). ``"quadric"``: a
        projective reconstruction (camera 1 = ``[I | 0]``), the linear dual-quadric step with
        the camera scales estimated and rank 3 enforced afterwards (eq. (3), (4)).
        ``"quadric_rank3"``: the same reconstruction and scales, then the final B(s') solved
        with the rank-3 constraint (:func:`selfcal.calibrate_quadric` with
        ``enforce_rank3=True``), which resolves the two-dimensional null space of a fixating
        capture; no refinement. The scales come from the scale-free equations
        (:mod:`selfcal.images._scales`, several starts, the least residual kept;
        :mod:`selfcal.images._linear`).
    sigma : float or None
        Standard deviation (px) of independent isotropic pixel noise. None: no covariance.
    refine : bool
        Add the nonlinear refinement of :mod:`selfcal.images._linear` (scale-free residuals). The
        covariance is that of the linear step, so ``refine=True`` with ``sigma`` is refused.
    image_size : (width, height), optional
        Image size in pixels for Pollefeys' normalising intrinsics ``K_N``; default the
        smallest size holding every point (origin at the image corner).
    normalized : bool
        Run the linear step in ``K_N^-1`` image coordinates (default) or in pixels.
    bundle : bool
        Start a metric bundle adjustment from the linear step's K (:func:`selfcal.images._bundle.
        bundle_adjust`: Levenberg-Marquardt on K, the motions and the points, minimising the
        reprojection error in pixels; Hartley and Zisserman sec. 18.1) and return its
        maximum-likelihood K. With ``sigma``, the covariance is the maximum-likelihood one,
        ``sigma^2 [(J^T J)^+]_KK`` at the estimate (sec. 5.2), and ``jacobian`` is ``d params /
        d x`` of that estimate to first order; both depend on the pixels only, not on the
        route, ``normalized`` or ``image_size`` (which change only the start). The covariance of
        the linear step (``bundle=False``) is not invariant in this way. Not with ``refine``.
    priors : selfcal.images.Priors, optional
        Zero skew, square pixels (fx = fy), a known principal point: the linear step's
        scale-free equations are solved over the intrinsics they leave free (hard constraints,
        :mod:`selfcal.images._priors`; Pollefeys' linear dual quadric with the priors is one of
        its starts), and the bundle adjustment holds or ties the same parameters. None (the
        default): every route exactly as without this argument. Not with ``refine``, nor with
        ``sigma`` unless ``bundle``.
    robust : bool or None
        Real tracks (:mod:`selfcal.images._tracks`): NaN (both coordinates) for a point an
        image does not see; every pair's F by RANSAC on the points both images see, refitted
        on its inliers (a pair with fewer than 8 common points or inliers carries no equation
        and is named in ``tracks``); the dual quadric from an incremental projective
        reconstruction of the inliers; outliers counted in ``tracks`` and never used. With
        ``bundle``, the adjustment starts from a metric reconstruction of the inliers for the
        linear step's K, or, where the linear step gave no K, from the priors alone (the
        focal lengths of :data:`selfcal.images._linear.FOCAL_PRIORS` times ``w + h``, the
        least reprojection error kept). One capture (n, N, 2) only. None (the default): robust
        exactly when some point is unseen.
    threshold : float, optional
        The inlier threshold (px) of the robust route; default
        :data:`selfcal.images._tracks.INLIER_THRESHOLD` times ``w + h``.

    Returns
    -------
    ImageCalibration
        ``K`` (..., 3, 3), ``params`` (..., 5) = ``(fx, fy, skew, u0, v0)``, ``covariance``
        (..., 5, 5) = ``sigma^2 J J^T`` and ``std`` (..., 5), or None without ``sigma``.

    Raises
    ------
    ValueError
        Non-finite points, fewer than 8 points or 3 images, a wrong shape, ``sigma < 0``, an
        unknown method; ``bundle`` with ``refine``; for unbatched input, a trial without a K,
        saying why (``status``: a critical or near-critical capture with the family's dimension
        and the nearest motion family, two conics fitting equally well, no conic fitting within
        the noise, no definite conic), and with ``bundle`` a bundle adjustment that did not
        converge or does not determine K (its reason in the message).
    """
    if method not in IMAGE_METHODS:
        raise ValueError(f"method: expected one of {IMAGE_METHODS} but got {method!r}")
    priors = checked_priors(priors)
    noise = _validated_sigma(sigma)
    if bundle and refine:
        raise ValueError(
            "refine: the bundle adjustment replaces the refinement of the linear route; use"
            " bundle=True with refine=False"
        )
    if priors is not None and refine:
        raise ValueError("refine: the priors' step is already nonlinear; use refine=False (or bundle=True)")
    if priors is not None and noise is not None and not bundle:
        raise ValueError(
            "sigma: the first-order covariance is that of the linear step without priors; use"
            " bundle=True for the maximum-likelihood covariance with the priors"
        )
    if robust is None:
        robust = _has_unseen(x)
    if robust:
        if refine:
            raise ValueError("refine: not on partial tracks; use bundle=True")
        return calibrated_tracks(
            _validated_tracks(x), method, noise, image_size, normalized, bundle, priors, threshold
        )
    arr = _validated_points(x)
    if bundle:
        return _bundled(arr, method, noise, image_size, normalized, priors)
    if refine and noise is not None:
        raise ValueError(
            "refine: the first-order covariance describes the linear step; call with"
            " refine=False to get it (or sigma=None to refine)"
        )
    if method == "quadric_rank3" and refine:
        raise ValueError("refine: 'quadric_rank3' is a linear step; use refine=False")
    batch = arr.shape[:-3]
    n, N = arr.shape[-3:-1]
    flat = arr.reshape((-1, n, N, 2))
    T = flat.shape[0]
    size = image_size_of(arr, image_size)
    K_N = normalizing_intrinsics(*size)
    pairs = image_pairs(n, "all")
    route = linear_route(flat, method, K_N, normalized)
    if priors is not None:
        route = with_priors(route, method, priors, size, K_N, normalized)
    lin, inconsistency = route.linear, route.inconsistency
    if batch == () and not lin.valid[0]:
        raise ValueError(refusal(method, lin, inconsistency[0], flat[0], K_N, normalized))
    K = lin.K
    if refine:
        K = K.copy()
        frame = np.eye(3) if normalized else K_N
        for t in np.flatnonzero(lin.valid):
            if method == "kruppa":
                assert route.F is not None and route.e is not None
                fit = refine_kruppa(route.F[t], route.e[t], lin.K[t], frame=frame)
            else:
                assert lin.omega is not None and route.P is not None
                fit = refine_quadric(
                    route.P[t, 1:], lin.K[t], plane_from_dual_quadric(lin.omega[t]), frame=frame
                )
            K[t] = fit.K if fit.valid else np.nan
    if normalized:
        K = K_N @ K
    params = np.stack([K[:, 0, 0], K[:, 1, 1], K[:, 0, 1], K[:, 0, 2], K[:, 1, 2]], axis=-1)
    covariance = std = jacobian = None
    valid = lin.valid.copy()
    status = lin.status.copy()
    if noise is not None:
        jac = np.full((T, 5, 2 * n * N), np.nan)
        for t in np.flatnonzero(valid):
            try:
                jac[t] = parameters_jacobian(
                    flat[t], method, K_N, normalized=normalized, pairs=pairs,
                    solution=lin.solution[t] if method == "kruppa" else None,
                ).jacobian
            except ValueError:
                if batch == ():
                    raise
                valid[t] = False
                status[t] = "not differentiable"
        params[~valid] = np.nan
        K[~valid] = np.nan
        covariance, std, jacobian = propagated_covariance(jac, noise, batch)
    return ImageCalibration(
        K=K.reshape(batch + (3, 3)),
        params=params.reshape(batch + (5,)),
        covariance=covariance,
        std=std,
        jacobian=jacobian,
        valid=valid.reshape(batch),
        method=method,
        refined=bool(refine),
        status=status.reshape(batch),
        residual=lin.residual.reshape(batch),
        inconsistency=inconsistency.reshape(batch),
        gap=lin.gap.reshape(batch),
        start=np.array(lin.start, dtype=str).reshape(batch),
        priors=() if priors is None else priors.names,
    )
