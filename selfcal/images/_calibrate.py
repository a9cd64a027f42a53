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

from selfcal._calibrate import calibrate_quadric
from selfcal._simulate import image_pairs
from selfcal._vech import vech
from selfcal.images._bundle import bundle_adjust, bundle_adjust_batch, ml_jacobian
from selfcal.images._covariance import parameters_jacobian
from selfcal.images._linear import (
    kruppa_linear,
    plane_from_dual_quadric,
    quadric_linear,
    refine_kruppa,
    refine_quadric,
)
from selfcal.images._reconstruct import normalizing_intrinsics, projective_reconstruction
from selfcal.images._twoview import epipole_from_fundamental, fundamental_from_points

__all__ = ["IMAGE_METHODS", "ImageCalibration", "calibrate_images"]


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
        The linear step gave a positive definite conic (and, with ``sigma``, the chain was
        differentiable: no critical configuration). K, params and the covariance are NaN
        where it is False.
    method : str
        The route of the linear step.
    refined : bool
        The nonlinear refinement of the linear route was run.
    bundled : bool
        K, params and the covariance are those of the maximum-likelihood bundle adjustment
        started from the linear step (``bundle=True``); ``valid`` is then also False where it
        did not converge or K is not determined.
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
        return float(np.ceil(np.max(x[..., 0]))), float(np.ceil(np.max(x[..., 1])))
    try:
        width, height = (float(v) for v in image_size)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"image_size: expected (width, height) but got {image_size!r}") from exc
    return width, height


def _rank3_from_final_matrix(lin: Any) -> Any:
    """The dual-quadric result with K from the final B(s') of the alternation solved by
    :func:`selfcal.calibrate_quadric` with ``enforce_rank3=True``: where B's null space is
    two-dimensional (a fixating capture), the rank-3 constraint det Omega*(lambda) = 0 picks the
    solution; elsewhere K is that of B's null vector. A null space of dimension >= 3, or two
    rank-3 solutions, raises the ValueError naming the null-space dimension."""
    K, ok = calibrate_quadric(lin.matrix, enforce_rank3=True, return_valid=True)
    K = np.where(ok[..., None, None], K, np.nan)
    return dataclasses.replace(lin, K=K, valid=np.asarray(ok, dtype=bool))


def _propagated(
    jac: NDArray[np.float64], noise: float, batch: tuple[int, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Covariance ``noise^2 J J^T`` (..., 5, 5), its square-root diagonal and J, from the
    Jacobians (T, 5, 2 n N) of the flattened trials, reshaped to the leading axes ``batch``."""
    cov = noise**2 * (jac @ np.swapaxes(jac, -1, -2))
    covariance = cov.reshape(batch + (5, 5))
    std = np.sqrt(np.diagonal(covariance, axis1=-2, axis2=-1))
    return covariance, std, jac.reshape(batch + jac.shape[1:])


def _bundled(
    arr: NDArray[np.float64],
    method: str,
    noise: float | None,
    image_size: tuple[float, float] | None,
    normalized: bool,
) -> ImageCalibration:
    """:func:`calibrate_images` with ``bundle=True``: the linear step (no covariance) starts
    the bundle adjustment of every trial."""
    start = calibrate_images(arr, method, image_size=image_size, normalized=normalized)
    batch = arr.shape[:-3]
    n, N = arr.shape[-3:-1]
    flat = arr.reshape((-1, n, N, 2))
    K_start = start.K.reshape((-1, 3, 3))
    valid = start.valid.reshape(-1).copy()
    T = flat.shape[0]
    K = np.full((T, 3, 3), np.nan)
    params = np.full((T, 5), np.nan)
    jac = np.full((T, 5, 2 * n * N), np.nan)
    started = np.flatnonzero(valid)
    if batch == ():
        fits = [bundle_adjust(flat[t], K_start[t]) for t in started]
    else:
        # the draws adjusted at once; a draw whose start fails comes back not valid
        fits = bundle_adjust_batch(flat[started], K_start[started]) if started.size else []
    for t, fit in zip(started, fits, strict=True):
        if not fit.valid:
            if batch == ():
                raise ValueError(f"x: {fit.reason}")
            valid[t] = False
            continue
        K[t], params[t] = fit.K, fit.params
        if noise is not None:
            jac[t] = ml_jacobian(fit)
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
        ``"quadric_rank3"``: the same reconstruction and alternation, then the final B(s')
        solved with the rank-3 constraint (:func:`selfcal.calibrate_quadric` with
        ``enforce_rank3=True``), which resolves the two-dimensional null space of a fixating
        capture; no refinement. Its covariance is that of the final B(s')'s null vector where
        that null space is one-dimensional; a two-dimensional one (the rank-3 root of a
        fixating capture) is critical and raises.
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

    Returns
    -------
    ImageCalibration
        ``K`` (..., 3, 3), ``params`` (..., 5) = ``(fx, fy, skew, u0, v0)``, ``covariance``
        (..., 5, 5) = ``sigma^2 J J^T`` and ``std`` (..., 5), or None without ``sigma``.

    Raises
    ------
    ValueError
        Non-finite points, fewer than 8 points or 3 images, a wrong shape, ``sigma < 0``, an
        unknown method, a conic that is not positive definite (unbatched input), or a critical
        configuration (the final coefficient matrix has a null space of dimension >= 2);
        ``bundle`` with ``refine``; with ``bundle`` and unbatched input, a bundle adjustment
        that did not converge or does not determine K (its reason in the message).
    """
    if method not in IMAGE_METHODS:
        raise ValueError(f"method: expected one of {IMAGE_METHODS} but got {method!r}")
    arr = _validated_points(x)
    noise = _validated_sigma(sigma)
    if bundle and refine:
        raise ValueError(
            "refine: the bundle adjustment replaces the refinement of the linear route; use"
            " bundle=True with refine=False"
        )
    if bundle:
        return _bundled(arr, method, noise, image_size, normalized)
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
    K_N = normalizing_intrinsics(*_image_size(arr, image_size))
    frame = np.eye(3) if normalized else K_N
    pairs = image_pairs(n, "all")
    if method == "kruppa":
        i = [p[0] - 1 for p in pairs]
        j = [p[1] - 1 for p in pairs]
        F = fundamental_from_points(flat[:, i], flat[:, j])
        e = epipole_from_fundamental(F)
        if normalized:
            F = K_N.T @ F @ K_N
            e = np.asarray(np.linalg.solve(K_N, e[..., None])[..., 0], dtype=np.float64)
        lin = kruppa_linear(F, e, frame @ frame.T)
    else:
        F12 = fundamental_from_points(flat[:, 0], flat[:, 1])
        P_N, P_pix, _ = projective_reconstruction(F12, flat, K_N)
        P = P_N if normalized else P_pix
        lin = quadric_linear(P, frame)
        if method == "quadric_rank3":
            lin = _rank3_from_final_matrix(lin)
    if batch == () and not lin.valid[0]:
        raise ValueError(
            f"x: the linear {method} step gave no positive definite conic (a degenerate or too"
            " noisy configuration)"
        )
    K = lin.K
    if refine:
        K = K.copy()
        for t in range(T):
            start = lin.K[t] if lin.valid[t] else frame
            if method == "kruppa":
                fit = refine_kruppa(F[t], e[t], start)
            else:
                assert lin.omega is not None
                b = plane_from_dual_quadric(lin.omega[t]) if lin.valid[t] else np.zeros(3)
                fit = refine_quadric(P[t, 1:], start, b)
            K[t] = fit.K if fit.valid else np.nan
    if normalized:
        K = K_N @ K
    params = np.stack([K[:, 0, 0], K[:, 1, 1], K[:, 0, 1], K[:, 0, 2], K[:, 1, 2]], axis=-1)
    covariance = std = jacobian = None
    valid = lin.valid.copy()
    if noise is not None:
        jac = np.full((T, 5, 2 * n * N), np.nan)
        for t in range(T):
            if not valid[t]:
                continue
            start = None
            if method == "kruppa":
                start = vech(lin.K[t] @ lin.K[t].T)
            try:
                jac[t] = parameters_jacobian(
                    flat[t], method, K_N, normalized=normalized, pairs=pairs, start=start
                ).jacobian
            except ValueError:
                if batch == ():
                    raise
                valid[t] = False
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
    )
