"""Self-calibration from partial tracks with outliers (NaN where a point is unseen): RANSAC F
per pair, the incremental projective reconstruction of the inliers (:mod:`selfcal.images._tracks`),
the linear step of the chosen route and, with ``bundle=True``, the metric bundle adjustment of
the inliers from each candidate start (Hartley and Zisserman, sec. 11.6 and 18.1); the route of
:func:`selfcal.calibrate_images` for such tracks.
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
    reconstruction_in_gauge,
)
from selfcal.images._bundle_covariance import ml_jacobian
from selfcal.images._calibration import (
    PRIORS_ALONE,
    ImageCalibration,
    bundle_starts,
    image_size_of,
    propagated_covariance,
    with_priors,
)
from selfcal.images._covariance import parameters_jacobian
from selfcal.images._linear import FOCAL_PRIORS, LinearResult
from selfcal.images._priors import (
    Priors,
    prior_intrinsics,
)
from selfcal.images._reconstruct import (
    normalizing_intrinsics,
)
from selfcal.images._route import (
    CalibrationRefused,
    TracksRoute,
    nearest_family,
    refusal,
    tracks_route,
)
from selfcal.images._tracks import (
    inlier_threshold,
    pair_geometry,
    track_reconstruction,
    track_report,
)

__all__ = ["calibrated_tracks"]


def _bundled_tracks(
    x: NDArray[np.float64], tracks: TracksRoute, lin: LinearResult, K_N: NDArray[np.float64],
    normalized: bool, size: tuple[float, float], priors: Priors | None, threshold: float,
) -> tuple[BundleAdjustment, str, NDArray[np.bool_], str]:
    """The bundle adjustment of partial tracks from each candidate start (the linear step's
    conics, else the priors alone), each from the metric reconstruction of the inliers for its
    K; the valid one of least reprojection error, its start, the registered views and what it
    started from. Raises a ValueError naming the reasons when none is valid."""
    route = dataclasses.replace(tracks.route, linear=lin)
    starts = bundle_starts(route, K_N, normalized)[0]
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


def calibrated_tracks(
    x: NDArray[np.float64], method: str, noise: float | None, image_size: Any, normalized: bool,
    bundle: bool, priors: Priors | None, threshold: float | None,
) -> ImageCalibration:
    """:func:`calibrate_images` on partial tracks with outliers (``robust``)."""
    n, N = x.shape[:2]
    size = image_size_of(x, image_size)
    K_N = normalizing_intrinsics(*size)
    thr = inlier_threshold(size) if threshold is None else float(threshold)
    if not (np.isfinite(thr) and thr > 0):
        raise ValueError(f"threshold: expected a positive inlier threshold (px) but got {threshold!r}")
    geometry = pair_geometry(x, thr)
    tracks = tracks_route(x, method, K_N, normalized, thr, geometry)
    route = tracks.route
    if priors is not None:
        route = with_priors(route, method, priors, size, K_N, normalized)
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

    # one capture: 0-d arrays, as the complete-tracks route gives for one capture
    common = dict(
        method=method, refined=False, residual=np.asarray(lin.residual[0]),
        inconsistency=np.asarray(route.inconsistency[0]), gap=np.asarray(lin.gap[0]),
        priors=() if priors is None else priors.names, tracks=report,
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
            covariance, std, jacobian = propagated_covariance(jac.reshape(1, 5, -1), noise, ())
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
        covariance, std, jacobian = propagated_covariance(jac[None], noise, ())
    return ImageCalibration(
        K=K, params=params, covariance=covariance, std=std, jacobian=jacobian, valid=np.array(True),
        status=np.array("ok"), start=np.array(lin.start[0]), reason="", **common,  # type: ignore[arg-type]
    )
