"""The result of a self-calibration from image points (:class:`ImageCalibration`) and the
steps that its routes on complete tracks (:mod:`selfcal.images._calibrate`) and on partial
tracks with outliers (:mod:`selfcal.images._calibrate_tracks`) share: the image size, the
first-order covariance of the intrinsics (Hartley and Zisserman, sec. 5.2), the starts of the
bundle adjustment and the linear step with priors.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._calibrate import intrinsics_from_conic
from selfcal._vech import unvech
from selfcal.images._linear import LinearResult
from selfcal.images._priors import (
    Priors,
    prior_frame,
    prior_linear,
)
from selfcal.images._route import (
    LinearRoute,
)
from selfcal.images._tracks import (
    TrackReport,
)

__all__ = [
    "IMAGE_METHODS",
    "MIN_IMAGES",
    "MIN_POINTS",
    "PRIORS_ALONE",
    "ImageCalibration",
    "bundle_starts",
    "image_size_of",
    "propagated_covariance",
    "with_priors",
]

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


def image_size_of(x: NDArray[np.float64], image_size: Any) -> tuple[float, float]:
    if image_size is None:
        return float(np.ceil(np.nanmax(x[..., 0]))), float(np.ceil(np.nanmax(x[..., 1])))
    try:
        width, height = (float(v) for v in image_size)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"image_size: expected (width, height) but got {image_size!r}") from exc
    return width, height


def propagated_covariance(
    jac: NDArray[np.float64], noise: float, batch: tuple[int, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Covariance ``noise^2 J J^T`` (..., 5, 5), its square-root diagonal and J, from the
    Jacobians (T, 5, 2 n N) of the flattened trials, reshaped to the leading axes ``batch``."""
    cov = noise**2 * (jac @ np.swapaxes(jac, -1, -2))
    covariance = cov.reshape(batch + (5, 5))
    std = np.sqrt(np.diagonal(covariance, axis1=-2, axis2=-1))
    return covariance, std, jac.reshape(batch + jac.shape[1:])


def bundle_starts(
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


def with_priors(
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
