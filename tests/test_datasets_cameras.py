"""Known cameras (selfcal.datasets._cameras): the factors K [R | t], the fundamental matrix of
two cameras, and the Sampson and reprojection errors of tracks, at zero noise across drawn
captures and against planted errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from selfcal._geometry import rotation_from_axis_angle
from selfcal._validation import EPS
from selfcal.datasets import (
    fundamental_from_cameras,
    krt_from_cameras,
    reprojection_errors,
    sampson_errors,
    triangulate_tracks,
)
from selfcal.testing.strategies import intrinsics, rotation_angles, translations, unit_vectors

#: Views of a drawn capture.
IMAGE_COUNTS = st.integers(2, 4)
#: Scene points: a cloud in front of every camera (cameras at a distance about 10 from the
#: origin looking at it), seen in a random subset of views.
N_POINTS = 30
SEEN_SHARE = 0.7
CAMERA_DISTANCE = 10.0
CLOUD_RADIUS = 2.0
#: Fewest scene units between two camera centres (a tenth of the distance to the cloud): the
#: epipolar geometry of a pair is then well conditioned.
MIN_BASELINE = 1.0
#: RQ is backward stable: the factors of P = lambda K [R | t] come back with a relative error
#: of a few eps times the condition number of K (which sets the spread of P's singular values);
#: 64 eps covers the scaling and the solve for t.
FACTOR_TOL = 64 * EPS
#: Zero-noise errors (px), and the agreement of errors under cameras that differ only in scale
#: and sign: the projections are computed in float64 with |x| up to a few thousand px (focal
#: lengths up to 4000), so these are rounding, |x| eps times the conditioning of F (the
#: cameras' pseudo-inverse) or of the triangulation: below 1e-8 px, and 1e-6 leaves margin.
ZERO_NOISE_PX = 1e-6
#: The planted displacement (px) of one observation.
PLANTED_PX = 5.0
#: Relative agreement of a reprojection error with the planted displacement: both are
#: differences of numbers of a few thousand px, exact to |x| eps.
PLANTED_RTOL = 1e-9
#: Entries of a fundamental matrix of unit norm computed from exact small-integer cameras:
#: a handful of rounded operations.
F_ENTRY_TOL = 16 * EPS


@st.composite
def captures(draw, n_images=IMAGE_COUNTS):
    """Cameras K [R_k | t_k] around a point cloud, and the cloud's images (NaN where unseen)."""
    n = draw(n_images)
    K = draw(intrinsics())
    cameras, centres = [], []
    for _ in range(n):
        R = rotation_from_axis_angle(draw(unit_vectors()), draw(rotation_angles(0.0, 1.0)))
        centre = -R.T @ np.array([0.0, 0.0, CAMERA_DISTANCE]) + draw(translations(0.01, 1.0))
        cameras.append(K @ np.c_[R, -R @ centre])
        centres.append(centre)
    gaps = [np.linalg.norm(a - b) for k, a in enumerate(centres) for b in centres[k + 1 :]]
    assume(min(gaps) >= MIN_BASELINE)
    P = np.array(cameras)
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    X = rng.uniform(-CLOUD_RADIUS, CLOUD_RADIUS, size=(N_POINTS, 3))
    projected = np.einsum("kij,nj->kni", P, np.c_[X, np.ones(N_POINTS)])
    x = projected[..., :2] / projected[..., 2:]
    seen = rng.uniform(size=(n, N_POINTS)) < SEEN_SHARE
    seen[:2] = True  # every point seen in at least two views
    x[~seen] = np.nan
    return K, P, X, x, seen


@settings(deadline=None)
@given(captures(), st.lists(st.floats(0.1, 10.0) | st.floats(-10.0, -0.1), min_size=4, max_size=4))
def test_cameras_factor_back_to_their_K_R_t(capture, scales):
    K, P, _, _, _ = capture
    scaled = P * np.array(scales[: len(P)])[:, None, None]
    K_out, R_out, t_out = krt_from_cameras(scaled)
    tol = FACTOR_TOL * np.linalg.cond(K)
    assert np.allclose(K_out, K, rtol=0, atol=tol * np.linalg.norm(K, 2))
    assert np.allclose(R_out.swapaxes(1, 2) @ R_out, np.eye(3), rtol=0, atol=tol)
    assert np.allclose(np.linalg.det(R_out), 1.0, rtol=0, atol=tol)
    rebuilt = K_out @ np.concatenate([R_out, t_out[:, :, None]], axis=2)
    ratio = np.einsum("kij,kij->k", rebuilt, scaled) / np.einsum("kij,kij->k", rebuilt, rebuilt)
    residual = np.abs(scaled - ratio[:, None, None] * rebuilt).max(axis=(1, 2))
    assert np.all(residual <= tol * np.abs(scaled).max(axis=(1, 2)))


@settings(deadline=None)
@given(captures())
def test_tracks_of_the_cameras_have_zero_errors(capture):
    _, P, X, x, seen = capture
    assert np.all(sampson_errors(x, P) <= ZERO_NOISE_PX)
    errors = reprojection_errors(x, P)
    assert np.array_equal(np.isnan(errors), ~seen)
    assert np.nanmax(errors) <= ZERO_NOISE_PX
    assert np.nanmax(reprojection_errors(x, P, X)) <= ZERO_NOISE_PX
    points = triangulate_tracks(x, P)
    assert np.allclose(np.linalg.norm(points, axis=1), 1.0, rtol=0, atol=ZERO_NOISE_PX)


@settings(deadline=None)
@given(captures(), st.floats(0.1, 10.0))
def test_sampson_errors_do_not_depend_on_the_cameras_scales(capture, scale):
    _, P, _, x, _ = capture
    x = x + np.where(np.isnan(x), 0, np.random.default_rng(0).normal(0, 1.0, x.shape))
    flipped = P * np.where(np.arange(len(P)) % 2 == 0, scale, -scale)[:, None, None]
    assert np.allclose(sampson_errors(x, flipped), sampson_errors(x, P), rtol=0, atol=ZERO_NOISE_PX)


@settings(deadline=None)
@given(captures())
def test_a_planted_displacement_shows_in_the_errors(capture):
    """Control: point 0's observation in view 1 moved by PLANTED_PX across its epipolar line
    gives a reprojection error of PLANTED_PX under the true points and a Sampson error of at
    most PLANTED_PX (it lets both observations move), far above rounding."""
    _, P, X, x, _ = capture
    line = fundamental_from_cameras(P[0], P[1]) @ np.r_[x[0, 0], 1.0]
    normal = line[:2] / np.linalg.norm(line[:2])
    moved = x.copy()
    moved[1, 0] += PLANTED_PX * normal
    errors = reprojection_errors(moved, P, X)
    assert errors[1, 0] == pytest.approx(PLANTED_PX, rel=PLANTED_RTOL)
    assert np.nanmax(np.delete(errors.ravel(), N_POINTS)) <= ZERO_NOISE_PX
    first = sampson_errors(moved, P)[0]  # pair (0, 1), point 0: seen in views 0 and 1
    assert 1e3 * ZERO_NOISE_PX < first <= PLANTED_PX * (1 + PLANTED_RTOL)


def test_the_fundamental_matrix_of_two_cameras_is_the_textbook_one():
    K = np.diag([800.0, 800.0, 1.0])
    t = np.array([1.0, 0.0, 0.0])
    P0 = K @ np.c_[np.eye(3), np.zeros(3)]
    P1 = K @ np.c_[np.eye(3), t]
    F = fundamental_from_cameras(P0, P1)
    # a sideways translation: F ~ K^-T [t]x K^-1, epipolar lines horizontal
    expected = np.linalg.inv(K).T @ np.array([[0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]) @ np.linalg.inv(K)
    expected /= np.linalg.norm(expected)
    assert np.allclose(F, expected, atol=F_ENTRY_TOL) or np.allclose(F, -expected, atol=F_ENTRY_TOL)


@pytest.mark.parametrize(
    "P, message",
    [
        (np.zeros((2, 3, 3)), r"P: expected shape \(n_images, 3, 4\)"),
        (np.full((2, 3, 4), np.nan), "P: expected finite cameras"),
    ],
)
def test_bad_cameras_are_value_errors(P, message):
    with pytest.raises(ValueError, match=message):
        krt_from_cameras(P)
    with pytest.raises(ValueError, match=message):
        sampson_errors(np.zeros((2, 1, 2)), P)


def test_cameras_with_one_centre_have_no_fundamental_matrix():
    P0 = np.c_[np.eye(3), np.zeros(3)]
    P1 = np.c_[rotation_from_axis_angle([0.0, 1.0, 0.0], 0.3), np.zeros(3)]
    with pytest.raises(ValueError, match="distinct centres"):
        fundamental_from_cameras(P0, P1)
    with pytest.raises(ValueError, match="views 0 and 1 see common tracks but their cameras"):
        sampson_errors(np.zeros((2, 1, 2)), np.stack([P0, P1]))
    assert sampson_errors(np.zeros((2, 1, 2)), np.stack([P0, P1]), skip_shared_centres=True).size == 0


def test_a_camera_at_infinity_is_a_value_error():
    P = np.zeros((1, 3, 4))
    P[0, :, :3] = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 0]]
    P[0, 2, 3] = 1.0
    with pytest.raises(ValueError, match=r"P\[0\]: expected a finite camera"):
        krt_from_cameras(P)


@pytest.mark.parametrize(
    "x, message",
    [
        (np.zeros((3, 4, 2)), r"x: expected shape \(2, n_points, 2\)"),
        (np.array([[[np.nan, 0.0]], [[0.0, 0.0]]]), "both coordinates NaN where unseen"),
        (np.array([[[np.inf, 0.0]], [[0.0, 0.0]]]), "finite positions"),
    ],
)
def test_bad_tracks_are_value_errors(x, message):
    P = np.tile(np.c_[np.eye(3), np.zeros(3)], (2, 1, 1))
    with pytest.raises(ValueError, match=message):
        sampson_errors(x, P)
    with pytest.raises(ValueError, match=message):
        reprojection_errors(x, P)


def test_scene_points_of_the_wrong_shape_are_a_value_error():
    P = np.tile(np.c_[np.eye(3), np.zeros(3)], (2, 1, 1))
    with pytest.raises(ValueError, match=r"X: expected shape \(1, 3\) or \(1, 4\)"):
        reprojection_errors(np.zeros((2, 1, 2)), P, np.zeros((2, 3)))
