"""Feature tracks: the features of several views joined into n-view tracks.

Pairwise matches are edges of a graph whose nodes are the image points of every view (the
distinct feature positions: SIFT repeats a keypoint once per dominant orientation); each
connected component (union-find, here :func:`scipy.sparse.csgraph.connected_components`) is
one track. A component that holds two different image points of one view is inconsistent (one
scene point cannot be seen twice in one image): it is dropped, and counted. From images, the
matches are OpenCV's SIFT features (Lowe, IJCV 2004) matched by nearest neighbour with Lowe's
ratio test and kept where they agree with a fundamental matrix fitted robustly to the pair
(Hartley and Zisserman, sec. 11.6), as :func:`tracks_from_images` does for the Middlebury rings
of :mod:`selfcal.datasets`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.sparse
from numpy.typing import NDArray
from scipy.sparse.csgraph import connected_components

__all__ = [
    "CONTRAST_THRESHOLD",
    "MIN_INLIERS",
    "MIN_VIEWS",
    "RANSAC_CONFIDENCE",
    "RANSAC_THRESHOLD_PX",
    "RATIO",
    "Tracks",
    "tracks_from_images",
    "tracks_from_matches",
]

#: Fewest views of a track: two, the fewest that say anything about the geometry.
MIN_VIEWS = 2
#: SIFT's contrast threshold (OpenCV's scaling; its default is Lowe's 0.04). A quarter of it
#: keeps the weaker features of the untextured Middlebury dino: at 0.04 the dino gives less
#: than half as many tracks and four of its views see none (at 0.01 one), and the tracks of
#: both rings agree no worse with the published cameras at 0.01 (lower Sampson errors).
CONTRAST_THRESHOLD = 0.01
#: Lowe's ratio test: a match is kept when its nearest descriptor is closer than this share of
#: the second nearest (Lowe, IJCV 2004, sec. 7.1, which rejects 90% of false matches at 0.8).
RATIO = 0.8
#: Largest distance (px) of a match from its epipolar lines in the robust fit of F: the order
#: of SIFT's localisation error on sharp images.
RANSAC_THRESHOLD_PX = 1.0
#: Confidence of the robust fit of F (the chance that one sample of inliers was drawn).
RANSAC_CONFIDENCE = 0.999
#: Fewest matches that agree with F for a pair to join its matches to the tracks: a few times
#: the seven of a minimal sample, so that a chance fit to false matches is not taken for a pair.
MIN_INLIERS = 15


@dataclasses.dataclass(frozen=True)
class Tracks:
    """Feature tracks across the views (from :func:`tracks_from_matches` or
    :func:`tracks_from_images`).

    Attributes
    ----------
    x : ndarray (n_images, n_tracks, 2) of float64
        Position (px) of each track in each view, NaN where the track is not seen there.
        Tracks are ordered by their first feature (view, then feature index).
    feature_index : ndarray (n_images, n_tracks) of int64
        Index of the track's feature in each view's feature list (the first feature at its
        position), -1 where unseen.
    dropped : int
        Inconsistent tracks dropped: components that held two different positions in one view.
    pairs : tuple of (int, int, int)
        ``(i, j, m)`` for each pair of views whose ``m`` matches were joined into the tracks
        (from images: the pairs with at least ``min_inliers`` matches that agree with F).
    """

    x: NDArray[np.float64]
    feature_index: NDArray[np.int64]
    dropped: int
    pairs: tuple[tuple[int, int, int], ...]

    @property
    def seen(self) -> NDArray[np.bool_]:
        """(n_images, n_tracks) True where a track is seen in a view."""
        return self.feature_index >= 0


def _features(features: Sequence[Any]) -> list[NDArray[np.float64]]:
    out = []
    for k, f in enumerate(features):
        arr = np.asarray(f, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ValueError(
                f"features[{k}]: expected shape (n_features, 2) but got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"features[{k}]: expected finite pixel positions but some are not")
        out.append(arr)
    return out


def _match_array(pair: tuple[int, int], m: Any, counts: list[int]) -> NDArray[np.int64]:
    i, j = pair
    n = len(counts)
    if not (0 <= i < n and 0 <= j < n) or i == j:
        raise ValueError(f"matches: expected pairs (i, j) of distinct views in 0..{n - 1} but got {pair}")
    arr = np.asarray(m)
    if arr.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if arr.dtype.kind not in "iu" or arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(
            f"matches[{pair}]: expected an integer array (n_matches, 2) but got "
            f"dtype {arr.dtype}, shape {arr.shape}"
        )
    arr = arr.astype(np.int64)
    for column, view in ((0, i), (1, j)):
        bad = (arr[:, column] < 0) | (arr[:, column] >= counts[view])
        if np.any(bad):
            raise ValueError(
                f"matches[{pair}]: expected feature indices in 0..{counts[view] - 1} of view "
                f"{view} but got {int(arr[np.argmax(bad), column])}"
            )
    return arr


def _sites(points: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The distinct positions of one view's features: for each feature the index of its site,
    and for each site its first feature (sites in the order of their first feature)."""
    if len(points) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    _, first, inverse = np.unique(points, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[inverse.ravel()].astype(np.int64), first[order].astype(np.int64)


def tracks_from_matches(
    features: Sequence[Any],
    matches: Mapping[tuple[int, int], Any],
    *,
    min_views: int = MIN_VIEWS,
) -> Tracks:
    """Join pairwise feature matches into n-view tracks (union-find).

    Features of one view at the same position are one image point (SIFT repeats a keypoint
    once for each dominant orientation): the graph's nodes are the distinct positions of each
    view, and a track is inconsistent when it holds two different positions of one view.

    Parameters
    ----------
    features : sequence of array_like (n_k, 2)
        The feature positions (px) of each view k.
    matches : mapping (i, j) -> array_like (m, 2) of int
        For a pair of views, rows ``(a, b)``: feature a of view i matches feature b of view j.
    min_views : int
        Fewest views of a kept track.

    Returns
    -------
    Tracks
        One track per connected component of the match graph seen in at least ``min_views``
        views; a component with two positions in one view is dropped and counted in
        ``dropped``. ``feature_index`` names the first feature at each position; ``pairs``
        lists every pair of ``matches`` with its number of matches.
    """
    points = _features(features)
    if isinstance(min_views, bool) or not isinstance(min_views, int | np.integer) or min_views < 1:
        raise ValueError(f"min_views: expected an integer >= 1 but got {min_views!r}")
    counts = [len(p) for p in points]
    site_of, first_feature = zip(*(_sites(p) for p in points), strict=True) if points else ((), ())
    n_sites = [len(f) for f in first_feature]
    n_images = len(points)
    offsets = np.concatenate([[0], np.cumsum(n_sites)]).astype(np.int64)
    n_nodes = int(offsets[-1])
    rows, cols, pairs = [], [], []
    for pair in sorted(matches):
        arr = _match_array(pair, matches[pair], counts)
        i, j = pair
        rows.append(offsets[i] + site_of[i][arr[:, 0]])
        cols.append(offsets[j] + site_of[j][arr[:, 1]])
        pairs.append((int(i), int(j), len(arr)))
    edges_from = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    edges_to = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    graph = scipy.sparse.coo_matrix(
        (np.ones(len(edges_from)), (edges_from, edges_to)), shape=(n_nodes, n_nodes)
    )
    n_components, label = connected_components(graph, directed=False)
    view = np.repeat(np.arange(n_images), n_sites)
    local = np.arange(n_nodes) - offsets[view]
    per_view = np.bincount(
        label * n_images + view, minlength=n_components * n_images
    ).reshape(n_components, n_images)
    inconsistent = np.any(per_view > 1, axis=1)
    n_views = np.count_nonzero(per_view, axis=1)
    keep = ~inconsistent & (n_views >= min_views)
    track_of = np.full(n_components, -1, dtype=np.int64)
    track_of[keep] = np.arange(np.count_nonzero(keep))
    n_tracks = int(np.count_nonzero(keep))
    feature_index = np.full((n_images, n_tracks), -1, dtype=np.int64)
    x = np.full((n_images, n_tracks, 2), np.nan)
    kept = track_of[label] >= 0
    feature_index[view[kept], track_of[label[kept]]] = local[kept]
    for k in range(n_images):
        seen = feature_index[k] >= 0
        feature_index[k, seen] = first_feature[k][feature_index[k, seen]]
        x[k, seen] = points[k][feature_index[k, seen]]
    return Tracks(
        x=x, feature_index=feature_index, dropped=int(np.count_nonzero(inconsistent)),
        pairs=tuple(pairs),
    )


def _grayscale(images: Sequence[Any]) -> list[NDArray[np.uint8]]:
    out = []
    for k, image in enumerate(images):
        arr = np.asarray(image)
        if arr.dtype != np.uint8 or arr.ndim != 2:
            raise ValueError(
                f"images[{k}]: expected a grayscale uint8 image (height, width) but got "
                f"dtype {arr.dtype}, shape {arr.shape}"
            )
        out.append(np.ascontiguousarray(arr))
    if len(out) < 2:
        raise ValueError(f"images: expected at least 2 images but got {len(out)}")
    return out


def _ratio_matches(desc_i: Any, desc_j: Any, ratio: float) -> NDArray[np.int64]:
    """Matches (a, b) of descriptors i to j that pass the ratio test, each feature of j used
    once at most (a feature of j claimed twice is ambiguous and left out)."""
    import cv2

    if desc_i is None or desc_j is None or len(desc_i) < 2 or len(desc_j) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    knn = cv2.BFMatcher(cv2.NORM_L2).knnMatch(desc_i, desc_j, k=2)
    pairs = [
        (best.queryIdx, best.trainIdx)
        for best, second in (m for m in knn if len(m) == 2)
        if best.distance < ratio * second.distance
    ]
    arr = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    claimed, count = np.unique(arr[:, 1], return_counts=True)
    return arr[np.isin(arr[:, 1], claimed[count == 1])]


def tracks_from_images(
    images: Sequence[Any],
    *,
    contrast_threshold: float = CONTRAST_THRESHOLD,
    ratio: float = RATIO,
    ransac_threshold: float = RANSAC_THRESHOLD_PX,
    min_inliers: int = MIN_INLIERS,
    min_views: int = MIN_VIEWS,
) -> Tracks:
    """Feature tracks found in images: SIFT, ratio-test matching, robust F per pair, union-find.

    Every pair of views is matched (no order of the views is assumed): OpenCV's SIFT features
    (``cv2.SIFT.create``), nearest-neighbour descriptor matches that pass Lowe's ratio test,
    the matches that agree with a fundamental matrix fitted by OpenCV's USAC (``USAC_ACCURATE``:
    RANSAC with local optimisation, its fixed seed) to within ``ransac_threshold`` px, and
    pairs with at least ``min_inliers`` such matches; then :func:`tracks_from_matches`.

    Parameters
    ----------
    images : sequence of ndarray (height, width) of uint8
        Grayscale images (e.g. ``cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)``).
    contrast_threshold : float
        SIFT's contrast threshold (:data:`CONTRAST_THRESHOLD`).
    ratio : float
        Lowe's ratio (:data:`RATIO`).
    ransac_threshold : float
        Inlier distance (px) of the robust F (:data:`RANSAC_THRESHOLD_PX`).
    min_inliers : int
        Fewest agreeing matches of a pair that is used (:data:`MIN_INLIERS`).
    min_views : int
        Fewest views of a kept track.

    Returns
    -------
    Tracks
        Positions in OpenCV's keypoint convention: pixels, x to the right and y down, (0, 0) the
        centre of the top-left pixel. ``feature_index`` indexes each view's SIFT keypoints in
        OpenCV's order (the first keypoint at the track's position); ``pairs`` lists the pairs
        used with their agreeing matches.
    """
    import cv2

    gray = _grayscale(images)
    for name, value in (("ratio", ratio), ("ransac_threshold", ransac_threshold),
                        ("contrast_threshold", contrast_threshold)):
        if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
            raise ValueError(f"{name}: expected a finite number > 0 but got {value!r}")
    if isinstance(min_inliers, bool) or not isinstance(min_inliers, int) or min_inliers < 7:
        raise ValueError(
            f"min_inliers: expected an integer >= 7 (a minimal sample of F) but got {min_inliers!r}"
        )
    sift = cv2.SIFT.create(contrastThreshold=float(contrast_threshold))
    detected = [sift.detectAndCompute(image, None) for image in gray]
    positions = [
        np.array([kp.pt for kp in keypoints], dtype=np.float64).reshape(-1, 2)
        for keypoints, _ in detected
    ]
    matches: dict[tuple[int, int], NDArray[np.int64]] = {}
    for i in range(len(gray)):
        for j in range(i + 1, len(gray)):
            candidates = _ratio_matches(detected[i][1], detected[j][1], float(ratio))
            if len(candidates) < min_inliers:
                continue
            F, mask = cv2.findFundamentalMat(
                positions[i][candidates[:, 0]], positions[j][candidates[:, 1]],
                cv2.USAC_ACCURATE, float(ransac_threshold), RANSAC_CONFIDENCE,
            )
            if F is None or mask is None:
                continue
            inliers = candidates[mask.ravel().astype(bool)]
            if len(inliers) >= min_inliers:
                matches[(i, j)] = inliers
    return tracks_from_matches(positions, matches, min_views=min_views)
