"""The shipped captures (selfcal.datasets.load): shapes and NaN conventions, agreement with the
originators' files shipped beside them, the ground truth against the tracks, the measured
facts of their motions, and the rings' tracks remade from the shipped images."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

import selfcal.datasets as ds
from selfcal._validation import EPS
from selfcal.datasets._build import cameras_from_par, matrix_from_text
from selfcal.datasets._load import data_file

RINGS = ("temple-sparse-ring", "dino-sparse-ring")
WITH_CAMERAS = (*RINGS, "model-house")

#: Fewest views of a shipped track: two for tracks joined from pairwise matches; VGG's house
#: lists only points matched in at least three views.
MIN_VIEWS = {"fountain-p11": 2, "temple-sparse-ring": 2, "dino-sparse-ring": 2, "model-house": 3}
#: Views that see no track: the untextured dino's view 6 (index 5) has too few matches that
#: agree with an F in any pair (its catalogue entry says so).
VIEWS_WITHOUT_TRACKS = {"dino-sparse-ring": [5]}

#: Bounds on the Sampson errors (px) of the tracks under the published cameras. The features
#: are located to a few tenths of a pixel (SIFT on sharp 640x480 images; the house's Harris
#: corners, which VGG's own reconstruction fits to 0.27-0.51 px), so the median of a right
#: track set under right cameras lies well below half a pixel; the union of pairwise matches
#: carries some wrong ones, which the 95th percentile allows up to 2 px. Cameras in the wrong
#: order (the control) give medians of several pixels.
SAMPSON_MEDIAN_BOUND_PX = 0.5
SAMPSON_P95_BOUND_PX = 2.0

#: Tracks with a Sampson error below this (px) at zero shift are the ones whose pixel
#: convention is measured (the outliers of the union would only add noise to the RMS).
ORIGIN_INLIER_PX = 1.0
#: Grid step (px) of the shift along which the temple's RMS Sampson error is scanned, and the
#: largest distance of its minimum from 0 that still says "no shift": a quarter pixel, half of
#: the half-pixel alternative (OpenCV's centre-of-pixel (0, 0) against the corner convention).
ORIGIN_STEP_PX = 0.0625
ORIGIN_TOL_PX = 0.25

#: Remade tracks (tracks_from_images on the shipped images) against the shipped ones.
#: OpenCV's SIFT and matcher differ a little between versions and builds (float rounding in
#: the scale space and SIMD descriptor distances flip a few ratio tests and USAC samples), so
#: the comparison is robust: a shipped track counts as recovered when one remade track holds
#: at least two of its observations, each within POSITION_TOL_PX of the shipped position.
#: The same keypoint refined from the same pixels differs between builds by float32 rounding
#: (about 1e-4 px), far below the tolerance; two different keypoints are pixels apart.
POSITION_TOL_PX = 0.01
RECOVERED_SHARE = 0.9
COUNT_RATIO_TOL = 0.1

#: Relative agreement of P with K [R t] recomputed from the shipped *_par.txt: the same
#: products of the same parsed numbers, up to the order of summation (a few eps per entry of
#: |K| |[R t]|).
PRODUCT_TOL = 16 * EPS
#: The K factors of the rings' cameras against their published K: RQ is backward stable, so
#: they agree to rounding when R is orthonormal; the published R are orthonormal only to
#: their printed digits (the dino's to about 1e-6), and K's relative error follows that
#: departure (a factor of a few for the RQ of K R); the rounding floor covers exact R.
KRQ_FACTOR = 4.0
KRQ_FLOOR = 1e3 * EPS

#: VGG's stated reprojection error of its 3-D points in its cameras, per view: 0.27 to 0.51
#: px (the shared datasets README), printed to two decimals: the per-view mean distances
#: round to those ends (half a unit of the last digit, plus float noise).
HOUSE_REPROJECTION_RANGE_PX = (0.27, 0.51)
HOUSE_F_RANGE_PX = (594, 673)
PRINTED_HALF_UNIT = 0.005 + 1e-9
PRINTED_HALF_UNIT_INTEGER = 0.5 + 1e-9

#: The measured motions (the shared datasets README): the fountain's rotations relative to
#: view 0, from essential matrices with the given K, turn by 9 to 96 degrees (whole degrees)
#: about nearly the image's vertical. The essential matrix fixes the axis of a small rotation
#: least well (the 9-degree one is about 11 degrees off the vertical, the others within 8), so
#: the axes are held within 12 degrees of the vertical.
FOUNTAIN_ANGLE_RANGE_DEG = (9, 96)
FOUNTAIN_AXIS_TOL_DEG = 12.0
ESSENTIAL_RANSAC_PX = 1.0
ESSENTIAL_CONFIDENCE = 0.999
#: The temple's ring (views 1-11) turns about one axis to rounding: its published rotations
#: are printed to 17 digits, so their relative axes agree to a small multiple of eps over the
#: sine of the smallest angle (23 degrees); 1e-9 rad is far above that and far below any real
#: departure. Views 12-16 are the flipped set: their axes lie far from the ring's (more than
#: 45 degrees).
RING_AXIS_TOL_RAD = 1e-9
FLIPPED_AXIS_MIN_DEG = 45.0
#: The model house's rotations share nearly one axis: within 5 degrees of the first.
HOUSE_AXIS_TOL_DEG = 5.0


@pytest.fixture(scope="module", params=ds.NAMES)
def dataset(request: pytest.FixtureRequest) -> ds.Dataset:
    return ds.load(request.param)


def test_names_are_the_four_captures():
    assert ds.names() == ds.NAMES
    assert set(ds.NAMES) == {"fountain-p11", "temple-sparse-ring", "dino-sparse-ring", "model-house"}


@pytest.mark.parametrize("bad", ["fountain", "", "MODEL-HOUSE", None, 3])
def test_an_unknown_name_is_a_value_error_naming_the_valid_names(bad):
    with pytest.raises(ValueError, match="expected one of") as info:
        ds.load(bad)
    for name in ds.NAMES:
        assert repr(name) in str(info.value)
    assert repr(bad) in str(info.value)


@pytest.mark.parametrize("name", ["fountain-p11", "model-house"])
def test_images_of_a_capture_without_images_are_a_value_error(name):
    with pytest.raises(ValueError, match="comes without images") as info:
        ds.load_images(name)
    for ring in RINGS:
        assert repr(ring) in str(info.value)


def test_shapes_and_dtypes(dataset: ds.Dataset):
    n, N = dataset.n_images, dataset.n_points
    assert dataset.x.shape == (n, N, 2) and dataset.x.dtype == np.float64
    assert dataset.feature_index.shape == (n, N) and dataset.feature_index.dtype == np.int64
    assert len(dataset.views) == n
    if dataset.K is not None:
        assert dataset.K.shape == (3, 3) and dataset.K[2, 2] == 1.0
    if dataset.P is not None:
        assert dataset.P.shape == (n, 3, 4)
        assert dataset.K_views is not None and dataset.K_views.shape == (n, 3, 3)
    else:
        assert dataset.K_views is None
    if dataset.R is not None:
        assert dataset.R.shape == (n, 3, 3) and dataset.t is not None and dataset.t.shape == (n, 3)
    if dataset.X is not None:
        assert dataset.X.shape == (N, 3)
    assert dataset.name in ds.NAMES
    assert dataset.citation and dataset.source and dataset.terms and dataset.pixel_origin


def test_ground_truth_present_where_published():
    present = {
        name: tuple(getattr(ds.load(name), f) is not None for f in ("K", "P", "R", "X"))
        for name in ds.NAMES
    }
    assert present == {
        "fountain-p11": (True, False, False, False),
        "temple-sparse-ring": (True, True, True, False),
        "dino-sparse-ring": (True, True, True, False),
        "model-house": (False, True, False, True),
    }


def test_nan_exactly_where_unseen(dataset: ds.Dataset):
    unseen = np.isnan(dataset.x)
    assert np.array_equal(unseen[..., 0], unseen[..., 1]), "one coordinate NaN without the other"
    assert np.array_equal(~unseen[..., 0], dataset.seen)
    assert np.array_equal(dataset.seen, dataset.feature_index >= 0)
    assert np.all(dataset.feature_index >= -1)
    assert np.all(np.isfinite(dataset.x[dataset.seen]))


def test_every_track_is_seen_in_enough_views_and_every_view_sees_tracks(dataset: ds.Dataset):
    per_track = dataset.seen.sum(axis=0)
    assert per_track.min() >= MIN_VIEWS[dataset.name]
    empty = np.flatnonzero(dataset.seen.sum(axis=1) == 0).tolist()
    assert empty == VIEWS_WITHOUT_TRACKS.get(dataset.name, [])


def test_no_feature_or_image_point_belongs_to_two_tracks(dataset: ds.Dataset):
    for k in range(dataset.n_images):
        used = dataset.feature_index[k][dataset.seen[k]]
        assert len(np.unique(used)) == len(used), f"view {k}: a feature in two tracks"
        positions = dataset.x[k][dataset.seen[k]]
        assert len(np.unique(positions, axis=0)) == len(positions), f"view {k}: a point twice"


def test_positions_lie_in_the_image(dataset: ds.Dataset):
    width, height = dataset.image_size
    seen = dataset.x[dataset.seen]
    # the image's extent under either half-pixel convention: [-0.5, size + 0.5]
    assert np.all(seen[:, 0] >= -0.5) and np.all(seen[:, 0] <= width + 0.5)
    assert np.all(seen[:, 1] >= -0.5) and np.all(seen[:, 1] <= height + 0.5)


def test_arrays_are_read_only_and_the_dataset_frozen(dataset: ds.Dataset):
    with pytest.raises(ValueError, match="read-only"):
        dataset.x[0, 0, 0] = 0.0
    if dataset.P is not None:
        with pytest.raises(ValueError, match="read-only"):
            dataset.P[0, 0, 0] = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        dataset.name = "other"  # type: ignore[misc]


def test_the_package_ships_the_attribution_and_the_originators_readmes():
    attribution = data_file("ATTRIBUTION.md").read_text(encoding="utf-8")
    for name in ds.NAMES:
        assert f"`{name}`" in attribution
    for author in ("Strecha", "Seitz", "Visual Geometry Group"):
        assert author in attribution
    assert "MIT licence does not cover them" in attribution
    for path in (("temple-sparse-ring", "README.txt"), ("dino-sparse-ring", "README.txt"),
                 ("model-house", "README-2D"), ("model-house", "README-3D")):
        assert data_file(*path).is_file(), path
    assert "templeSparseRing" in data_file("temple-sparse-ring", "README.txt").read_text()
    assert "dinoSparseRing" in data_file("dino-sparse-ring", "README.txt").read_text()


def test_citations_name_their_authors():
    assert "Strecha" in ds.load("fountain-p11").citation
    for ring in RINGS:
        assert "Seitz" in ds.load(ring).citation and "CVPR" in ds.load(ring).citation
    assert "Visual Geometry Group" in ds.load("model-house").citation


# --- the ground truth against the originators' files -------------------------------------


def test_the_fountain_K_is_K_txt():
    fountain = ds.load("fountain-p11")
    shipped = matrix_from_text(data_file("fountain-p11", "K.txt").read_text(), (3, 3), "K.txt")
    assert fountain.K is not None
    assert np.array_equal(fountain.K, shipped)
    # the values the release states
    assert (fountain.K[0, 0], fountain.K[1, 1], fountain.K[0, 2], fountain.K[1, 2]) == (
        2759.48, 2764.16, 1520.69, 1006.81,
    )


@pytest.mark.parametrize("name", RINGS)
def test_the_rings_cameras_are_K_R_t_of_their_par_file(name):
    ring = ds.load(name)
    par = f"{'templeSR' if name.startswith('temple') else 'dinoSR'}_par.txt"
    views, K, R, t = cameras_from_par(data_file(name, par).read_text(), par)
    assert views == ring.views
    assert ring.K is not None and ring.P is not None and ring.R is not None and ring.t is not None
    assert np.array_equal(ring.K, K[0]) and np.all(K == K[0])
    assert np.array_equal(ring.R, R) and np.array_equal(ring.t, t)
    product = K @ np.concatenate([R, t[:, :, None]], axis=2)
    scale = np.linalg.norm(K[0], 2) * np.linalg.norm(np.concatenate([R, t[:, :, None]], 2), 2, axis=(1, 2))
    assert np.all(np.abs(ring.P - product).max(axis=(1, 2)) <= PRODUCT_TOL * scale)


@pytest.mark.parametrize("name", RINGS)
def test_the_rings_cameras_factor_to_the_published_K(name):
    ring = ds.load(name)
    assert ring.R is not None and ring.K is not None and ring.K_views is not None
    departure = np.abs(np.swapaxes(ring.R, 1, 2) @ ring.R - np.eye(3)).max()
    tol = max(KRQ_FLOOR, KRQ_FACTOR * departure) * np.linalg.norm(ring.K, 2)
    assert np.abs(ring.K_views - ring.K).max() <= tol
    _, R, _ = ds.krt_from_cameras(ring.P)
    assert np.abs(R - ring.R).max() <= max(KRQ_FLOOR, KRQ_FACTOR * departure)


def test_the_house_cameras_are_vggs_P_files():
    house = ds.load("model-house")
    assert house.P is not None
    for k, view in enumerate(house.views):
        text = data_file("model-house", f"{view}.P").read_text()
        assert np.array_equal(house.P[k], matrix_from_text(text, (3, 4), view))


def test_the_house_has_no_single_K_and_its_camera_factors_span_vggs_focal_range():
    house = ds.load("model-house")
    assert house.K is None and house.K_views is not None
    focals = house.K_views[:, [0, 1], [0, 1]]
    lo, hi = HOUSE_F_RANGE_PX
    assert abs(focals.min() - lo) <= PRINTED_HALF_UNIT_INTEGER
    assert abs(focals.max() - hi) <= PRINTED_HALF_UNIT_INTEGER


def test_the_house_tracks_reproject_under_vggs_cameras_to_the_stated_error():
    house = ds.load("model-house")
    errors = ds.reprojection_errors(house.x, house.P, house.X)
    assert np.array_equal(np.isnan(errors), ~house.seen)
    per_view = np.nanmean(errors, axis=1)
    lo, hi = HOUSE_REPROJECTION_RANGE_PX
    assert abs(per_view.min() - lo) <= PRINTED_HALF_UNIT
    assert abs(per_view.max() - hi) <= PRINTED_HALF_UNIT


#: Pairs of views with one camera centre: the temple's views 1 and 11 (one pose taken twice).
SHARED_CENTRES = {"temple-sparse-ring": [(0, 10)]}
#: Median distance (px) between the positions of a track in two views of one pose: the same
#: feature found twice, to SIFT's localisation error (a few tenths of a pixel).
SAME_POSE_MEDIAN_PX = 0.5


@pytest.mark.parametrize("name", WITH_CAMERAS)
def test_tracks_agree_with_the_published_cameras(name):
    data = ds.load(name)
    errors = ds.sampson_errors(data.x, data.P, skip_shared_centres=True)
    shared = SHARED_CENTRES.get(name, [])
    pairs_seen = sum(
        int(np.count_nonzero(data.seen[i] & data.seen[j]))
        for i in range(data.n_images) for j in range(i + 1, data.n_images) if (i, j) not in shared
    )
    assert len(errors) == pairs_seen > 0
    assert np.median(errors) < SAMPSON_MEDIAN_BOUND_PX
    assert np.percentile(errors, 95) < SAMPSON_P95_BOUND_PX


@pytest.mark.parametrize("name", WITH_CAMERAS)
def test_control_cameras_in_the_wrong_order_disagree_with_the_tracks(name):
    data = ds.load(name)
    assert data.P is not None
    errors = ds.sampson_errors(data.x, data.P[::-1], skip_shared_centres=True)
    assert np.median(errors) > 10 * SAMPSON_MEDIAN_BOUND_PX


def test_the_temple_pair_of_one_pose_has_no_epipolar_geometry_and_the_same_positions():
    temple = ds.load("temple-sparse-ring")
    with pytest.raises(ValueError, match="views 0 and 10 see common tracks but their cameras"):
        ds.sampson_errors(temple.x, temple.P)
    both = temple.seen[0] & temple.seen[10]
    assert np.count_nonzero(both) > 0
    distance = np.linalg.norm(temple.x[0, both] - temple.x[10, both], axis=1)
    assert np.median(distance) < SAME_POSE_MEDIAN_PX


def _rms_sampson(x, P, inliers, shift):
    errors = ds.sampson_errors(x + np.asarray(shift), P, skip_shared_centres=True)
    return float(np.sqrt(np.mean(errors[inliers] ** 2)))


def test_the_temple_cameras_use_the_tracks_horizontal_pixel_origin():
    """(0, 0) at the centre of the top-left pixel (OpenCV's) fits the published cameras
    better than a half-pixel shift: the horizontal shift of least RMS error lies near 0."""
    temple = ds.load("temple-sparse-ring")
    inliers = ds.sampson_errors(temple.x, temple.P, skip_shared_centres=True) < ORIGIN_INLIER_PX
    shifts = np.arange(-0.5, 0.5 + ORIGIN_STEP_PX / 2, ORIGIN_STEP_PX)
    rms = [_rms_sampson(temple.x, temple.P, inliers, (s, 0.0)) for s in shifts]
    best = shifts[int(np.argmin(rms))]
    assert abs(best) <= ORIGIN_TOL_PX
    assert rms[0] > min(rms) and rms[-1] > min(rms)


# --- the measured motions --------------------------------------------------------------


def _axes_angles(R_rel):
    rotvec = Rotation.from_matrix(R_rel).as_rotvec()
    angle = np.linalg.norm(rotvec, axis=1)
    return rotvec / angle[:, None], angle


def test_the_fountain_rotations_turn_about_nearly_the_image_vertical():
    fountain = ds.load("fountain-p11")
    assert fountain.K is not None
    rotations = []
    for j in range(1, fountain.n_images):
        both = fountain.seen[0] & fountain.seen[j]
        a, b = fountain.x[0, both], fountain.x[j, both]
        E, mask = cv2.findEssentialMat(
            a, b, fountain.K, cv2.RANSAC, ESSENTIAL_CONFIDENCE, ESSENTIAL_RANSAC_PX
        )
        _, R, _, _ = cv2.recoverPose(E, a, b, fountain.K, mask=mask)
        rotations.append(R)
    axes, angles = _axes_angles(np.array(rotations))
    degrees = np.degrees(angles)
    assert (round(degrees.min()), round(degrees.max())) == FOUNTAIN_ANGLE_RANGE_DEG
    off_vertical = np.degrees(np.arccos(np.abs(axes[:, 1])))
    assert np.all(off_vertical <= FOUNTAIN_AXIS_TOL_DEG), off_vertical


def test_the_temple_views_1_to_11_are_a_turntable_ring_and_12_to_16_turn_about_other_axes():
    temple = ds.load("temple-sparse-ring")
    assert temple.R is not None and temple.t is not None
    relative = temple.R @ temple.R[0].T
    # view 11 repeats view 1's pose
    assert np.abs(relative[10] - np.eye(3)).max() <= RING_AXIS_TOL_RAD
    assert np.abs(temple.t[10] - temple.t[0]).max() <= RING_AXIS_TOL_RAD * np.linalg.norm(temple.t[0])
    axes, _ = _axes_angles(relative[1:10])
    assert np.all(np.linalg.norm(np.cross(axes, axes[0]), axis=1) <= RING_AXIS_TOL_RAD)
    flipped, _ = _axes_angles(relative[11:16])
    apart = np.degrees(np.arccos(np.abs(flipped @ axes[0])))
    assert np.all(apart > FLIPPED_AXIS_MIN_DEG), apart


def test_the_house_rotations_share_nearly_one_axis():
    house = ds.load("model-house")
    _, R, _ = ds.krt_from_cameras(house.P)
    axes, _ = _axes_angles(R[1:] @ R[0].T)
    apart = np.degrees(np.arccos(np.clip(np.abs(axes @ axes[0]), 0.0, 1.0)))
    assert np.all(apart <= HOUSE_AXIS_TOL_DEG), apart


# --- the rings' tracks remade from the shipped images ------------------------------------


def test_the_shipped_images_are_the_rings_grayscale_views():
    for name in RINGS:
        images = ds.load_images(name)
        width, height = ds.load(name).image_size
        assert images.shape == (16, height, width) and images.dtype == np.uint8


def _recovered(shipped: ds.Dataset, remade: ds.Tracks) -> tuple[float, float]:
    """Share of the shipped tracks recovered by a remade one, and the largest distance (px)
    of a recovered observation from its shipped position."""
    owner = np.full(shipped.x.shape[:2], -1)
    distance = np.full(shipped.x.shape[:2], np.nan)
    for k in range(shipped.n_images):
        seen_remade = np.flatnonzero(remade.seen[k])
        seen_shipped = np.flatnonzero(shipped.seen[k])
        if len(seen_remade) == 0 or len(seen_shipped) == 0:
            continue
        tree = cKDTree(remade.x[k, seen_remade])
        d, nearest = tree.query(shipped.x[k, seen_shipped], distance_upper_bound=POSITION_TOL_PX)
        close = np.isfinite(d)
        owner[k, seen_shipped[close]] = seen_remade[nearest[close]]
        distance[k, seen_shipped[close]] = d[close]
    recovered = 0
    worst = 0.0
    for p in range(shipped.n_points):
        owners = owner[:, p][owner[:, p] >= 0]
        if len(owners) < 2:
            continue
        values, counts = np.unique(owners, return_counts=True)
        if counts.max() >= 2:
            recovered += 1
            chosen = owner[:, p] == values[np.argmax(counts)]
            worst = max(worst, float(np.max(distance[chosen, p])))
    return recovered / shipped.n_points, worst


@pytest.mark.parametrize("name", RINGS)
def test_the_rings_tracks_are_remade_from_the_shipped_images(name):
    shipped = ds.load(name)
    remade = ds.tracks_from_images(list(ds.load_images(name)))
    assert abs(remade.x.shape[1] - shipped.n_points) <= COUNT_RATIO_TOL * shipped.n_points
    share, worst = _recovered(shipped, remade)
    assert share >= RECOVERED_SHARE
    assert worst <= POSITION_TOL_PX


def test_control_the_remake_comparison_sees_moved_tracks():
    """Shipped tracks moved by a pixel are not recovered: the comparison can fail."""
    temple = ds.load("temple-sparse-ring")
    moved = ds.Tracks(
        x=temple.x + 1.0, feature_index=temple.feature_index, dropped=0, pairs=temple.pairs
    )
    share, _ = _recovered(temple, moved)
    assert share == 0.0
    same = ds.Tracks(x=temple.x, feature_index=temple.feature_index, dropped=0, pairs=temple.pairs)
    assert _recovered(temple, same) == (1.0, 0.0)
