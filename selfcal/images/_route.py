"""One image route up to its linear step: the two-view geometry or the projective
reconstruction of the points, the linear Kruppa (paper eq. (1), (2)) or dual-quadric (eq. (3),
(4)) step with its scales estimated (:mod:`selfcal.images._linear`), the data's inconsistency
it is judged against, and the one-line reason a trial has no K.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from selfcal._calibrate import intrinsics_from_conic
from selfcal._geometry import homogeneous
from selfcal._motions import nearest_motion
from selfcal._simulate import image_pairs
from selfcal._vech import unvech
from selfcal.images._linear import (
    NEAR_CRITICAL_MARGIN,
    RESIDUAL_NOISE_FACTOR,
    LinearResult,
    kruppa_linear,
)
from selfcal.images._metric import calibrated_points, metric_reconstruction
from selfcal.images._priors import MIN_FOCAL
from selfcal.images._quadric import quadric_linear
from selfcal.images._reconstruct import projective_reconstruction, resection_inconsistency
from selfcal.images._tracks import (
    PairGeometry,
    TrackReconstruction,
    pair_geometry,
    relative_motion,
    track_reconstruction,
    view_inconsistency,
)
from selfcal.images._twoview import (
    epipolar_inconsistency,
    epipole_from_fundamental,
    fundamental_from_points,
)

__all__ = [
    "CalibrationRefused",
    "LinearRoute",
    "TracksRoute",
    "epipolar_rms",
    "linear_route",
    "nearest_family",
    "refusal",
    "resection_rms",
    "tracks_route",
]


@dataclass(frozen=True)
class LinearRoute:
    """A route's linear step on T trials and what it was computed from.

    Attributes
    ----------
    linear : LinearResult
        The step (route's frame).
    inconsistency : ndarray (T,)
        The data's inconsistency it was judged against.
    F, e : ndarray (T, m, 3, 3), (T, m, 3) or None
        Kruppa: the pairs' F and epipoles in the route's frame.
    P : ndarray (T, n, 3, 4) or None
        Dual quadric: the reconstruction's cameras in the route's frame.
    """

    linear: LinearResult
    inconsistency: NDArray[np.float64]
    F: NDArray[np.float64] | None = None
    e: NDArray[np.float64] | None = None
    P: NDArray[np.float64] | None = None


def _in_frame(x: NDArray[np.float64], K_N: NDArray[np.float64], normalized: bool) -> NDArray[np.float64]:
    """Pixels x (..., 2) in ``K_N^-1`` coordinates where the route is normalised."""
    return calibrated_points(x, K_N) if normalized else x


def linear_route(
    flat: NDArray[np.float64], method: str, K_N: NDArray[np.float64], normalized: bool
) -> LinearRoute:
    """The linear step of ``method`` on pixels (T, n, N, 2), in ``K_N^-1`` coordinates or in
    pixels (:func:`selfcal.calibrate_images`)."""
    frame = np.eye(3) if normalized else K_N
    if method == "kruppa":
        pairs = image_pairs(flat.shape[-3], "all")
        i = [p[0] - 1 for p in pairs]
        j = [p[1] - 1 for p in pairs]
        inconsistency = epipolar_rms(flat)
        # F from the points in the route's frame: K_N^T F K_N of a pixel F would scale the
        # rounding of its small entries (eps relative to its largest) by (w + h)^2
        F = fundamental_from_points(*(_in_frame(flat, K_N, normalized)[:, k] for k in (i, j)))
        e = epipole_from_fundamental(F)
        return LinearRoute(kruppa_linear(F, e, frame, inconsistency=inconsistency), inconsistency, F=F, e=e)
    F12 = fundamental_from_points(flat[:, 0], flat[:, 1])
    P_N, P_pix, X = projective_reconstruction(F12, flat, K_N)
    P = P_N if normalized else P_pix
    inconsistency = resection_rms(flat, X, K_N)
    lin = quadric_linear(P, frame, inconsistency=inconsistency, rank3=method == "quadric_rank3")
    return LinearRoute(lin, inconsistency, P=P)


#: What each method's scale-free equations are about, for the messages.
_UNKNOWN = {"kruppa": "conic", "quadric": "dual quadric", "quadric_rank3": "dual quadric"}


def nearest_family(
    x: NDArray[np.float64], K: NDArray[np.float64], tracks: tuple[PairGeometry, NDArray[np.bool_]] | None = None
) -> dict[str, object] | None:
    """:func:`selfcal._motions.nearest_motion` of the motion reconstructed with K (None where
    it cannot be reconstructed); ``tracks`` as for :func:`refusal`."""
    try:
        if tracks is None:
            motion = metric_reconstruction(x, K)
            R, t = motion.R[1:], motion.t[1:]
        else:
            R, t = relative_motion(
                track_reconstruction(x, tracks[0], K, np.inf, metric=True, inliers=tracks[1])
            )
    except ValueError:
        return None
    return dict(nearest_motion(R, t))


def _nearest_family(x: NDArray[np.float64], K: NDArray[np.float64], tracks: tuple[PairGeometry, NDArray[np.bool_]] | None = None) -> str:
    """The nearest critical family of the motion reconstructed with K (:func:`selfcal.
    _motions.nearest_motion`), as text; K may be off on a critical capture, which moves the
    motion only within the family's own ambiguity. ``tracks``: the pairs' robust geometry and
    the observations to use (a projective reconstruction's inliers) of partial tracks (the motion of :func:`selfcal.images._tracks.
    track_reconstruction`)."""
    try:
        if tracks is None:
            motion = metric_reconstruction(x, K)
            R, t = motion.R[1:], motion.t[1:]
        else:
            R, t = relative_motion(
                track_reconstruction(x, tracks[0], K, np.inf, metric=True, inliers=tracks[1])
            )
    except ValueError as error:
        return f"the motion could not be reconstructed ({error})"
    nearest = nearest_motion(R, t)
    return f"nearest motion family {nearest['motion'].replace('_', ' ')} (departure {nearest['departure']:.2g} rad)"


def _focal(solution: NDArray[np.float64], K_N: NDArray[np.float64], normalized: bool) -> float:
    """fx (px) of a solution's conic (its first six entries), NaN where it is not definite."""
    K, ok = intrinsics_from_conic(unvech(solution[:6]))
    return float((K_N @ K if normalized else K)[0, 0]) if bool(ok) else float("nan")


def refusal(
    method: str, lin: LinearResult, inconsistency: float, x: NDArray[np.float64],
    K_N: NDArray[np.float64], normalized: bool, tracks: tuple[PairGeometry, NDArray[np.bool_]] | None = None,
) -> str:
    """The one-line reason that one trial has no K (``tracks`` as for the nearest family)."""
    status = str(lin.status[0])
    what = _UNKNOWN[method]
    if status in ("critical", "near-critical"):
        K, ok = intrinsics_from_conic(unvech(lin.solution[0, :6]))
        K_pixels = (K_N @ K if normalized else K) if bool(ok) else K_N
        family = _nearest_family(x, K_pixels, tracks)
        if status == "critical":
            return (
                f"x: the capture is critical for the scale-free {method} equations: their"
                f" solutions form a family of dimension {int(lin.family[0])} (gap"
                f" {lin.gap[0]:.1e}), so K is not determined; {family}"
            )
        return (
            f"x: the capture is near-critical for the scale-free {method} equations: the gap"
            f" {lin.gap[0]:.1e} that separates their solution from a family is within"
            f" {NEAR_CRITICAL_MARGIN:g}x the data's inconsistency {inconsistency:.1e}, so the"
            f" noise can make it critical; {family}"
        )
    if status == "ambiguous":
        kept = _focal(lin.solution[0], K_N, normalized)
        rival = _focal(lin.rival[0], K_N, normalized)
        other = f" (fx {kept:.4g} px and {rival:.4g} px)" if np.isfinite(kept + rival) else ""
        return (
            f"x: two {what}s fit the {method} equations within the data's noise: residuals"
            f" {lin.residual[0]:.3e} and {lin.rival_residual[0]:.3e}{other}; the images cannot"
            " tell them apart"
        )
    if status == "not converged":
        return (
            f"x: the scale-free {method} equations did not converge from any start (residual"
            f" {lin.residual[0]:.1e} after {int(lin.iterations[0])} iterations)"
        )
    if status == "inconsistent":
        return (
            f"x: no {what} fits the {method} equations within the data's noise: the best"
            f" residual {lin.residual[0]:.1e} exceeds {RESIDUAL_NOISE_FACTOR:g}x the"
            f" inconsistency {inconsistency:.1e} (outliers, or images the model does not"
            " describe)"
        )
    if lin.start[0].startswith("priors"):
        K, ok = intrinsics_from_conic(unvech(lin.solution[0, :6]))
        focal = f" (focal length {float((K_N @ K if normalized else K)[0, 0]):.4g} px)" if bool(ok) else ""
        return (
            f"x: the {method} equations with the priors have no camera's solution: the best{focal} is"
            f" below {MIN_FOCAL:g} (w + h), the point conic of the principal point that solves them"
            " when the optical axes (nearly) meet"
        )
    return (
        f"x: the linear {method} step gave no positive definite conic at the estimated scales"
        f" (residual {lin.residual[0]:.1e}): noise too large for this capture"
    )


def _rms(ratios: NDArray[np.float64]) -> NDArray[np.float64]:
    """Root mean square over the last axis: the data's inconsistency from the per-pair (or
    per-camera) relative perturbations, the size they give a stack of unit-scaled equations."""
    return np.asarray(np.sqrt(np.mean(ratios**2, axis=-1)), dtype=np.float64)


def epipolar_rms(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The Kruppa route's data inconsistency (T,) for pixels x (T, n, N, 2): the root mean
    square over every pair of :func:`selfcal.images.epipolar_inconsistency`."""
    pairs = image_pairs(x.shape[-3], "all")
    i = [p[0] - 1 for p in pairs]
    j = [p[1] - 1 for p in pairs]
    return _rms(epipolar_inconsistency(x[:, i], x[:, j]))


def resection_rms(
    x: NDArray[np.float64], X: NDArray[np.float64], K_N: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The dual-quadric route's data inconsistency (T,) for pixels x (T, n, N, 2) and the
    reconstruction's points X (T, N, 4) (normalised coordinates of K_N, as
    :func:`selfcal.images.projective_reconstruction` returns them): the root mean square over
    cameras 2..n of :func:`selfcal.images.resection_inconsistency`."""
    x_N = (homogeneous(x[:, 1:]) @ np.linalg.inv(K_N).T)[..., :2]
    X_views = np.broadcast_to(X[:, None], x_N.shape[:2] + X.shape[1:])
    return _rms(resection_inconsistency(X_views, x_N))


class CalibrationRefused(ValueError):
    """A capture of partial tracks without a K, with what the linear step found (the message
    is the one-line reason of :func:`refusal`)."""

    def __init__(
        self, message: str, *, status: str, residual: float, gap: float, inconsistency: float, start: str,
        nearest: dict[str, object] | None, tracks_summary: dict[str, object] | None,
    ) -> None:
        super().__init__(message)
        self.status = status
        self.residual = residual
        self.gap = gap
        self.inconsistency = inconsistency
        self.start = start
        self.nearest = nearest
        self.tracks_summary = tracks_summary


@dataclass(frozen=True)
class TracksRoute:
    """A route's linear step on one capture of partial tracks with outliers.

    Attributes
    ----------
    route : LinearRoute
        The step on the inliers (T = 1; the quadric's cameras are the registered views').
    geometry : PairGeometry
        The pairs' robust F.
    reconstruction : TrackReconstruction or None
        The projective reconstruction (dual-quadric routes).
    """

    route: LinearRoute
    geometry: PairGeometry
    reconstruction: TrackReconstruction | None


def _pairs_text(geometry: PairGeometry) -> str:
    missing = [f"({i + 1}, {j + 1}): {r}" for (i, j), r in zip(geometry.pairs, geometry.reason, strict=True) if r]
    return "; ".join(missing) if missing else "none"


def tracks_route(
    x: NDArray[np.float64], method: str, K_N: NDArray[np.float64], normalized: bool, threshold: float,
    geometry: PairGeometry | None = None,
) -> TracksRoute:
    """The linear step of ``method`` on the partial tracks x (n, N, 2) (NaN where unseen): every
    pair's F by RANSAC on the points both images see, refitted on its inliers
    (:func:`selfcal.images._tracks.pair_geometry`); Kruppa from the pairs that carry an
    equation, judged against the root mean square of their inliers' ``sigma_9 / sigma_8``; the
    dual quadric from the incremental reconstruction of the inliers
    (:func:`selfcal.images._tracks.track_reconstruction`), judged against its views'
    resection inconsistency. Raises a ValueError when the pairs or views are too few."""
    geometry = pair_geometry(x, threshold) if geometry is None else geometry
    frame = np.eye(3) if normalized else K_N
    if method == "kruppa":
        used = geometry.used
        if int(used.sum()) < 3:
            raise ValueError(
                f"x: expected at least 3 pairs of images with 8 consistent common points (the Kruppa"
                f" equations of 2 per pair for 5 intrinsics) but {int(used.sum())} have them (pairs"
                f" without: {_pairs_text(geometry)})"
            )
        F = geometry.F[used]
        if normalized:  # the inliers' F refitted in the route's frame (as linear_route)
            y = calibrated_points(x, K_N)
            F = np.stack([
                fundamental_from_points(y[a, inliers], y[b, inliers])
                for (a, b), inliers in zip(geometry.pairs[used], geometry.inliers[used], strict=True)
            ])
        e = epipole_from_fundamental(F)
        inconsistency = _rms(geometry.inconsistency[used])[None]
        lin = kruppa_linear(F[None], e[None], frame, inconsistency=inconsistency)
        route = LinearRoute(lin, inconsistency, F=F[None], e=e[None])
        return TracksRoute(route, geometry, None)
    rec = track_reconstruction(x, geometry, K_N, threshold)
    y = (homogeneous(np.nan_to_num(x)) @ np.linalg.inv(K_N).T)[..., :2]
    ratios = view_inconsistency(rec, y)[rec.registered][1:]
    inconsistency = _rms(ratios[np.isfinite(ratios)])[None]
    P_N = rec.P[rec.registered]
    T = np.eye(4)
    T[:3, :3] = np.linalg.inv(K_N)
    P_pix = K_N @ P_N @ T
    P_pix = P_pix / np.linalg.norm(P_pix, axis=(-2, -1), keepdims=True)
    P_pix[0] = np.eye(3, 4)
    P = P_N if normalized else P_pix
    lin = quadric_linear(P[None], frame, inconsistency=inconsistency, rank3=method == "quadric_rank3")
    return TracksRoute(LinearRoute(lin, inconsistency, P=P[None]), geometry, rec)
