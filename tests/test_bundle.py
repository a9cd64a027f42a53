"""The metric bundle adjustment (selfcal/_bundle.py) and ``calibrate_images(..., bundle=True)``:
the analytic Jacobian and its gauge, the true K from noise-free images, the invariance of the
maximum-likelihood covariance (against the linear steps' covariance, which is not invariant),
the first-order derivative of the estimate, the covariance against Monte Carlo, and bad input."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import selfcal
from selfcal import _bundle as ba
from selfcal._metric import MetricReconstruction
from selfcal._validation import EPS
from selfcal.audit._covariance import RATIO_BAND
from selfcal.audit._covariance_report import ratio_record
from selfcal.beyond._scene import (
    OTHER_RIG,
    PAPER_RIG,
    RigConfig,
    pixels_with_noise,
    scene_from_config,
)

#: Central differences of the residuals with a step moving every pixel by ~h = 1e-4 px (the
#: direction scaled by the Jacobian's column norms): truncation ~h^2 times the relative
#: curvature of a projection (~1/depth^2 and the rotation's second order, O(1) here), rounding
#: ~eps max|x| / h ~ 1e-9 relative; 1e-6 leaves margin for both (measured 6.5e-10). A wrong
#: column errs by O(1).
RESIDUAL_FD_REL_TOL = 1e-6
RESIDUAL_H = 1e-4

#: ``J_free @ N`` for the analytic similarity directions: each entry is a sum of a few products
#: of O(||J|| ||N||) terms that cancel exactly, so rounding ~ a few eps relative; 1e3 eps.
NULL_SPACE_REL_TOL = 1e3 * EPS

#: Noise-free images: after the bundle's last (undamped) step the estimate is within ~10 eps
#: kappa max|x| of the minimum (selfcal._bundle.STEP_FLOOR_FACTOR), kappa ~1e3 here: ~2e-12 of
#: fx. Measured <= 3e-15 (both rigs, both starts). 1e-11 relative to fx.
EXACT_REL_TOL = 1e-11

#: The ML covariance from different starts, image normalisations and start routes: the same
#: minimum (to the stop floor, ~1e-12 relative) and an estimable block, so only rounding of
#: the SVD of the scaled Jacobian (~kappa eps, kappa ~1e3) differs; 1e-9 relative (Frobenius).
#: Measured <= 2.4e-13.
INVARIANCE_REL_TOL = 1e-9
assert INVARIANCE_REL_TOL > 1e4 * EPS

#: The linear steps' covariance moves by more than this under a change of image normalisation
#: (measured in tests/test_covariance.py: 21-33 % at zero noise).
LINEAR_FRAME_EFFECT = 0.05

#: Two gauge fixings of the same estimable block: the fixed gauge's column-scaled SVD (rounding
#: ~kappa_scaled eps) against the Moore-Penrose pseudo-inverse of the unscaled full J^T J
#: (rounding ~kappa_unscaled eps, kappa_unscaled ~1e6 with columns from ~0.3 px (fx) to ~1e3 px
#: (rotations)); 1e-8 relative. Measured 2.2e-12 (OTHER_RIG), 1.1e-11 (PAPER_RIG).
GAUGE_REL_TOL = 1e-8

#: ``sigma^2 jac jac^T`` against ``sigma^2 [(J^T J)^+]_KK``: the same SVD factors multiplied in
#: two orders, ~P eps relative with P ~ 180 parameters; 1e-12.
PRODUCT_REL_TOL = 1e-12

#: ``d params / d x`` of the ML estimate at zero noise against central differences of the whole
#: bundle adjustment with h = 1e-2 px: truncation ~h^2 times the relative curvature (~1e-4),
#: rounding ~(estimate floor ~1e-10 px) / h = 1e-8 relative to derivatives of order 1; 1e-5.
#: Measured 7.5e-7.
ESTIMATE_FD_REL_TOL = 1e-5
ESTIMATE_H = 1e-2

#: Monte Carlo draws of the fast check; the thorough one takes 1000.
MC_DRAWS = 200
MC_DRAWS_THOROUGH = 1000
SIGMA = 0.5
SEED = 3


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@cache
def _images(rig: RigConfig, sigma: float) -> np.ndarray:
    return pixels_with_noise(scene_from_config(rig, 4, SEED), sigma, SEED)


def _true_params(rig: RigConfig) -> np.ndarray:
    K = np.asarray(rig.K)
    return np.array([K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]])


def _size(rig: RigConfig) -> tuple[int, int]:
    return rig.width, rig.height


@cache
def _fit(rig: RigConfig, sigma: float, trial: int) -> ba.BundleAdjustment:
    x = _images(rig, sigma)[trial]
    fit = ba.bundle_adjust(x, np.asarray(rig.K))
    assert fit.valid, fit.reason
    return fit


def _free_update(
    params: np.ndarray, rec: MetricReconstruction, step: np.ndarray
) -> tuple[np.ndarray, MetricReconstruction]:
    """A step of the ``gauge="free"`` columns: every camera moves."""
    n, N = rec.R.shape[0], rec.X.shape[0]
    R, t = rec.R.copy(), rec.t.copy()
    for k in range(n):
        col = 5 + 6 * k
        R[k] = ba._rotation_from_vector(step[col : col + 3]) @ R[k]
        t[k] = t[k] + step[col + 3 : col + 6]
    X = rec.X + step[5 + 6 * n :].reshape(N, 3)
    return params + step[:5], MetricReconstruction(R=R, t=t, X=X)


@settings(max_examples=5, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["fixed", "free"]), st.sampled_from([0, 2]))
def test_residual_jacobian_matches_central_differences(seed: int, gauge: str, trial: int) -> None:
    fit = _fit(OTHER_RIG, SIGMA, trial)
    x = _images(OTHER_RIG, SIGMA)[trial]
    J = ba.reprojection_jacobian(fit.params, fit.reconstruction, gauge=gauge)
    direction = np.random.default_rng(seed).normal(size=J.shape[1]) / np.linalg.norm(J, axis=0)
    update = ba._updated if gauge == "fixed" else _free_update

    def residuals(h: float) -> np.ndarray:
        params, rec = update(fit.params, fit.reconstruction, h * direction)
        return ba.reprojection_residuals(params, rec, x)

    fd = (residuals(RESIDUAL_H) - residuals(-RESIDUAL_H)) / (2 * RESIDUAL_H)
    assert _rel(J @ direction, fd) < RESIDUAL_FD_REL_TOL


def test_the_gauge_is_the_similarity() -> None:
    """The full Jacobian annihilates the seven similarity directions, and no other: the fixed
    gauge's Jacobian (seven columns fewer) has full column rank."""
    fit = _fit(OTHER_RIG, SIGMA, 0)
    J = ba.reprojection_jacobian(fit.params, fit.reconstruction, gauge="free")
    N = ba.similarity_null_space(fit.reconstruction)
    assert np.linalg.norm(J @ N) < NULL_SPACE_REL_TOL * np.linalg.norm(J) * np.linalg.norm(N)
    fixed = ba.reprojection_jacobian(fit.params, fit.reconstruction)
    assert fixed.shape[1] == J.shape[1] - ba.GAUGE_DIMENSION
    S = np.linalg.svd(fixed / np.linalg.norm(fixed, axis=0), compute_uv=False)
    assert S[-1] > ba.SINGULAR_RTOL * S[0]


@pytest.mark.parametrize("rig", [OTHER_RIG, PAPER_RIG], ids=["other", "paper"])
@pytest.mark.parametrize("start", ["kruppa", "quadric", "perturbed"])
def test_noise_free_images_give_the_true_intrinsics(rig: RigConfig, start: str) -> None:
    x = _images(rig, 0.0)[0]
    truth = _true_params(rig)
    if start == "perturbed":
        K0 = np.asarray(rig.K) @ np.array([[1.06, 0.01, -0.03], [0, 0.95, 0.04], [0, 0, 1]])
        fit = ba.bundle_adjust(x, K0)
        assert fit.valid, fit.reason
        params = fit.params
    else:
        res = selfcal.calibrate_images(x, start, image_size=_size(rig), bundle=True)
        assert res.bundled and bool(res.valid)
        params = res.params
    assert np.max(np.abs(params - truth)) < EXACT_REL_TOL * truth[0]


def _ml_covariance(x: np.ndarray, method: str, **kw: object) -> np.ndarray:
    res = selfcal.calibrate_images(x, method, sigma=SIGMA, bundle=True, **kw)  # type: ignore[arg-type]
    assert res.covariance is not None and bool(res.valid)
    return res.covariance


def _linear_covariance(x: np.ndarray, method: str, **kw: object) -> np.ndarray:
    res = selfcal.calibrate_images(x, method, sigma=SIGMA, **kw)  # type: ignore[arg-type]
    assert res.covariance is not None and bool(res.valid)
    return res.covariance


@pytest.mark.parametrize(
    ("rig", "pixel_method"), [(OTHER_RIG, "quadric"), (PAPER_RIG, "kruppa")], ids=["other", "paper"]
)
def test_the_ml_covariance_is_gauge_invariant_and_the_linear_one_is_not(
    rig: RigConfig, pixel_method: str
) -> None:
    """On noisy images (0.5 px): the ML covariance of (fx, fy, skew, u0, v0) is the same, to
    rounding, (a) from the Kruppa and the dual-quadric start, (b) with the linear step in
    pixels instead of normalised coordinates, (c) for another image normalisation K_N, (d) from
    a perturbed K. Control on the same images: the linear steps' covariance moves by more than
    5 % under (b) and (c). (``pixel_method``: a route whose pixel-coordinate linear step has a
    definite conic and a fixed point on this trial.)"""
    x = _images(rig, SIGMA)[0]
    size = _size(rig)
    other_size = (1280, 960)
    base = _ml_covariance(x, "kruppa", image_size=size)
    variants = {
        "quadric start": _ml_covariance(x, "quadric", image_size=size),
        "pixel coordinates": _ml_covariance(x, pixel_method, image_size=size, normalized=False),
        "other K_N (kruppa)": _ml_covariance(x, "kruppa", image_size=other_size),
        "other K_N (quadric)": _ml_covariance(x, "quadric", image_size=other_size),
    }
    K0 = np.asarray(rig.K) @ np.array([[0.96, -0.01, 0.02], [0, 1.05, -0.03], [0, 0, 1]])
    perturbed = ba.bundle_adjust(x, K0)
    assert perturbed.valid, perturbed.reason
    variants["perturbed start"] = ba.ml_covariance(perturbed, SIGMA)
    changes = {name: _rel(cov, base) for name, cov in variants.items()}
    assert max(changes.values()) < INVARIANCE_REL_TOL, changes
    # control: the linear steps on the same images
    normalised = _linear_covariance(x, pixel_method, image_size=size)
    in_pixels = _linear_covariance(x, pixel_method, image_size=size, normalized=False)
    kruppa = _linear_covariance(x, "kruppa", image_size=size)
    other_KN = _linear_covariance(x, "kruppa", image_size=other_size)
    assert _rel(in_pixels, normalised) > LINEAR_FRAME_EFFECT
    assert _rel(other_KN, kruppa) > LINEAR_FRAME_EFFECT


@pytest.mark.parametrize("rig", [OTHER_RIG, PAPER_RIG], ids=["other", "paper"])
def test_the_ml_covariance_is_the_same_in_every_gauge(rig: RigConfig) -> None:
    """K is estimable: the K-block of the fixed gauge's inverse normal matrix equals that of the
    pseudo-inverse of the full J^T J; and sigma^2 jac jac^T (calibrate_images) is that block."""
    fit = _fit(rig, SIGMA, 0)
    fixed = ba.ml_covariance(fit, SIGMA)
    pinv = ba.ml_covariance(fit, SIGMA, gauge="pseudo-inverse")
    assert _rel(pinv, fixed) < GAUGE_REL_TOL
    jac = ba.ml_jacobian(fit)
    assert _rel(SIGMA**2 * jac @ jac.T, fixed) < PRODUCT_REL_TOL
    res = selfcal.calibrate_images(_images(rig, SIGMA)[0], "kruppa", sigma=SIGMA,
                                   image_size=_size(rig), bundle=True)
    assert res.jacobian is not None and res.covariance is not None and res.std is not None
    assert res.jacobian.shape == (5, _images(rig, SIGMA)[0].size)
    assert _rel(res.covariance, fixed) < INVARIANCE_REL_TOL
    assert np.allclose(res.std, np.sqrt(np.diag(res.covariance)), rtol=1e-14)


def test_ml_jacobian_is_the_derivative_of_the_estimate() -> None:
    """At zero noise the residuals vanish and d params / d x = [(J^T J)^-1 J^T]_K exactly:
    against central differences of the whole bundle adjustment."""
    x = _images(OTHER_RIG, 0.0)[0]
    fit = _fit(OTHER_RIG, 0.0, 0)
    direction = np.random.default_rng(7).normal(size=x.shape)

    def params(y: np.ndarray) -> np.ndarray:
        out = ba.bundle_adjust(y, fit.K, start=fit.reconstruction)
        assert out.valid, out.reason
        return out.params

    fd = (params(x + ESTIMATE_H * direction) - params(x - ESTIMATE_H * direction)) / (2 * ESTIMATE_H)
    assert _rel(ba.ml_jacobian(fit) @ direction.reshape(-1), fd) < ESTIMATE_FD_REL_TOL


def _monte_carlo_ratio(draws: int) -> tuple[float, float, float, int]:
    """Predicted (ML, at the noise-free images) over observed RMS error of fx over ``draws``
    noisy images of one geometry of OTHER_RIG. Every draw is bundle-adjusted from the true K:
    the check is of the estimator (the minimum), not of a start that may miss its basin."""
    scene = scene_from_config(OTHER_RIG, 1, SEED)
    K = np.asarray(OTHER_RIG.K)
    predicted = ba.ml_covariance(ba.bundle_adjust(scene.x[0], K), SIGMA)
    errors = []
    for r in range(draws):
        fit = ba.bundle_adjust(pixels_with_noise(scene, SIGMA, SEED, experiment=f"bundle/{r}")[0], K)
        if fit.valid:
            errors.append(fit.params[0] - K[0, 0])
    # the ratio's percentile bootstrap interval over the draws (no Gaussian assumption)
    record = ratio_record(float(np.sqrt(predicted[0, 0])), [float(e) for e in errors], SEED, "bundle")
    return record["ratio"], record["low"], record["high"], len(errors)


def _assert_within_band(draws: int) -> None:
    ratio, low, high, valid = _monte_carlo_ratio(draws)
    print(f"ML covariance against Monte Carlo: ratio {ratio:.4f} [{low:.4f}, {high:.4f}], {valid} of {draws} draws")
    assert valid == draws, f"{valid} of {draws} draws converged"
    assert RATIO_BAND[0] <= low and high <= RATIO_BAND[1], (ratio, low, high)


def test_the_ml_covariance_predicts_the_monte_carlo_error() -> None:
    _assert_within_band(MC_DRAWS)


@pytest.mark.thorough
def test_the_ml_covariance_predicts_the_monte_carlo_error_thorough() -> None:
    _assert_within_band(MC_DRAWS_THOROUGH)


def test_non_convergence_and_degenerate_input_are_reported() -> None:
    x = _images(OTHER_RIG, SIGMA)[0]
    capped = ba.bundle_adjust(x, np.asarray(OTHER_RIG.K) * [[1.05], [1], [1]], max_iterations=1)
    assert not capped.valid and "did not converge" in capped.reason
    assert np.all(np.isnan(capped.params))
    with pytest.raises(ValueError, match="valid bundle adjustment"):
        ba.ml_covariance(capped)
    # two images do not determine K: three directions of K leave the cost unchanged
    two = ba.bundle_adjust(x[:2], np.asarray(OTHER_RIG.K))
    assert not two.valid and ("singular" in two.reason or "did not converge" in two.reason)
    with pytest.raises(ValueError, match="refine"):
        selfcal.calibrate_images(x, "kruppa", refine=True, bundle=True)
    with pytest.raises(ValueError, match="positive focal"):
        ba.bundle_adjust(x, np.diag([-800.0, 780.0, 1.0]))


def test_a_start_that_misses_the_minimum_is_reported_not_returned() -> None:
    """PAPER_RIG trial 1 at 0.5 px: the dual quadric's linear K is far off and the bundle does
    not converge from it. Batched: that trial is invalid (NaN), the other is kept; unbatched:
    a ValueError with the reason. Control: from the Kruppa start the same images converge."""
    x = _images(PAPER_RIG, SIGMA)[:2]
    size = _size(PAPER_RIG)
    res = selfcal.calibrate_images(x, "quadric", sigma=SIGMA, image_size=size, bundle=True)
    assert res.valid.tolist() == [True, False]
    assert res.covariance is not None and res.jacobian is not None
    assert np.all(np.isnan(res.params[1])) and np.all(np.isnan(res.covariance[1]))
    assert np.all(np.isfinite(res.covariance[0]))
    with pytest.raises(ValueError, match="did not converge"):
        selfcal.calibrate_images(x[1], "quadric", image_size=size, bundle=True)
    assert bool(selfcal.calibrate_images(x[1], "kruppa", image_size=size, bundle=True).valid)


def test_a_start_outside_the_gauge_is_refused() -> None:
    fit = _fit(OTHER_RIG, SIGMA, 0)
    x = _images(OTHER_RIG, SIGMA)[0]
    moved = MetricReconstruction(R=fit.reconstruction.R, t=2 * fit.reconstruction.t, X=fit.reconstruction.X)
    with pytest.raises(ValueError, match="gauge"):
        ba.bundle_adjust(x, fit.K, start=moved)
    with pytest.raises(ValueError, match="start.X"):
        ba.bundle_adjust(x, fit.K, start=MetricReconstruction(R=fit.reconstruction.R,
                                                                 t=fit.reconstruction.t, X=fit.reconstruction.X[:-1]))
