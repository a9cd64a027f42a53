"""Feature tracks (selfcal.datasets._tracks): union-find over pairwise matches recovers drawn
tracks exactly, drops and counts the inconsistent ones, merges features at one position; from
images, the tracks of a known warp follow the warp."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from selfcal.datasets import Tracks, tracks_from_images, tracks_from_matches

#: Sizes of the drawn captures: views, tracks, views per track.
VIEW_COUNTS = st.integers(2, 6)
TRACK_COUNTS = st.integers(1, 40)
SEEDS = st.integers(0, 2**32 - 1)
#: The synthetic image of the image-based check: a smooth random texture (blurred noise),
#: textured enough for SIFT, and a homography close to a similarity (a view a little turned).
IMAGE_SIZE = (320, 240)
TEXTURE_BLUR_PX = 2.0
WARP = np.array([[0.97, -0.12, 18.0], [0.10, 0.98, -9.0], [2e-5, -3e-5, 1.0]])
#: Median and 95th-percentile distance (px) of the second view's track positions from the
#: warped first-view positions: SIFT localises the features of a smooth texture and of its
#: interpolated warp to about a tenth of a pixel; a half-pixel error of convention in both
#: coordinates would move them by 0.7 px, a wrong match by pixels.
WARP_MEDIAN_PX = 0.25
WARP_P95_PX = 0.5
#: Fewest tracks the textured pair must give (a few hundred features agree with the warp).
MIN_WARP_TRACKS = 50


def _drawn_capture(seed: int, n_images: int, n_tracks: int):
    """Features of n_images views and pairwise matches from n_tracks drawn tracks: each track
    a random subset of >= 2 views, its matches a random chain through them (so union-find must
    join transitively), features shuffled in each view. Returns features, matches and the true
    tracks as sets of (view, position)."""
    rng = np.random.default_rng([seed, n_images, n_tracks])
    members = []
    for _ in range(n_tracks):
        size = int(rng.integers(2, n_images + 1))
        members.append(np.sort(rng.choice(n_images, size=size, replace=False)))
    positions = [[] for _ in range(n_images)]
    node = {}
    for track, views in enumerate(members):
        for v in views:
            node[(track, int(v))] = len(positions[v])
            positions[v].append(rng.uniform(0, 1000, size=2))
    perms = [rng.permutation(len(p)) for p in positions]
    inverse = [np.argsort(p) for p in perms]
    features = [np.array(p).reshape(-1, 2)[perm] for p, perm in zip(positions, perms, strict=True)]
    matches: dict[tuple[int, int], list[tuple[int, int]]] = {}
    truth = set()
    for track, views in enumerate(members):
        chain = rng.permutation(views)
        for a, b in zip(chain[:-1], chain[1:], strict=True):
            i, j = sorted((int(a), int(b)))
            matches.setdefault((i, j), []).append(
                (int(inverse[i][node[(track, i)]]), int(inverse[j][node[(track, j)]]))
            )
        truth.add(frozenset((int(v), tuple(positions[v][node[(track, int(v))]])) for v in views))
    return features, {k: np.array(v) for k, v in matches.items()}, truth


def _as_sets(tracks: Tracks) -> set[frozenset]:
    return {
        frozenset((k, tuple(tracks.x[k, p])) for k in np.flatnonzero(tracks.seen[:, p]))
        for p in range(tracks.x.shape[1])
    }


@settings(deadline=None)
@given(seed=SEEDS, n_images=VIEW_COUNTS, n_tracks=TRACK_COUNTS)
def test_drawn_tracks_are_recovered_exactly(seed, n_images, n_tracks):
    features, matches, truth = _drawn_capture(seed, n_images, n_tracks)
    tracks = tracks_from_matches(features, matches)
    assert tracks.dropped == 0
    assert _as_sets(tracks) == truth
    assert tracks.x.shape == (n_images, n_tracks, 2)
    for k in range(n_images):
        seen = tracks.seen[k]
        assert np.array_equal(tracks.x[k, seen], features[k][tracks.feature_index[k, seen]])
        assert np.all(np.isnan(tracks.x[k, ~seen]))
    assert sum(m for _, _, m in tracks.pairs) == sum(len(v) for v in matches.values())


@settings(deadline=None)
@given(seed=SEEDS, n_images=st.integers(3, 6), n_tracks=st.integers(2, 40))
def test_a_match_joining_two_tracks_in_one_view_drops_the_joined_track(seed, n_images, n_tracks):
    """Control: link two tracks that are seen in a common view; their union holds two image
    points of that view, is dropped and counted, and the other tracks stay."""
    features, matches, truth = _drawn_capture(seed, n_images, n_tracks)
    clean = tracks_from_matches(features, matches)
    views = [set(np.flatnonzero(clean.seen[:, p]).tolist()) for p in range(clean.x.shape[1])]
    linked = [(p, q) for p in range(len(views)) for q in range(p + 1, len(views))
              if views[p] & views[q]]
    assume(linked)
    p, q = linked[0]
    common = min(views[p] & views[q])
    other = min(views[q] - {common})
    ends = {common: clean.feature_index[common, p], other: clean.feature_index[other, q]}
    i, j = sorted((common, other))
    planted = {key: np.asarray(value) for key, value in matches.items()}
    planted[(i, j)] = np.vstack([planted.get((i, j), np.zeros((0, 2), np.int64)),
                                 [[ends[i], ends[j]]]]).astype(np.int64)
    tracks = tracks_from_matches(features, planted)
    assert tracks.dropped == 1
    tracks_p_q = {t for t in truth if t in _as_sets(clean)} - _as_sets(tracks)
    assert len(tracks_p_q) == 2
    assert _as_sets(tracks) == truth - tracks_p_q


def test_features_at_one_position_are_one_image_point():
    """SIFT repeats a keypoint per orientation: two features at one position of view 0, each
    matched to a different view, give one three-view track, not two."""
    features = [np.array([[5.0, 6.0], [5.0, 6.0], [9.0, 9.0]]), np.array([[1.0, 2.0]]),
                np.array([[3.0, 4.0]])]
    matches = {(0, 1): np.array([[0, 0]]), (0, 2): np.array([[1, 0]])}
    tracks = tracks_from_matches(features, matches)
    assert tracks.dropped == 0 and tracks.x.shape == (3, 1, 2)
    assert tracks.feature_index[:, 0].tolist() == [0, 0, 0]
    assert np.array_equal(tracks.x[:, 0], [[5.0, 6.0], [1.0, 2.0], [3.0, 4.0]])


def test_min_views_keeps_only_longer_tracks():
    features = [np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[2.0, 2.0], [3.0, 3.0]]),
                np.array([[4.0, 4.0]])]
    matches = {(0, 1): np.array([[0, 0], [1, 1]]), (1, 2): np.array([[0, 0]])}
    assert tracks_from_matches(features, matches).x.shape[1] == 2
    three = tracks_from_matches(features, matches, min_views=3)
    assert three.x.shape[1] == 1 and three.seen[:, 0].all()


def test_no_matches_give_no_tracks():
    tracks = tracks_from_matches([np.zeros((3, 2)) + [[0, 0], [1, 0], [2, 0]]] * 2, {})
    assert tracks.x.shape == (2, 0, 2) and tracks.dropped == 0 and tracks.pairs == ()


@pytest.mark.parametrize(
    "features, matches, message",
    [
        ([np.zeros((2, 3))], {}, r"features\[0\]: expected shape \(n_features, 2\)"),
        ([np.array([[np.nan, 0.0]])], {}, "finite pixel positions"),
        ([np.zeros((1, 2)), np.ones((1, 2))], {(0, 0): [[0, 0]]}, "distinct views"),
        ([np.zeros((1, 2)), np.ones((1, 2))], {(0, 2): [[0, 0]]}, "distinct views in 0..1"),
        ([np.zeros((1, 2)), np.ones((1, 2))], {(0, 1): [[0, 1]]}, "indices in 0..0 of view 1"),
        ([np.zeros((1, 2)), np.ones((1, 2))], {(0, 1): [[0.5, 0]]}, "integer array"),
    ],
)
def test_bad_matches_are_value_errors_naming_what_came(features, matches, message):
    with pytest.raises(ValueError, match=message):
        tracks_from_matches(features, matches)


@pytest.mark.parametrize("min_views", [0, -1, 1.5, True])
def test_bad_min_views_is_a_value_error(min_views):
    with pytest.raises(ValueError, match="min_views: expected an integer >= 1"):
        tracks_from_matches([np.zeros((1, 2))], {}, min_views=min_views)


def _texture(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    noise = rng.uniform(0, 255, size=(IMAGE_SIZE[1], IMAGE_SIZE[0])).astype(np.float32)
    smooth = cv2.GaussianBlur(noise, (0, 0), TEXTURE_BLUR_PX)
    smooth = (smooth - smooth.min()) / (smooth.max() - smooth.min()) * 255
    return np.round(smooth).astype(np.uint8)


@pytest.mark.parametrize("seed", [0, 1])
def test_tracks_from_images_follow_a_known_warp(seed):
    image = _texture(seed)
    warped = cv2.warpPerspective(image, WARP, IMAGE_SIZE, flags=cv2.INTER_CUBIC)
    tracks = tracks_from_images([image, warped])
    assert tracks.x.shape[1] >= MIN_WARP_TRACKS and tracks.dropped >= 0
    assert tracks.pairs and tracks.pairs[0][:2] == (0, 1)
    # OpenCV's warpPerspective maps pixel centres to pixel centres: x_1 = H x_0 in OpenCV's
    # keypoint convention, (0, 0) the centre of the top-left pixel
    x0 = np.c_[tracks.x[0], np.ones(tracks.x.shape[1])] @ WARP.T
    distance = np.linalg.norm(x0[:, :2] / x0[:, 2:] - tracks.x[1], axis=1)
    assert np.median(distance) <= WARP_MEDIAN_PX
    assert np.percentile(distance, 95) <= WARP_P95_PX


def test_control_unrelated_images_give_no_tracks():
    tracks = tracks_from_images([_texture(0), _texture(1)])
    assert tracks.x.shape[1] == 0 and tracks.pairs == ()


@pytest.mark.parametrize(
    "images, message",
    [
        ([np.zeros((8, 8), np.uint8)], "at least 2 images"),
        ([np.zeros((8, 8), np.float32)] * 2, r"images\[0\]: expected a grayscale uint8"),
        ([np.zeros((8, 8, 3), np.uint8)] * 2, r"shape \(8, 8, 3\)"),
    ],
)
def test_bad_images_are_value_errors(images, message):
    with pytest.raises(ValueError, match=message):
        tracks_from_images(images)


@pytest.mark.parametrize(
    "option, value, message",
    [
        ("ratio", 0.0, "ratio: expected a finite number > 0"),
        ("ransac_threshold", float("nan"), "ransac_threshold"),
        ("contrast_threshold", -1.0, "contrast_threshold"),
        ("min_inliers", 6, "min_inliers: expected an integer >= 7"),
    ],
)
def test_bad_options_are_value_errors(option, value, message):
    with pytest.raises(ValueError, match=message):
        tracks_from_images([_texture(0)] * 2, **{option: value})
