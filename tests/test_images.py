"""calibrate_images (selfcal/images/_calibrate.py): the public entry from image points."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import selfcal
from selfcal.beyond._scene import OTHER_RIG, pixels_with_noise, scene_from_config
from selfcal.testing import strategies
from tests.strategies import exact_tolerance

#: Zero-noise images give K to the rounding of the chain: ~kappa eps relative with kappa of
#: the eight-point systems and the reconstruction ~1e5 here; 1e-8 relative of f.
EXACT_REL_TOL = 1e-8


@cache
def _points(sigma: float) -> np.ndarray:
    return pixels_with_noise(scene_from_config(OTHER_RIG, 2, 11), sigma, 11)


SIZE = (OTHER_RIG.width, OTHER_RIG.height)


@pytest.mark.parametrize("method", ["kruppa", "quadric"])
def test_noise_free_images_give_the_true_intrinsics(method: str) -> None:
    res = selfcal.calibrate_images(_points(0.0)[0], method, image_size=SIZE)
    K = np.asarray(OTHER_RIG.K)
    assert res.K.shape == (3, 3) and res.params.shape == (5,)
    assert np.max(np.abs(res.K - K)) < EXACT_REL_TOL * K[0, 0]
    assert res.covariance is None and res.std is None


def test_covariance_is_sigma_squared_j_j_transpose_and_batches() -> None:
    x = _points(0.5)
    one = selfcal.calibrate_images(x[0], "kruppa", sigma=0.5, image_size=SIZE)
    assert one.covariance is not None and one.std is not None and one.jacobian is not None
    assert one.jacobian.shape == (5, x[0].size)
    assert np.allclose(one.covariance, 0.25 * one.jacobian @ one.jacobian.T, rtol=1e-14)
    assert np.allclose(one.std, np.sqrt(np.diag(one.covariance)), rtol=1e-14)
    both = selfcal.calibrate_images(x, "kruppa", sigma=0.5, image_size=SIZE)
    assert both.covariance is not None and both.covariance.shape == (2, 5, 5)
    assert np.array_equal(both.covariance[0], one.covariance)
    twice = selfcal.calibrate_images(x[0], "kruppa", sigma=1.0, image_size=SIZE)
    assert twice.covariance is not None
    assert np.allclose(twice.covariance, 4 * one.covariance, rtol=1e-14)


def test_k_is_the_beyond_routes_k() -> None:
    """The entry point runs the study's linear step unchanged (normalised coordinates),
    judged against the same inconsistency of the data."""
    from selfcal.images._quadric import quadric_linear
    from selfcal.images._reconstruct import normalizing_intrinsics, projective_reconstruction
    from selfcal.images._twoview import fundamental_from_points

    x = _points(0.5)
    K_N = normalizing_intrinsics(*SIZE)
    P_N, _, _ = projective_reconstruction(fundamental_from_points(x[:, 0], x[:, 1]), x, K_N)
    res = selfcal.calibrate_images(x, "quadric", image_size=SIZE)
    assert np.all(res.valid)
    expected = K_N @ quadric_linear(P_N, np.eye(3), inconsistency=res.inconsistency).K
    assert np.array_equal(res.K, expected)


def test_refinement_is_offered_without_covariance() -> None:
    x = _points(0.5)[0]
    res = selfcal.calibrate_images(x, "kruppa", refine=True, image_size=SIZE)
    assert res.refined and np.all(np.isfinite(res.K))
    with pytest.raises(ValueError, match="linear step"):
        selfcal.calibrate_images(x, "kruppa", sigma=0.5, refine=True, image_size=SIZE)


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda x: np.where(np.arange(x.size).reshape(x.shape) == 3, np.nan, x), "both coordinates NaN"),
        (lambda x: np.where(np.arange(x.size).reshape(x.shape) == 3, np.inf, x), "finite"),
        (lambda x: x[:, :7], "at least 8 points"),
        (lambda x: x[:2], "at least 3 images"),
        (lambda x: x[..., :1], r"shape \(\.\.\., n_images, n_points, 2\)"),
        (lambda x: x[0], r"shape \(\.\.\., n_images, n_points, 2\)"),
    ],
)
def test_bad_points_are_refused(mutate: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        selfcal.calibrate_images(mutate(_points(0.5)[0]), "kruppa")  # type: ignore[operator]


def test_bad_sigma_and_method_are_refused() -> None:
    x = _points(0.5)[0]
    with pytest.raises(ValueError, match="sigma"):
        selfcal.calibrate_images(x, "kruppa", sigma=-0.1)
    with pytest.raises(TypeError, match="sigma"):
        selfcal.calibrate_images(x, "kruppa", sigma="0.5")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="method"):
        selfcal.calibrate_images(x, "dual")


def test_rank3_quadric_gives_the_true_intrinsics_on_general_images() -> None:
    res = selfcal.calibrate_images(_points(0.0)[0], "quadric_rank3", image_size=SIZE)
    K = np.asarray(OTHER_RIG.K)
    assert np.max(np.abs(res.K - K)) < EXACT_REL_TOL * K[0, 0]


#: In the linear step's frame (the solution's plane at infinity at (0, 0, 0, 1)) the null vector
#: of B(s') is a rank-3 Omega* up to the noise: its smallest eigenvalue is of the order of the
#: relative noise of the equations (~1e-2 here) times C's, so the plain route's rank-3
#: projection changes the estimator, and its covariance, only at that order (measured: 3e-6
#: relative for the skew's standard deviation on this capture).
RANK3_PROJECTION_EFFECT = 1e-2


def test_rank3_quadric_has_its_own_covariance_and_refuses_a_refinement() -> None:
    """Without the rank-3 projection of the plain route the estimator is the final B(s')'s
    null vector itself; in the linear step's own frame the projection is a correction of the
    order of the noise, so the two covariances nearly agree."""
    x = _points(0.5)[0]
    rank3 = selfcal.calibrate_images(x, "quadric_rank3", sigma=0.5, image_size=SIZE)
    plain = selfcal.calibrate_images(x, "quadric", sigma=0.5, image_size=SIZE)
    assert rank3.std is not None and plain.std is not None
    assert np.all(np.isfinite(rank3.std)) and np.all(rank3.std > 0)
    assert not np.array_equal(rank3.std, plain.std)
    assert np.max(np.abs(rank3.std - plain.std) / plain.std) < RANK3_PROJECTION_EFFECT
    with pytest.raises(ValueError, match="refine"):
        selfcal.calibrate_images(_points(0.5)[0], "quadric_rank3", refine=True, image_size=SIZE)


def _fixating_images(seed: int = 3, n_images: int = 5) -> np.ndarray:
    """Noise-free images of 40 points near the origin from cameras on a sphere of radius 10,
    every optical axis through the origin, with a roll: a fixating capture."""
    rng = np.random.default_rng(seed)
    K = np.asarray(OTHER_RIG.K)
    X = rng.uniform(-1, 1, (40, 3))
    images = []
    for _ in range(n_images):
        az, el = rng.uniform(-0.8, 0.8), rng.uniform(-0.4, 0.4)
        c = 10 * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        z = -c / np.linalg.norm(c)
        x_axis = np.cross([0.0, 0.0, 1.0], z)
        x_axis /= np.linalg.norm(x_axis)
        R = np.stack([x_axis, np.cross(z, x_axis), z])
        roll = rng.uniform(-0.5, 0.5)
        R = np.array([[np.cos(roll), -np.sin(roll), 0], [np.sin(roll), np.cos(roll), 0], [0, 0, 1]]) @ R
        p = (K @ (R @ X.T - (R @ c)[:, None])).T
        images.append(p[:, :2] / p[:, 2:])
    return np.array(images)


def test_rank3_quadric_resolves_a_fixating_capture_from_images() -> None:
    """The scale-free dual-quadric equations of a fixating capture have a one-dimensional
    family of solutions sharing the true scales, so B(s') at the estimated scales keeps its
    two-dimensional null space and det Omega* = 0 picks the solution; the plain routes refuse
    the capture as critical, naming the family."""
    x = _fixating_images()
    res = selfcal.calibrate_images(x, "quadric_rank3", image_size=SIZE)
    K = np.asarray(OTHER_RIG.K)
    assert np.max(np.abs(res.K - K)) < EXACT_REL_TOL * K[0, 0]
    for method in ("kruppa", "quadric"):
        with pytest.raises(ValueError, match="critical.*family of dimension 1"):
            selfcal.calibrate_images(x, method, image_size=SIZE)


def test_the_fixating_control_is_really_a_fixating_capture() -> None:
    """Control of the strict expectation above: a fixating capture with the true camera scales
    gives B(s') a two-dimensional null space that calibrate_quadric(enforce_rank3=True)
    resolves, so the failure from images is the scale estimation's, not the constraint's."""
    sim = selfcal.simulate(5, 1, 3, motion="fixating")
    B = selfcal.row_normalize(selfcal.quadric_matrix(sim.P, sim.s_quadric))
    with pytest.raises(ValueError, match="null space"):
        selfcal.calibrate_quadric(B)
    K = selfcal.calibrate_quadric(B, enforce_rank3=True)
    assert np.max(np.abs(K - sim.K)) < EXACT_REL_TOL * sim.K[0, 0]


@pytest.mark.parametrize("method", ["kruppa", "quadric", "quadric_rank3"])
def test_a_critical_motion_is_reported(method: str) -> None:
    """Pure translation (every camera with the same orientation) is critical for every route
    (Sturm's classification): every C satisfies the Kruppa equations of such a pair, and every
    C the dual quadric's with the plane at infinity fixed; the message names the family's
    dimension (the five of C) and the nearest family of the motion."""
    rng = np.random.default_rng(0)
    X = rng.normal(size=(50, 3)) + [0.0, 0.0, 6.0]
    K = np.asarray(OTHER_RIG.K)
    images = []
    for t in ([0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.5], [-1, 0.5, 0.2]):
        p = (X + np.asarray(t, dtype=float)) @ K.T
        images.append(p[:, :2] / p[:, 2:])
    with pytest.raises(ValueError, match="critical.*dimension 5.*nearest motion family pure translation"):
        selfcal.calibrate_images(np.array(images), method, sigma=0.5, image_size=SIZE)


@pytest.mark.parametrize("normalized", [True, False])
@pytest.mark.parametrize(("method", "refine"), [("kruppa", False), ("kruppa", True), ("quadric", False), ("quadric", True), ("quadric_rank3", False)])
@settings(
    deadline=None,
    max_examples=max(15, settings.default.max_examples // 4),
    suppress_health_check=[HealthCheck.too_slow],
)
@given(capture=strategies.image_captures())
def test_every_route_is_exact_at_zero_noise_on_drawn_captures(
    method: str, refine: bool, normalized: bool, capture: strategies.ImageCapture
) -> None:
    """Cameras of one K aimed at distinct points of one cloud (3 to 8 images, random K, every
    point in front of every camera): no refusal, and the true K to the rounding of the chain."""
    res = selfcal.calibrate_images(
        capture.x, method, refine=refine, normalized=normalized, image_size=capture.image_size
    )
    assert res.status == "ok"
    error = np.max(np.abs(res.K - capture.K)) / capture.K[0, 0]
    assert error <= exact_tolerance(capture.image_size, float(res.gap))
