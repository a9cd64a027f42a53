"""Partial tracks with outliers (selfcal/images/_tracks.py) through calibrate_images."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import selfcal
from selfcal.images._tracks import (
    MIN_COMMON_POINTS,
    PAIR_REASONS,
    _consensus,
    inlier_threshold,
    pair_geometry,
    rejected_observations,
    sampson_distance,
)
from selfcal.testing import strategies
from tests.strategies import exact_tolerance

#: Wrong matches put this far (px, relative to w + h) from their true position: far outside
#: the inlier threshold (1e-3 of w + h).
OUTLIER_OFFSET = 0.05


@pytest.mark.parametrize("method", ["kruppa", "quadric", "quadric_rank3"])
@settings(deadline=None, max_examples=max(10, settings.default.max_examples // 8),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(capture=strategies.image_captures_with_unseen())
def test_every_route_is_exact_at_zero_noise_on_partial_tracks(method: str, capture: strategies.ImageCapture) -> None:
    """Drawn captures whose images each miss a share of the points: no refusal and the true K."""
    res = selfcal.calibrate_images(capture.x, method, image_size=capture.image_size, robust=True)
    assert res.status == "ok" and res.tracks is not None
    assert all(p["reason"] == "" and p["outliers"] == 0 for p in res.tracks.pairs)
    error = np.max(np.abs(res.K - capture.K)) / capture.K[0, 0]
    # partial tracks give K to the rounding of the chain, as complete ones do
    assert error <= exact_tolerance(capture.image_size, float(res.gap))


#: A wrong match is an outlier of a pair only when it is off its epipolar line: each is
#: displaced across every epipolar line through its true position (the direction farthest from
#: all of them), and it must end at least this many inlier thresholds from each.
DETECTABLE_MARGIN = 3.0


def _displacements(capture: strategies.ImageCapture, view: int, wrong: np.ndarray, length: float) -> np.ndarray:
    """Offsets (len(wrong), 2) of ``length`` px across the epipolar lines in ``view`` of the
    points ``wrong`` from every other view (the exact F of the true pixels)."""
    x = capture.x
    normals = []
    for j in range(x.shape[0]):
        if j == view:
            continue
        common = np.flatnonzero(~np.isnan(x[j, :, 0]) & ~np.isnan(x[view, :, 0]))
        F = selfcal.images.fundamental_from_points(x[j, common], x[view, common])  # x_v^T F x_j = 0
        lines = np.c_[x[j, wrong], np.ones(wrong.size)] @ F.T
        normals.append(lines[:, :2] / np.linalg.norm(lines[:, :2], axis=1, keepdims=True))
    n = np.stack(normals, axis=1)  # (len(wrong), n - 1, 2)
    angles = np.linspace(0.0, np.pi, 361)
    u = np.stack([np.cos(angles), np.sin(angles)], axis=-1)  # (361, 2)
    across = np.min(np.abs(np.einsum("wjc,ac->waj", n, u)), axis=-1)  # (len(wrong), 361)
    return length * u[np.argmax(across, axis=1)]


@settings(deadline=None, max_examples=max(8, settings.default.max_examples // 10),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(capture=strategies.image_captures_with_unseen(), data=st.data())
def test_outliers_are_counted_and_never_used(capture: strategies.ImageCapture, data: st.DataObject) -> None:
    """Wrong matches in one view, each off its epipolar line in every pair: every pair with the
    view names them as outliers, the view's outliers are counted, and K is still exact (the
    linear steps see inliers only)."""
    x = capture.x.copy()
    n = x.shape[0]
    view = data.draw(st.integers(0, n - 1))
    size = capture.image_size
    threshold = inlier_threshold(size)
    wrong = np.arange(2, 8)  # always-seen points
    x[view, wrong] += _displacements(capture, view, wrong, OUTLIER_OFFSET * (size[0] + size[1]))
    for j in range(n):  # the construction's premise: far from every epipolar line
        if j != view:
            F = selfcal.images.fundamental_from_points(capture.x[j, :20], capture.x[view, :20])
            # where the epipolar lines of the other views cross at a point at wide angles, no
            # displacement of that length leaves it far from all of them: such a draw carries no
            # detectable wrong match and says nothing of the routes (excluded, not failed)
            assume(np.all(sampson_distance(F, capture.x[j, wrong], x[view, wrong]) > DETECTABLE_MARGIN * threshold))
    for method in ("kruppa", "quadric"):
        res = selfcal.calibrate_images(x, method, image_size=size, robust=True)
        assert res.tracks is not None
        for pair in res.tracks.pairs:
            if view in pair["views"]:
                assert pair["outliers"] >= wrong.size
        assert res.tracks.views[view]["outliers"] >= wrong.size
        error = np.max(np.abs(res.K - capture.K)) / capture.K[0, 0]
        assert error <= exact_tolerance(size, float(res.gap))


def _four_views() -> np.ndarray:
    """Four views (640 x 480 px, f = 700) of 60 points, every point seen in every view."""
    rng = np.random.default_rng(4)
    K = np.array([[700.0, 0.0, 320.0], [0.0, 700.0, 240.0], [0.0, 0.0, 1.0]])
    X = rng.uniform(-1, 1, (60, 3)) + [0.0, 0.0, 6.0]
    x = []
    for angle, c in zip((0.0, 0.2, -0.25, 0.3), ([0, 0, 0], [1, 0.2, 0], [-0.8, 0.5, 0.3], [0.3, -1, 0.2]), strict=True):
        R = selfcal.geometry.rotation_from_axis_angle(np.array([0.3, 1.0, 0.1]) / np.linalg.norm([0.3, 1.0, 0.1]), angle)
        p = (X - np.asarray(c, dtype=float)) @ R.T @ K.T
        x.append(p[:, :2] / p[:, 2:])
    return np.array(x)


def test_a_pair_without_enough_common_points_carries_no_equation() -> None:
    x = _four_views()
    x[0, 30:] = np.nan  # views 0 and 1 share points 25..29; the others share 30 or more
    x[1, :25] = np.nan
    geometry = pair_geometry(x, inlier_threshold((640.0, 480.0)))
    reasons = dict(zip(map(tuple, geometry.pairs.tolist()), geometry.reason, strict=True))
    assert geometry.common[0] < MIN_COMMON_POINTS and reasons[(0, 1)] == PAIR_REASONS[1]
    assert geometry.common.tolist() == [5, 30, 30, 35, 35, 60]
    assert all(r == "" for p, r in reasons.items() if p != (0, 1))


def test_ransac_is_repeatable() -> None:
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 600, (3, 40, 2))
    a = pair_geometry(x, 2.0)
    b = pair_geometry(x, 2.0)
    assert a.reason == b.reason and np.array_equal(a.inliers, b.inliers)


def test_the_pair_geometry_of_a_capture_is_computed_once() -> None:
    """The same capture (by its bytes) gives the same read-only geometry; another capture, or
    another threshold, its own."""
    x = _four_views()
    threshold = inlier_threshold((640.0, 480.0))
    first = pair_geometry(x, threshold)
    assert pair_geometry(x.copy(), threshold) is first
    assert not first.F.flags.writeable and not first.inliers.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        first.inliers[0, 0] = False
    moved = x.copy()
    moved[0, 0, 0] += 1.0
    assert pair_geometry(moved, threshold) is not first
    assert pair_geometry(x, 2 * threshold) is not first


#: Every array a calibration carries, by name.
CALIBRATION_FIELDS = ("K", "params", "std", "valid", "status", "start", "residual", "inconsistency", "gap")


@pytest.mark.parametrize("bundle", [False, True])
@settings(deadline=None, max_examples=max(4, settings.default.max_examples // 15),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(capture=strategies.image_captures())
def test_the_robust_route_gives_the_shapes_of_the_complete_route(bundle: bool, capture: strategies.ImageCapture) -> None:
    """One capture through the robust route and through the complete-tracks route: every field
    has one type and shape on both (a 0-d array where the capture is one), so a caller reads
    them alike."""
    kwargs = dict(image_size=capture.image_size, sigma=1.0, bundle=bundle)
    complete = selfcal.calibrate_images(capture.x, "kruppa", robust=False, **kwargs)
    robust = selfcal.calibrate_images(capture.x, "kruppa", robust=True, **kwargs)
    assume(bool(complete.valid))  # a refusal of the complete route raises on the robust one too
    for name in CALIBRATION_FIELDS:
        expected, got = np.shape(getattr(complete, name)), np.shape(getattr(robust, name))
        assert got == expected, f"{name}: {got} on the robust route, {expected} on the complete one"
        assert type(getattr(robust, name)) is type(getattr(complete, name)), name


#: A drawn capture (5 views of 100 points, 440 px square images, points within ~130 px) whose
#: view 0 has wrong matches at points 2..7, each more than 3 thresholds off its epipolar lines
#: in every pair; the loose pair (0, 4)'s RANSAC consensus accommodates two of them.
LOOSE_PAIR_CAPTURE = Path(__file__).parent / "data" / "tracks_wrong_match_in_a_loose_pair.npz"
LOOSE_PAIR = (0, 4)


def test_a_wrong_match_that_a_loose_pair_accommodates_leaves_every_pair() -> None:
    """The pinned capture: RANSAC's consensus of the loose pair holds wrong matches (the
    control: what the pair alone decides), the other pairs of the view reject them, so they
    leave the pair, and both routes give the true K."""
    data = np.load(LOOSE_PAIR_CAPTURE)
    x, K, size, view = data["x"], data["K"], tuple(data["image_size"]), int(data["view"])
    wrong = np.arange(2, 8)
    threshold = inlier_threshold(size)
    i, j = LOOSE_PAIR
    both = np.flatnonzero(~np.isnan(x[i, :, 0]) & ~np.isnan(x[j, :, 0]))
    alone = _consensus(x[i, both], x[j, both], threshold)
    assert alone is not None and np.any(alone[np.isin(both, wrong)])
    geometry = pair_geometry(x, threshold)
    for k, pair in enumerate(geometry.pairs):
        if view in pair:
            assert not np.any(geometry.inliers[k, wrong]), tuple(pair)
    for method in ("kruppa", "quadric"):
        res = selfcal.calibrate_images(x, method, image_size=size, robust=True)
        error = np.max(np.abs(res.K - K)) / K[0, 0]
        assert error <= exact_tolerance(size, float(res.gap)), method


def test_an_observation_most_of_its_pairs_reject_is_an_outlier_of_its_view() -> None:
    """Point 0 is wrong in view 0 of four views and one pair, (0, 3), accommodates it: view 0's
    observation is rejected by 2 of its 3 pairs and is out; view 1's, 2's and 3's by 1 of 3
    and stay. With three views, a rejected match is a tie: both observations stay."""
    seen = np.ones((4, 3), dtype=bool)
    pairs = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)])
    inliers = np.ones((6, 3), dtype=bool)
    inliers[[0, 1], 0] = False
    used = np.ones(6, dtype=bool)
    wrong = rejected_observations(pairs, inliers, used, seen)
    assert wrong[:, 0].tolist() == [True, False, False, False]
    assert not np.any(wrong[:, 1:])
    unused = used.copy()
    unused[2] = False  # (0, 3) carries no equation: 2 of 2 reject view 0's, still out
    assert rejected_observations(pairs, inliers, unused, seen)[:, 0].tolist() == [True, False, False, False]
    three_pairs = np.array([(0, 1), (0, 2), (1, 2)])
    three_inliers = np.ones((3, 3), dtype=bool)
    three_inliers[0, 0] = False  # (0, 1) rejects point 0; (0, 2) and (1, 2) keep it
    tie = rejected_observations(three_pairs, three_inliers, np.ones(3, dtype=bool), seen[:3])
    assert not np.any(tie)
