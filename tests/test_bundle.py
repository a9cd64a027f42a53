"""The metric bundle adjustment (selfcal/images/_bundle.py) and ``calibrate_images(..., bundle=True)``:
the analytic Jacobian and its gauge, the true K from noise-free images, the invariance of the
maximum-likelihood covariance (against the linear steps' covariance, which is not invariant),
the first-order derivative of the estimate, the covariance against Monte Carlo, the same minima,
covariance and derivative as the dense reference (selfcal/images/_bundle_reference.py), points not
seen in every image (NaN) and points seen once (dropped), the batch of draws, and bad input."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import selfcal
from selfcal._validation import EPS
from selfcal.audit._covariance import RATIO_BAND
from selfcal.audit._covariance_findings import ratio_record
from selfcal.beyond._scene import (
    OTHER_RIG,
    PAPER_RIG,
    RigConfig,
    pixels_with_noise,
    scene_from_config,
)
from selfcal.images import _bundle as ba
from selfcal.images import _bundle_covariance as bc
from selfcal.images import _bundle_reference as ref
from selfcal.images import _levenberg as lev
from selfcal.images import _schur_root as sr
from selfcal.images._metric import MetricReconstruction
from selfcal.testing._arc import ArcCapture, arc_capture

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
#: kappa max|x| of the minimum (selfcal.images._bundle.STEP_FLOOR_FACTOR), kappa ~1e3 here: ~2e-12 of
#: fx. Measured <= 3e-15 (both rigs, both starts). 1e-11 relative to fx.
EXACT_REL_TOL = 1e-11

#: The ML covariance from different starts, image normalisations and start routes: the same
#: minimum (to the stop floor, ~1e-12 relative) and an estimable block, so only rounding of
#: the SVD of the scaled square-root factor of the reduced camera system (~kappa eps, kappa
#: ~1e3) differs; 1e-9 relative (Frobenius). Measured <= 2.1e-13 (2.4e-13 with the dense SVD
#: of the whole Jacobian that it replaced).
INVARIANCE_REL_TOL = 1e-9
assert INVARIANCE_REL_TOL > 1e4 * EPS

#: The linear steps' covariance moves by more than this under a change of image normalisation
#: (measured in tests/test_covariance.py: 21-33 % at zero noise).
LINEAR_FRAME_EFFECT = 0.05

#: Two gauge fixings of the same estimable block: the fixed gauge's column-scaled reduced
#: system (rounding ~kappa_scaled eps) against the Moore-Penrose pseudo-inverse of the unscaled
#: free one, the K block of that of the full J^T J (rounding ~kappa_unscaled eps, kappa_unscaled
#: ~1e6 with columns from ~0.3 px (fx) to ~1e3 px (rotations)); 1e-8 relative. Measured
#: 1.8e-12 (OTHER_RIG), 1.0e-12 (PAPER_RIG); against the dense reference's pseudo-inverse
#: <= 1.4e-10 (24 drawn captures of each rig).
GAUGE_REL_TOL = 1e-8

#: ``sigma^2 jac jac^T`` against ``sigma^2 [(J^T J)^+]_KK``: both from the SVD of the reduced
#: system's factor R_c, jac through the point-eliminated rows whose Gram matrix R_c^T R_c
#: is to rounding, so they differ by ~eps kappa (kappa of the scaled J) relative: this factor
#: times eps kappa. Measured <= 0.21 eps kappa (1.0e-14 here; the dense SVD gave ~P eps).
PRODUCT_FACTOR = 16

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


def _fixed_update(
    params: np.ndarray, rec: MetricReconstruction, step: np.ndarray
) -> tuple[np.ndarray, MetricReconstruction]:
    """A step of the ``gauge="fixed"`` columns (cameras, then points)."""
    N = rec.X.shape[0]
    cams = step.size - 3 * N
    theta, R, t, X = lev.apply_steps(params[None], rec.R[None], rec.t[None], rec.X[None], step[None, :cams],
                                 step[None, cams:].reshape(1, N, 3))
    return theta[0], MetricReconstruction(R=R[0], t=t[0], X=X[0])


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
@given(st.integers(0, 2**32 - 1), st.sampled_from(["fixed", "free"]), st.sampled_from([0, 2]),
       st.sampled_from([0.0, 0.3]))
def test_residual_jacobian_matches_central_differences(seed: int, gauge: str, trial: int, unseen: float) -> None:
    """Also with a share ``unseen`` of the observations NaN: their residuals and rows are zero."""
    fit = _fit(OTHER_RIG, SIGMA, trial)
    rng = np.random.default_rng(seed)
    seen = rng.random(_images(OTHER_RIG, SIGMA)[trial].shape[:2]) >= unseen
    x = np.where(seen[..., None], _images(OTHER_RIG, SIGMA)[trial], np.nan)
    J = ba.reprojection_jacobian(fit.params, fit.reconstruction, gauge=gauge, seen=seen)
    norms = np.linalg.norm(J, axis=0)
    direction = rng.normal(size=J.shape[1]) / np.where(norms > 0, norms, 1.0)
    update = _fixed_update if gauge == "fixed" else _free_update

    def residuals(h: float) -> np.ndarray:
        params, rec = update(fit.params, fit.reconstruction, h * direction)
        return ba.reprojection_residuals(params, rec, x)

    fd = (residuals(RESIDUAL_H) - residuals(-RESIDUAL_H)) / (2 * RESIDUAL_H)
    assert _rel(J @ direction, fd) < RESIDUAL_FD_REL_TOL
    unseen_rows = ~np.repeat(seen.reshape(-1), 2)
    assert np.all(J[unseen_rows] == 0) and np.all(residuals(0.0)[unseen_rows] == 0)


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
    variants["perturbed start"] = bc.ml_covariance(perturbed, SIGMA)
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
    fixed = bc.ml_covariance(fit, SIGMA)
    pinv = bc.ml_covariance(fit, SIGMA, gauge="pseudo-inverse")
    assert _rel(pinv, fixed) < GAUGE_REL_TOL
    jac = bc.ml_jacobian(fit)
    assert _rel(SIGMA**2 * jac @ jac.T, fixed) < PRODUCT_FACTOR * EPS * fit.kappa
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
    assert _rel(bc.ml_jacobian(fit) @ direction.reshape(-1), fd) < ESTIMATE_FD_REL_TOL


def _monte_carlo_ratio(draws: int) -> tuple[float, float, float, int]:
    """Predicted (ML, at the noise-free images) over observed RMS error of fx over ``draws``
    noisy images of one geometry of OTHER_RIG. Every draw is bundle-adjusted from the true K (the
    draws in one batch): the check is of the estimator (the minimum), not of a start that may
    miss its basin."""
    scene = scene_from_config(OTHER_RIG, 1, SEED)
    K = np.asarray(OTHER_RIG.K)
    predicted = bc.ml_covariance(ba.bundle_adjust(scene.x[0], K), SIGMA)
    x = np.stack([pixels_with_noise(scene, SIGMA, SEED, experiment=f"bundle/{r}")[0] for r in range(draws)])
    errors = [fit.params[0] - K[0, 0] for fit in ba.bundle_adjust_batch(x, K) if fit.valid]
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
        bc.ml_covariance(capped)
    # two images do not determine K: three directions of K leave the cost unchanged
    two = ba.bundle_adjust(x[:2], np.asarray(OTHER_RIG.K))
    assert not two.valid and ("singular" in two.reason or "did not converge" in two.reason)
    with pytest.raises(ValueError, match="refine"):
        selfcal.calibrate_images(x, "kruppa", refine=True, bundle=True)
    with pytest.raises(ValueError, match="positive focal"):
        ba.bundle_adjust(x, np.diag([-800.0, 780.0, 1.0]))


def test_a_start_that_misses_the_minimum_is_reported_not_returned() -> None:
    """From a focal length a fifth of the truth the adjustment of PAPER_RIG's trial 1 at 0.5 px
    does not converge: the result is not valid and says why (control: from half the truth it
    reaches the minimum). Through calibrate_images a trial without a linear K (a pure
    translation, critical) is invalid in a batch, with its status, and refused alone."""
    x = _images(PAPER_RIG, SIGMA)
    K = np.asarray(PAPER_RIG.K)
    far, half = K.copy(), K.copy()
    far[:2, :2] *= 0.2
    half[:2, :2] *= 0.5
    missed = ba.bundle_adjust(x[1], far)
    assert not missed.valid and "did not converge" in missed.reason
    assert np.all(np.isnan(missed.params))
    assert ba.bundle_adjust(x[1], half).valid
    rng = np.random.default_rng(0)
    X = rng.normal(size=(x.shape[-2], 3)) + [0.0, 0.0, 6.0]
    shifted = [(X + np.asarray(t, dtype=float)) @ K.T for t in ([0, 0, 0], [1, 0, 0], [0, 1, 0])]
    translation = np.stack([p[:, :2] / p[:, 2:] for p in shifted])
    batch = np.stack([x[0], translation])
    size = _size(PAPER_RIG)
    res = selfcal.calibrate_images(batch, "kruppa", sigma=SIGMA, image_size=size, bundle=True)
    assert res.valid.tolist() == [True, False]
    assert res.status is not None and res.status.tolist() == ["ok", "critical"]
    assert res.covariance is not None
    assert np.all(np.isnan(res.params[1])) and np.all(np.isnan(res.covariance[1]))
    assert np.all(np.isfinite(res.covariance[0]))
    with pytest.raises(ValueError, match="critical"):
        selfcal.calibrate_images(translation, "kruppa", image_size=size, bundle=True)


def test_a_start_outside_the_gauge_is_refused() -> None:
    fit = _fit(OTHER_RIG, SIGMA, 0)
    x = _images(OTHER_RIG, SIGMA)[0]
    moved = MetricReconstruction(R=fit.reconstruction.R, t=2 * fit.reconstruction.t, X=fit.reconstruction.X)
    with pytest.raises(ValueError, match="gauge"):
        ba.bundle_adjust(x, fit.K, start=moved)
    with pytest.raises(ValueError, match="start.X"):
        ba.bundle_adjust(x, fit.K, start=MetricReconstruction(R=fit.reconstruction.R,
                                                                 t=fit.reconstruction.t, X=fit.reconstruction.X[:-1]))


def _floor_bound(fit: ba.BundleAdjustment, x: np.ndarray) -> np.ndarray:
    """How far (per parameter, px) an estimate may lie from its minimum by the stop rule: the
    last step is at most the floor ``STEP_FLOOR_FACTOR eps kappa max|x|`` in every scaled
    coordinate (the step times the column norm d), and the minimum lies within it
    (selfcal.images._bundle.STEP_FLOOR_FACTOR): floor / d for the K columns."""
    J = ba.reprojection_jacobian(fit.params, fit.reconstruction, seen=fit.observations())
    d = np.linalg.norm(J[:, :5], axis=0)
    scale = float(np.nanmax(np.abs(x)))
    return np.asarray(ba.STEP_FLOOR_FACTOR * EPS * fit.kappa * scale / d)


#: The dense reference and the reduced camera system compute the same quantities in different
#: orders: the condition numbers agree to the rounding of two backward-stable SVDs (of J and
#: of its block factor), ~eps kappa relative (measured <= 0.33 eps kappa); the covariance and
#: d params / d x at one estimate to ~eps kappa each (measured <= 0.45 and 1.34 eps kappa):
#: these factors times eps kappa (24 drawn captures of each rig, at 0 and 0.5 px; the minima
#: within 5.2e-4 of their stop floors of each other, the iterations the same).
AGREE_KAPPA_FACTOR = 16
AGREE_INVERSE_FACTOR = 16


@settings(max_examples=4, deadline=None)
@given(st.integers(0, 2**16), st.sampled_from([0.0, SIGMA]))
@example(seed=SEED, sigma=SIGMA)
@pytest.mark.parametrize("rig", [OTHER_RIG, PAPER_RIG], ids=["other", "paper"])
def test_the_schur_route_reaches_the_minimum_of_the_dense_reference(rig: RigConfig, seed: int, sigma: float) -> None:
    """On drawn captures: the same validity and the same minimum (each within its stop floor of
    it), the same condition number, and at one estimate the same covariance (both gauges) and
    d params / d x as the dense reference, the implementation the reduced system replaced."""
    scene = scene_from_config(rig, 1, seed)
    x = pixels_with_noise(scene, sigma, seed)[0]
    K = np.asarray(rig.K)
    new, old = ba.bundle_adjust(x, K), ref.dense_bundle_adjust(x, K)
    assert new.valid == old.valid, (new.reason, old.reason)
    if not old.valid:
        return
    bound = _floor_bound(new, x) + _floor_bound(old, x)
    assert np.all(np.abs(new.params - old.params) <= bound), (new.params - old.params, bound)
    assert abs(new.kappa - old.kappa) <= AGREE_KAPPA_FACTOR * EPS * old.kappa**2
    tol = AGREE_INVERSE_FACTOR * EPS * old.kappa
    assert _rel(bc.ml_covariance(old, SIGMA), ref.dense_ml_covariance(old, SIGMA)) < tol
    assert _rel(bc.ml_jacobian(old), ref.dense_ml_jacobian(old)) < tol
    pinv = ref.dense_ml_covariance(old, SIGMA, gauge="pseudo-inverse")
    assert _rel(bc.ml_covariance(old, SIGMA, gauge="pseudo-inverse"), pinv) < GAUGE_REL_TOL


def _partial_capture(seed: int, sigma: float, n_views: int = 6, n_points: int = 60,
                     visibility: float = 0.7) -> tuple[np.ndarray, np.ndarray, MetricReconstruction, ArcCapture]:
    capture = arc_capture(n_views, n_points, sigma=sigma, visibility=visibility, seed=seed)
    return capture.x, capture.K_start, capture.start, capture


@settings(max_examples=4, deadline=None)
@given(st.integers(0, 2**16))
def test_noise_free_partial_tracks_give_the_true_intrinsics(seed: int) -> None:
    """Drawn captures (6 views on an arc, 60 points, each observation seen with probability
    0.7) at zero noise, started from the perturbed truth: the true K, to the stop floor, and
    every point seen in fewer than two images counted as dropped."""
    x, K0, start, capture = _partial_capture(seed, 0.0)
    fit = ba.bundle_adjust(x, K0, start=start)
    assert fit.valid, fit.reason
    truth = ba._params(capture.K)
    assert np.all(np.abs(fit.params - truth) <= _floor_bound(fit, x))
    seen_count = (~np.isnan(x[..., 0])).sum(axis=0)
    assert fit.dropped == int(np.sum(seen_count < ba.MIN_VIEWS))
    assert np.all(np.isnan(fit.reconstruction.X[seen_count < ba.MIN_VIEWS]))
    jac = bc.ml_jacobian(fit).reshape(5, *x.shape)
    assert np.all(jac[:, np.isnan(x)] == 0)


def test_a_capture_above_the_dense_condition_size_gives_the_true_intrinsics() -> None:
    """8 views, 250 points: the condition numbers by Lanczos (more than
    :data:`selfcal.images._schur_root.DENSE_CONDITION_PARAMS` columns), the true K at zero noise."""
    x, K0, start, capture = _partial_capture(4, 0.0, 8, 250)
    fit = ba.bundle_adjust(x, K0, start=start)
    assert 3 * (250 - fit.dropped) + 5 + 5 + 6 * 6 > sr.DENSE_CONDITION_PARAMS
    assert fit.valid, fit.reason
    truth = ba._params(capture.K)
    assert np.all(np.abs(fit.params - truth) <= _floor_bound(fit, x))


def test_the_minimum_with_unseen_points_is_stationary_with_them_filled_in() -> None:
    """Noisy partial tracks: their minimum, with every unseen observation filled in by its
    projection there (a zero residual), is a stationary point of the full problem, so the dense
    reference started at it stays there (to the stop floors). The control: filling in the
    observations with their noisy pixels moves the minimum by far more."""
    x, K0, start, capture = _partial_capture(7, SIGMA, visibility=0.75)
    fit = ba.bundle_adjust(x, K0, start=start)
    assert fit.valid and fit.dropped == 0, fit.reason
    rec = fit.reconstruction
    projected = ba.reprojection_residuals(fit.params, rec, np.zeros_like(x)).reshape(x.shape)
    filled = np.where(np.isnan(x), projected, x)
    dense = ref.dense_bundle_adjust(filled, fit.K, start=rec)
    assert dense.valid, dense.reason
    bound = _floor_bound(fit, x) + _floor_bound(dense, filled)
    assert np.all(np.abs(dense.params - fit.params) <= bound), (dense.params - fit.params, bound)
    full = ba.bundle_adjust(capture.x_all, fit.K, start=rec)
    assert full.valid and np.max(np.abs(full.params - fit.params) / bound) > 1e3


def test_points_seen_in_fewer_than_two_images_are_dropped() -> None:
    """Points 0-2 seen in one image, point 3 in none: dropped (counted, NaN), and the estimate is
    that of the capture without them (to the stop floors)."""
    full, K0, start, _ = _partial_capture(3, SIGMA, 5, 40, 1.0)
    x = full.copy()
    x[:, :4] = np.nan
    x[2, :3] = full[2, :3]
    fit = ba.bundle_adjust(x, K0, start=start)
    assert fit.valid, fit.reason
    assert fit.dropped == 4 and np.all(np.isnan(fit.reconstruction.X[:4]))
    assert fit.seen is not None and not np.any(fit.seen[:, :4]) and np.all(fit.seen[:, 4:])
    r = ba.reprojection_residuals(fit.params, fit.reconstruction, x).reshape(x.shape)
    assert np.all(np.isnan(r[2, :3])) and np.all(np.isfinite(r[:, 4:])) and np.all(r[:2, :4] == 0)
    J = ba.reprojection_jacobian(fit.params, fit.reconstruction, seen=fit.seen)
    assert np.all(np.isfinite(J)) and np.all(J.reshape(*x.shape, -1)[:, :4] == 0)
    rest = MetricReconstruction(R=start.R, t=start.t, X=start.X[4:])
    without = ba.bundle_adjust(x[:, 4:], K0, start=rest)
    bound = _floor_bound(fit, x) + _floor_bound(without, x[:, 4:])
    assert np.all(np.abs(fit.params - without.params) <= bound)
    assert without.dropped == 0 and without.seen is None
    assert _rel(bc.ml_covariance(fit), bc.ml_covariance(without)) < AGREE_INVERSE_FACTOR * EPS * fit.kappa
    # a start need not have points where they are dropped
    nan_start = MetricReconstruction(R=start.R, t=start.t, X=np.where(np.arange(40)[:, None] < 4, np.nan, start.X))
    assert ba.bundle_adjust(x, K0, start=nan_start).valid
    with pytest.raises(ValueError, match="start.X: expected finite"):
        ba.bundle_adjust(x, K0, start=MetricReconstruction(R=start.R, t=start.t, X=np.where(
            np.arange(40)[:, None] == 5, np.nan, start.X)))


def test_the_batch_is_the_adjustment_of_each_draw() -> None:
    """Draws with different noise and visibility, adjusted at once: each result is that draw's
    own adjustment (to the stop floors); a draw whose start is refused comes back not valid
    with the reason, the others unaffected."""
    draws = [arc_capture(5, 40, sigma=SIGMA, visibility=v, seed=s) for s, v in ((1, 0.8), (2, 1.0), (3, 0.6))]
    x = np.stack([c.x for c in draws])
    K = np.stack([c.K_start for c in draws])
    starts = [c.start for c in draws]
    bad = MetricReconstruction(R=starts[1].R, t=2 * starts[1].t, X=starts[1].X)
    fits = ba.bundle_adjust_batch(x, K, starts=[starts[0], bad, starts[2]])
    assert not fits[1].valid and "gauge" in fits[1].reason
    for i in (0, 2):
        single = ba.bundle_adjust(x[i], K[i], start=starts[i])
        assert fits[i].valid and single.valid
        assert np.all(np.abs(fits[i].params - single.params) <= 2 * _floor_bound(single, x[i]))
        assert fits[i].dropped == single.dropped
    assert all(f.valid for f in ba.bundle_adjust_batch(x, K, starts=starts))


def test_unseen_points_and_bad_tracks_are_refused_clearly() -> None:
    x, K0, start, _ = _partial_capture(3, SIGMA)
    half = x.copy()
    half[0, 0, 0] = np.nan
    half[0, 0, 1] = 1.0
    with pytest.raises(ValueError, match="both coordinates NaN"):
        ba.bundle_adjust(half, K0, start=start)
    with pytest.raises(ValueError, match="finite pixels or NaN"):
        ba.bundle_adjust(np.where(np.isnan(x), np.inf, x), K0, start=start)
    with pytest.raises(ValueError, match="pass start"):
        ba.bundle_adjust(x, K0)
    few = x.copy()
    few[1:, 7:] = np.nan
    with pytest.raises(ValueError, match="at least 8 points"):
        ba.bundle_adjust(few, K0, start=start)
    sheared = start.R.copy()
    sheared[2] = sheared[2] @ np.array([[1, 1e-6, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match="expected rotations"):
        ba.bundle_adjust(x, K0, start=MetricReconstruction(R=sheared, t=start.t, X=start.X))


def test_a_start_in_any_frame_is_moved_into_the_gauge() -> None:
    """reconstruction_in_gauge: camera 1 at [I | 0], |t_2| = 1, every image unchanged."""
    capture = arc_capture(4, 20, sigma=0.0, seed=9)
    rec = capture.truth
    g = np.random.default_rng(1)
    Q = np.linalg.qr(g.normal(size=(3, 3)))[0]
    Q *= np.sign(np.linalg.det(Q))
    b, s = g.normal(size=3), 3.0
    # the world moved by X -> s Q X + b; the cameras moved to leave the images unchanged
    R = rec.R @ Q.T
    t = s * rec.t - R @ b
    moved = ba.reconstruction_in_gauge(R, t, s * rec.X @ Q.T + b)
    assert np.allclose(moved.R[0], np.eye(3), atol=ba.START_GAUGE_TOL)
    assert np.allclose(moved.t, rec.t, atol=1e-12) and np.allclose(moved.X, rec.X, atol=1e-12)
    assert np.allclose(moved.R, rec.R, atol=1e-12)


@pytest.mark.thorough
def test_a_real_sized_capture_adjusts_to_within_its_covariance() -> None:
    """10 views on an arc, 10,000 points, 0.5 px, 70 % of the observations seen: valid, every
    parameter within 5 sigma of the truth by the ML covariance, and d params / d x consistent
    with it (``sigma^2 jac jac^T`` the covariance, to ~eps kappa)."""
    capture = arc_capture(10, 10_000, sigma=SIGMA, seed=1)
    fit = ba.bundle_adjust(capture.x, capture.K_start, start=capture.start)
    assert fit.valid and fit.converged, fit.reason
    seen_count = (~np.isnan(capture.x[..., 0])).sum(axis=0)
    assert fit.dropped == int(np.sum(seen_count < ba.MIN_VIEWS))
    cov = bc.ml_covariance(fit, SIGMA)
    z = (fit.params - ba._params(capture.K)) / np.sqrt(np.diag(cov))
    assert np.all(np.abs(z) < 5), z
    jac = bc.ml_jacobian(fit)
    assert _rel(SIGMA**2 * jac @ jac.T, cov) < PRODUCT_FACTOR * EPS * fit.kappa
