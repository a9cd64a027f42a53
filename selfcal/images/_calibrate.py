"""Self-calibration from image points, with the first-order covariance of the intrinsics.

:func:`calibrate_images` runs one of the image-based routes of :mod:`selfcal.images._linear` end to
end (normalised eight-point F of every pair, epipoles, a projective reconstruction for the
dual quadric, the linear Kruppa (paper eq. (1), (2)) or dual-quadric (eq. (3), (4)) step with
its scales estimated, optionally the nonlinear refinement) and, given the pixel noise level,
the covariance of ``(fx, fy, skew, u0, v0)`` propagated to first order through the whole chain
(:mod:`selfcal.images._covariance`; Hartley and Zisserman, sec. 5.2). With ``bundle=True`` the linear
step's K starts a metric bundle adjustment (:mod:`selfcal.images._bundle`; H&Z sec. 18.1) and the
covariance is that of the maximum-likelihood estimate, which depends on the pixels alone.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._calibrate import intrinsics_from_conic
from selfcal._simulate import image_pairs
from selfcal._vech import unvech
from selfcal.images._bundle import (
    BundleAdjustment,
    bundle_adjust,
    bundle_adjust_batch,
    ml_jacobian,
    reconstruction_in_gauge,
)
from selfcal.images._covariance import parameters_jacobian
from selfcal.images._linear import FOCAL_PRIORS, LinearResult
from selfcal.images._priors import (
    Priors,
    checked_priors,
    prior_frame,
    prior_intrinsics,
    prior_linear,
)
from selfcal.images._quadric import plane_from_dual_quadric
from selfcal.images._reconstruct import (
    normalizing_intrinsics,
)
from selfcal.images._refine import refine_kruppa, refine_quadric
from selfcal.images._route import (
    CalibrationRefused,
    LinearRoute,
    TracksRoute,
    linear_route,
    nearest_family,
    refusal,
    tracks_route,
)
from selfcal.images._tracks import (
    TrackReport,
    inlier_threshold,
    pair_geometry,
    track_reconstruction,
    track_report,
)

__all__ = ["IMAGE_METHODS", "PRIORS_ALONE", "ImageCalibration", "calibrate_images"]

#: Joins a refused linear step's reason to those of the bundle adjustments started from the
#: priors alone (each start's reason after it, separated by "; ").
PRIORS_ALONE = "; then from the priors alone: "


#: The routes :func:`calibrate_images` accepts. ``"quadric_rank3"`` is the dual quadric whose
#: final B(s') is solved with the rank-3 constraint (:func:`selfcal.calibrate_quadric` with
#: ``enforce_rank3=True``): it resolves the two-dimensional null space of a fixating capture.
IMAGE_METHODS = ("kruppa", "quadric", "quadric_rank3")

#: Fewest images and points: three images for the five intrinsics from the pairs' equations,
#: eight points for the eight-point F.
MIN_IMAGES = 3
MIN_POINTS = 8


@dataclasses.dataclass(frozen=True)
class ImageCalibration:
    """Result of :func:`calibrate_images` (leading axes of ``x`` kept on every array).

    Attributes
    ----------
    K : ndarray (..., 3, 3)
        Intrinsics, K33 = 1.
    params : ndarray (..., 5)
        ``(fx, fy, skew, u0, v0)`` in pixels.
    covariance : ndarray (..., 5, 5) or None
        First-order covariance of ``params`` (px^2) for independent isotropic pixel noise of
        standard deviation ``sigma``; None when ``sigma`` is None.
    std : ndarray (..., 5) or None
        Its square-root diagonal (px).
    jacobian : ndarray (..., 5, 2 n N) or None
        ``d params / d x``, columns in the order of ``x[..., :, :, :].reshape(-1)``.
    valid : ndarray (...) of bool
        ``status == "ok"``: the scale-free equations were solved (:mod:`selfcal.images.
        _scales`), the capture is neither critical nor near-critical for them, the linear step
        gave a positive definite conic, and (with ``sigma``) the chain was differentiable. K,
        params and the covariance are NaN where it is False.
    method : str
        The route of the linear step.
    refined : bool
        The nonlinear refinement of the linear route was run.
    bundled : bool
        K, params and the covariance are those of the maximum-likelihood bundle adjustment
        started from the linear step (``bundle=True``); ``valid`` is then also False where it
        did not converge or K is not determined.
    status : ndarray (...) of str
        ``"ok"`` or why there is no K: ``"critical"`` (the scale-free equations' solutions form
        a family), ``"near-critical"`` (the data's noise reaches the gap that separates the
        solution from such a family), ``"ambiguous"`` (two distinct conics fit equally well
        within the noise), ``"not converged"``, ``"inconsistent"`` (no conic fits the
        equations within the data's noise), ``"not definite"`` (the linear step's conic is not
        positive definite), ``"not differentiable"`` (the covariance chain), ``"bundle"`` (the
        bundle adjustment did not converge or does not determine K).
    residual : ndarray (...)
        The scale-free residual of the linear step's scales (root mean square sine over the
        equations; 0 for exact data).
    inconsistency : ndarray (...)
        The data's inconsistency it is judged against (the largest ``sigma_9 / sigma_8`` of the
        pairs' eight-point systems, :func:`selfcal.images.epipolar_inconsistency`).
    gap : ndarray (...)
        Smallest over largest singular value of the scale-free equations' Jacobian at their
        solution, in normalised coordinates (0 for a critical capture).
    start : ndarray (...) of str
        The start the scales were found from (``"f=0.5"``: the prior with that focal length
        relative to ``w + h``; ``"kruppa"``: the dual quadric of the Kruppa conic; with priors
        ``"priors f=0.5"``, ``"priors pollefeys"`` (Pollefeys' linear dual quadric with the
        priors) or ``"priors linear"`` (the route's own solution)). With ``bundle`` on partial
        tracks, the bundle adjustment's: ``"linear <that start>"``, or ``"priors alone
        f=0.5"`` where the linear step gave no K (focal length 0.5 (w + h), the principal
        point the prior's or the image centre).
    priors : tuple of str
        The priors imposed (:attr:`selfcal.images.Priors.names`), empty without.
    tracks : TrackReport or None
        Partial tracks (``robust``): every pair's common points, inliers, outliers and why it
        carries no equation; every view's observations, those used and the outliers left out.
    reason : str or None
        Partial tracks: the one-line reason of the linear step's status ("" for "ok"); with
        ``bundle``, what the adjustment started from when the linear step gave no K.
    """

    K: NDArray[np.float64]
    params: NDArray[np.float64]
    covariance: NDArray[np.float64] | None
    std: NDArray[np.float64] | None
    jacobian: NDArray[np.float64] | None
    valid: NDArray[np.bool_]
    method: str
    refined: bool
    bundled: bool = False
    status: NDArray[np.str_] | None = None
    residual: NDArray[np.float64] | None = None
    inconsistency: NDArray[np.float64] | None = None
    gap: NDArray[np.float64] | None = None
    start: NDArray[np.str_] | None = None
    priors: tuple[str, ...] = ()
    tracks: TrackReport | None = None
    reason: str | None = None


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


def _image_size(x: NDArray[np.float64], image_size: Any) -> tuple[float, float]:
    if image_size is None:
        return float(np.ceil(np.nanmax(x[..., 0]))), float(np.ceil(np.nanmax(x[..., 1])))
    try:
        width, height = (float(v) for v in image_size)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"image_size: expected (width, height) but got {image_size!r}") from exc
    return width, height


def _propagated(
    jac: NDArray[np.float64], noise: float, batch: tuple[int, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Covariance ``noise^2 J J^T`` (..., 5, 5), its square-root diagonal and J, from the
    Jacobians (T, 5, 2 n N) of the flattened trials, reshaped to the leading axes ``batch``."""
    cov = noise**2 * (jac @ np.swapaxes(jac, -1, -2))
    covariance = cov.reshape(batch + (5, 5))
    std = np.sqrt(np.diagonal(covariance, axis1=-2, axis2=-1))
    return covariance, std, jac.reshape(batch + jac.shape[1:])


def _bundle_starts(
    route: LinearRoute, K_N: NDArray[np.float64], normalized: bool
) -> NDArray[np.float64]:
    """The start intrinsics (T, 2, 3, 3) in pixels of the bundle adjustment of every trial:
    the linear step's K, or where the linear step judged the capture ambiguous or near-critical
    (two conics fit, or the noise reaches the gap) its solution's and its rival's conic, which
    the maximum likelihood then decides between; NaN where there is none."""
    lin = route.linear
    T = lin.K.shape[0]
    starts = np.full((T, 2, 3, 3), np.nan)
    starts[:, 0] = lin.K
    judged = np.isin(lin.status, ("ambiguous", "near-critical"))
    for slot, solution in enumerate((lin.solution, lin.rival)):
        found = np.all(np.isfinite(solution), axis=-1)
        K, ok = intrinsics_from_conic(unvech(np.where(found[:, None], solution, 1.0)[..., :6]))
        take = judged & ok & found
        starts[take, slot] = K[take]
    back = K_N if normalized else np.eye(3)
    return np.asarray(back @ starts, dtype=np.float64)


def _trial_of(lin: LinearResult, t: int) -> LinearResult:
    """Trial t of a batched linear step (T = 1)."""
    values: dict[str, Any] = {}
    for field in dataclasses.fields(lin):
        value = getattr(lin, field.name)
        values[field.name] = (value[t],) if field.name == "start" else None if value is None else value[t : t + 1]
    return LinearResult(**values)


def _stacked(results: list[LinearResult]) -> LinearResult:
    """One batched linear step of the trials' results (T = 1 each)."""
    values: dict[str, Any] = {}
    for field in dataclasses.fields(results[0]):
        parts = [getattr(r, field.name) for r in results]
        if field.name == "start":
            values[field.name] = tuple(p[0] for p in parts)
        elif any(p is None for p in parts):
            values[field.name] = None
        else:
            values[field.name] = np.concatenate(parts, axis=0)
    return LinearResult(**values)


def _with_priors(
    route: LinearRoute, method: str, priors: Priors, size: tuple[float, float], K_N: NDArray[np.float64],
    normalized: bool,
) -> LinearRoute:
    """The route with its linear step replaced by the step with the priors
    (:func:`selfcal.images._priors.prior_linear`), trial by trial."""
    frame = K_N if normalized else np.eye(3)
    K0 = prior_frame(priors, size)
    T = route.linear.K.shape[0]
    results = [
        prior_linear(
            method, priors, K0, frame,
            F=None if route.F is None else route.F[t], e=None if route.e is None else route.e[t],
            P=None if route.P is None else route.P[t], inconsistency=float(route.inconsistency[t]),
            linear=_trial_of(route.linear, t),
        )
        for t in range(T)
    ]
    return dataclasses.replace(route, linear=_stacked(results))


def _bundled(
    arr: NDArray[np.float64],
    method: str,
    noise: float | None,
    image_size: tuple[float, float] | None,
    normalized: bool,
    priors: Priors | None = None,
) -> ImageCalibration:
    """:func:`calibrate_images` with ``bundle=True``: the linear step (no covariance) starts
    the bundle adjustment of every trial (from each of its candidates, :func:`_bundle_starts`,
    the one of least reprojection error kept)."""
    batch = arr.shape[:-3]
    n, N = arr.shape[-3:-1]
    flat = arr.reshape((-1, n, N, 2))
    T = flat.shape[0]
    size = _image_size(arr, image_size)
    K_N = normalizing_intrinsics(*size)
    route = linear_route(flat, method, K_N, normalized)
    if priors is not None:
        route = _with_priors(route, method, priors, size, K_N, normalized)
    lin = route.linear
    starts = _bundle_starts(route, K_N, normalized)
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
        covariance, std, jacobian = _propagated(jac, noise, batch)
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


def _bundled_tracks(
    x: NDArray[np.float64], tracks: TracksRoute, lin: LinearResult, K_N: NDArray[np.float64],
    normalized: bool, size: tuple[float, float], priors: Priors | None, threshold: float,
) -> tuple[BundleAdjustment, str, NDArray[np.bool_], str]:
    """The bundle adjustment of partial tracks from each candidate start (the linear step's
    conics, else the priors alone), each from the metric reconstruction of the inliers for its
    K; the valid one of least reprojection error, its start, the registered views and what it
    started from. Raises a ValueError naming the reasons when none is valid."""
    route = dataclasses.replace(tracks.route, linear=lin)
    starts = _bundle_starts(route, K_N, normalized)[0]
    candidates = [(K, f"linear {lin.start[0]}") for K in starts if np.all(np.isfinite(K))]
    origin = ""
    if not bool(lin.valid[0]):  # the linear step's candidates, if any, and the priors alone
        candidates += [(prior_intrinsics(priors, size, f), f"priors alone f={f:g}") for f in FOCAL_PRIORS]
        origin = "the priors alone (the linear step gave no K)"
    best: tuple[BundleAdjustment, str, NDArray[np.bool_]] | None = None
    reasons = []
    projective = tracks.reconstruction
    if projective is None:
        projective = track_reconstruction(x, tracks.geometry, K_N, threshold)
    for K, name in candidates:
        try:
            # the projective reconstruction's inliers, none rejected again: at a start K far
            # from the truth the metric cameras reproject badly, which says nothing of the matches
            rec = track_reconstruction(x, tracks.geometry, K, np.inf, metric=True, inliers=projective.use)
            views = rec.registered
            P = rec.P[views]
            X = rec.X
            with np.errstate(divide="ignore", invalid="ignore"):
                finite = np.abs(X[:, 3]) > 0
                points = np.where(finite[:, None], X[:, :3] / X[:, 3:4], np.nan)
            use = rec.use[views] & finite[None, :]
            start = reconstruction_in_gauge(P[:, :, :3], P[:, :, 3], points)
            fit = bundle_adjust(np.where(use[..., None], x[views], np.nan), K, start=start, priors=priors)
        except ValueError as error:
            reasons.append(str(error).removeprefix("x: "))
            continue
        if not fit.valid:
            reasons.append(fit.reason)
        elif best is None or fit.rms < best[0].rms:
            best = (fit, name, views)
    if best is not None and not best[1].startswith("priors"):
        origin = ""
    if best is None:
        raise ValueError("x: " + "; ".join(sorted(set(reasons))))
    return best[0], best[1], best[2], origin


def _calibrated_tracks(
    x: NDArray[np.float64], method: str, noise: float | None, image_size: Any, normalized: bool,
    bundle: bool, priors: Priors | None, threshold: float | None,
) -> ImageCalibration:
    """:func:`calibrate_images` on partial tracks with outliers (``robust``)."""
    n, N = x.shape[:2]
    size = _image_size(x, image_size)
    K_N = normalizing_intrinsics(*size)
    thr = inlier_threshold(size) if threshold is None else float(threshold)
    if not (np.isfinite(thr) and thr > 0):
        raise ValueError(f"threshold: expected a positive inlier threshold (px) but got {threshold!r}")
    geometry = pair_geometry(x, thr)
    tracks = tracks_route(x, method, K_N, normalized, thr, geometry)
    route = tracks.route
    if priors is not None:
        route = _with_priors(route, method, priors, size, K_N, normalized)
    lin = route.linear
    report = track_report(geometry, x, tracks.reconstruction, thr)
    projective = tracks.reconstruction
    if projective is None:
        projective = track_reconstruction(x, geometry, K_N, thr)
    inliers = (geometry, projective.use)
    reason = "" if bool(lin.valid[0]) else refusal(
        method, lin, float(route.inconsistency[0]), x, K_N, normalized, tracks=inliers
    )
    summary = {
        "threshold": report.threshold, "pairs": [dict(p, views=list(p["views"])) for p in report.pairs],
        "views": [dict(v) for v in report.views],
    }

    def refused(message: str, status: str) -> CalibrationRefused:
        nearest = None
        K_sol, definite = intrinsics_from_conic(unvech(np.nan_to_num(lin.solution[0, :6])))
        if bool(definite):
            nearest = nearest_family(x, K_N @ K_sol if normalized else K_sol, inliers)
        return CalibrationRefused(
            message, status=status, residual=float(lin.residual[0]), gap=float(lin.gap[0]),
            inconsistency=float(route.inconsistency[0]), start=str(lin.start[0]), nearest=nearest,
            tracks_summary=summary,
        )

    common = dict(
        method=method, refined=False, residual=lin.residual, inconsistency=route.inconsistency,
        gap=lin.gap, priors=() if priors is None else priors.names, tracks=report,
    )
    if bundle:
        try:
            fit, start, views, origin = _bundled_tracks(x, tracks, lin, K_N, normalized, size, priors, thr)
        except ValueError as error:
            told = str(error) if not reason else f"{reason}{PRIORS_ALONE}{str(error).removeprefix('x: ')}"
            raise refused(told, "bundle") from None
        covariance = std = jacobian = None
        if noise is not None:
            jac = np.zeros((5, n, N, 2))
            jac[:, views] = ml_jacobian(fit).reshape(5, int(views.sum()), N, 2)
            covariance, std, jacobian = _propagated(jac.reshape(1, 5, -1), noise, ())
        told = reason if not origin else f"bundle adjustment from {origin}: {reason.removeprefix('x: ')}"
        return ImageCalibration(
            K=fit.K, params=fit.params, covariance=covariance, std=std, jacobian=jacobian,
            valid=np.array(True), bundled=True, status=np.array("ok"), start=np.array(start),
            reason=told, **common,  # type: ignore[arg-type]
        )
    if not bool(lin.valid[0]):
        raise refused(reason, str(lin.status[0]))
    K = K_N @ lin.K[0] if normalized else lin.K[0]
    params = np.array([K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]])
    covariance = std = jacobian = None
    if noise is not None:
        complete = not np.any(np.isnan(x)) and all(v["outliers"] == 0 for v in report.views)
        if not complete:
            raise ValueError(
                "sigma: the first-order covariance of the linear step is for complete tracks without"
                " outliers; use bundle=True for the maximum-likelihood covariance of partial tracks"
            )
        jac = parameters_jacobian(
            x, method, K_N, normalized=normalized, pairs=image_pairs(n, "all"),
            solution=lin.solution[0] if method == "kruppa" else None,
        ).jacobian
        covariance, std, jacobian = _propagated(jac[None], noise, ())
    return ImageCalibration(
        K=K, params=params, covariance=covariance, std=std, jacobian=jacobian, valid=np.array(True),
        status=np.array("ok"), start=np.array(lin.start[0]), reason="", **common,  # type: ignore[arg-type]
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
        return _calibrated_tracks(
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
    size = _image_size(arr, image_size)
    K_N = normalizing_intrinsics(*size)
    pairs = image_pairs(n, "all")
    route = linear_route(flat, method, K_N, normalized)
    if priors is not None:
        route = _with_priors(route, method, priors, size, K_N, normalized)
    lin, inconsistency = route.linear, route.inconsistency
    if batch == () and not lin.valid[0]:
        raise ValueError(refusal(method, lin, inconsistency[0], flat[0], K_N, normalized))
    K = lin.K
    if refine:
        K = K.copy()
        for t in np.flatnonzero(lin.valid):
            if method == "kruppa":
                assert route.F is not None and route.e is not None
                fit = refine_kruppa(route.F[t], route.e[t], lin.K[t])
            else:
                assert lin.omega is not None and route.P is not None
                fit = refine_quadric(route.P[t, 1:], lin.K[t], plane_from_dual_quadric(lin.omega[t]))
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
        covariance, std, jacobian = _propagated(jac, noise, batch)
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
