"""Partial tracks with outliers: the robust two-view geometry of every pair and a reconstruction
from the views that see each point.

Real tracks are not seen in every image (NaN in ``x``) and carry wrong matches. For every pair
of images the points both see give F by RANSAC on the epipolar (Sampson) distance (OpenCV's
``findFundamentalMat`` with ``FM_RANSAC``; Fischler and Bolles 1981, Hartley and Zisserman,
"Multiple View Geometry", 2nd ed., sec. 11.6), refitted on its inliers by the normalised
eight-point algorithm (:func:`selfcal.images.fundamental_from_points`). An observation that
most of the pairs able to judge it leave out is an outlier of its view and leaves every pair,
whose F is then refitted (:func:`rejected_observations`): the F that the linear Kruppa step
uses is that of the inliers alone, and on exact matches it is the plain route's.
A pair with fewer than 8 common points, or whose consensus has fewer than 8, carries no
equation (:data:`PAIR_REASONS`).

The reconstruction is incremental (H&Z sec. 18.6; the practice of Snavely et al.'s Bundler and
Schoenberger and Frahm's COLMAP): the pair with the most inliers starts it (canonical cameras
of its F, H&Z result 9.14, or the motion of its essential matrix for given intrinsics), every
further view is resected from the points already triangulated that it sees (H&Z sec. 7.1),
every point is triangulated from the registered views that see it (sec. 12.2, unseen views'
rows left out), and then :data:`~selfcal.images._reconstruct.RECONSTRUCTION_REFINEMENTS`
rounds of (triangulate, resect) follow, as for complete tracks. An observation whose
reprojection error exceeds the threshold is an outlier of its view: it is left out of every
later step and counted, never used.
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import threading
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import homogeneous
from selfcal._simulate import image_pairs
from selfcal._validation import EPS
from selfcal.images._metric import calibrated_points, motion_from_essential
from selfcal.images._reconstruct import (
    RECONSTRUCTION_REFINEMENTS,
    canonical_cameras_from_fundamental,
    canonicalize,
    resect,
    resection_inconsistency,
)
from selfcal.images._twoview import epipolar_inconsistency, fundamental_from_points

__all__ = [
    "INLIER_THRESHOLD",
    "MIN_COMMON_POINTS",
    "MIN_RESECTION_POINTS",
    "PAIR_REASONS",
    "PairGeometry",
    "TrackReconstruction",
    "TrackReport",
    "inlier_threshold",
    "pair_geometry",
    "rejected_observations",
    "sampson_distance",
    "relative_motion",
    "track_reconstruction",
    "track_report",
    "view_inconsistency",
    "triangulate_tracks",
]

#: The RANSAC threshold on the epipolar (Sampson) distance and on the reprojection error, as a
#: fraction of ``w + h``: 1.1 px for a 640 x 480 image, 5.1 px for 3072 x 2048. Real matches
#: are within ~0.3 to 1 px of their epipolar lines (the model house's published reprojection
#: error 0.27 to 0.51 px); a wrong match is off by tens to hundreds of pixels.
INLIER_THRESHOLD = 1e-3

#: The eight-point F needs 8 matches; a pair with fewer common points (or inliers) carries no
#: equation.
MIN_COMMON_POINTS = 8

#: A view is resected from at least this many triangulated points: the DLT needs 6, two more
#: make the view's inconsistency (sigma_12 / sigma_11) measure something.
MIN_RESECTION_POINTS = 8

#: RANSAC's confidence and iteration cap (OpenCV's arguments): at 50 % outliers a seven-point
#: sample is clean with probability 1/128, and 2000 samples find one with 1 - 1e-7.
RANSAC_CONFIDENCE = 0.999
RANSAC_ITERATIONS = 2000

#: An observation is an outlier of its view when more than this share of the pairs that can
#: judge it (the used pairs of its view whose other view sees the point) leave it out of their
#: consensus (:func:`rejected_observations`): the majority of the evidence, so that one pair
#: whose consensus went wrong does not take correct observations out of the others. With three
#: views a rejected match's two observations are judged by two pairs each, one rejecting: a
#: tie, and both stay.
REJECTING_SHARE = 0.5

#: Why a pair carries no equation.
PAIR_REASONS = ("", "fewer than 8 common points", "no consensus of 8 inliers")

#: A homogeneous point whose last coordinate is below this fraction of its norm is at infinity
#: for the reprojection error (no finite pixel).
AT_INFINITY = 64 * EPS


def inlier_threshold(image_size: tuple[float, float]) -> float:
    """The threshold (px) of :data:`INLIER_THRESHOLD` for an image of ``(width, height)``."""
    return INLIER_THRESHOLD * (float(image_size[0]) + float(image_size[1]))


def sampson_distance(F: NDArray[np.float64], x_i: NDArray[np.float64], x_j: NDArray[np.float64]) -> NDArray[np.float64]:
    """The first-order geometric distance (px) of matches x_i, x_j (N, 2) to F (H&Z eq. 11.9):
    ``|x_j^T F x_i| / sqrt((F x_i)_1^2 + (F x_i)_2^2 + (F^T x_j)_1^2 + (F^T x_j)_2^2)``."""
    a, b = homogeneous(x_i), homogeneous(x_j)
    Fa = a @ F.T
    Fb = b @ F
    num = np.abs(np.sum(b * Fa, axis=-1))
    den = np.sqrt(Fa[:, 0] ** 2 + Fa[:, 1] ** 2 + Fb[:, 0] ** 2 + Fb[:, 1] ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(np.where(den > 0, num / den, np.inf), dtype=np.float64)


@dataclasses.dataclass(frozen=True)
class PairGeometry:
    """The robust two-view geometry of every pair ``(i, j)``, i < j (0-based).

    Attributes
    ----------
    pairs : ndarray (m, 2) of int
        The pairs, in the order of :func:`selfcal.image_pairs` ``(n, "all")``.
    F : ndarray (m, 3, 3)
        The inliers' eight-point F (``x_j^T F x_i = 0``, unit norm); NaN where ``reason``.
    inliers : ndarray (m, N) of bool
        The points of each pair's consensus.
    common : ndarray (m,) of int
        Points both images see.
    reason : tuple of str
        ``""`` or why the pair carries no equation (:data:`PAIR_REASONS`).
    inconsistency : ndarray (m,)
        ``sigma_9 / sigma_8`` of the inliers' eight-point system (NaN where ``reason``).
    """

    pairs: NDArray[np.int64]
    F: NDArray[np.float64]
    inliers: NDArray[np.bool_]
    common: NDArray[np.int64]
    reason: tuple[str, ...]
    inconsistency: NDArray[np.float64]

    @property
    def used(self) -> NDArray[np.bool_]:
        """The pairs that carry an equation (m,)."""
        return np.array([r == "" for r in self.reason], dtype=bool)


def _consensus(x_i: NDArray[np.float64], x_j: NDArray[np.float64], threshold: float) -> NDArray[np.bool_] | None:
    """RANSAC's inliers (N,) of the matches, then those of the inliers' eight-point F, or None."""
    import cv2

    F, mask = cv2.findFundamentalMat(
        x_i, x_j, cv2.FM_RANSAC, threshold, RANSAC_CONFIDENCE, RANSAC_ITERATIONS
    )
    if F is None or mask is None or F.shape != (3, 3):
        return None
    return _refitted(x_i, x_j, mask.reshape(-1).astype(bool), threshold)


def _refitted(
    x_i: NDArray[np.float64], x_j: NDArray[np.float64], inliers: NDArray[np.bool_], threshold: float
) -> NDArray[np.bool_] | None:
    """The consensus (N,) of the eight-point F of ``inliers`` among the matches, refitted
    once, or None when fewer than :data:`MIN_COMMON_POINTS` remain."""
    for _ in range(2):
        if int(inliers.sum()) < MIN_COMMON_POINTS:
            return None
        F = fundamental_from_points(x_i[inliers], x_j[inliers])
        again = sampson_distance(F, x_i, x_j) <= threshold
        if np.array_equal(again, inliers):
            break
        inliers = again
    return inliers if int(inliers.sum()) >= MIN_COMMON_POINTS else None


def rejected_observations(
    pairs: NDArray[np.int64], inliers: NDArray[np.bool_], used: NDArray[np.bool_], seen: NDArray[np.bool_]
) -> NDArray[np.bool_]:
    """The observations (n, N) that more than :data:`REJECTING_SHARE` of the pairs able to
    judge them reject: of the used pairs ``(i, j)`` whose views both see point p, those
    containing view v whose consensus leaves p out.

    A pair's consensus judges a match, not which of its two observations is wrong; the views
    that see the point from elsewhere tell: a wrong observation of p in view v is left out by
    the pairs of v with the other views, a right one by the pairs whose other observation is
    wrong."""
    judged = np.zeros(seen.shape)
    rejected = np.zeros(seen.shape)
    for (i, j), consensus, carries in zip(pairs, inliers, used, strict=True):
        if not carries:
            continue
        both = seen[i] & seen[j]
        for view in (i, j):
            judged[view] += both
            rejected[view] += both & ~consensus
    return np.asarray(seen & (rejected > REJECTING_SHARE * judged), dtype=bool)


#: Captures whose pair geometry is kept (:func:`pair_geometry`): a capture is calibrated by
#: every route, with and without priors and bundle adjustment, each starting from its pairs.
GEOMETRY_CACHE_SIZE = 8


def pair_geometry(x: NDArray[np.float64], threshold: float) -> PairGeometry:
    """The robust F of every pair of the tracks x (n, N, 2) (NaN where unseen; module docstring).

    A pure function of ``x`` and ``threshold`` (OpenCV's RANSAC seeds its own generator at every
    call): the geometry of the last :data:`GEOMETRY_CACHE_SIZE` captures is kept, keyed by a
    digest of their bytes, and returned with read-only arrays."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    key = (hashlib.sha256(x.tobytes()).hexdigest(), x.shape, float(threshold))
    with _KEPT_LOCK:
        kept = _KEPT_GEOMETRY.get(key)
        if kept is not None:
            _KEPT_GEOMETRY.move_to_end(key)
            return kept
    geometry = _pair_geometry(x, threshold)
    for field in dataclasses.fields(geometry):
        value = getattr(geometry, field.name)
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    with _KEPT_LOCK:
        _KEPT_GEOMETRY[key] = geometry
        while len(_KEPT_GEOMETRY) > GEOMETRY_CACHE_SIZE:
            _KEPT_GEOMETRY.popitem(last=False)
    return geometry


_KEPT_GEOMETRY: collections.OrderedDict[tuple[str, tuple[int, ...], float], PairGeometry] = collections.OrderedDict()
_KEPT_LOCK = threading.Lock()


def _pair_geometry(x: NDArray[np.float64], threshold: float) -> PairGeometry:
    n, N = x.shape[:2]
    seen = ~np.isnan(x[..., 0])
    pairs = np.array([(p[0] - 1, p[1] - 1) for p in image_pairs(n, "all")], dtype=np.int64)
    m = pairs.shape[0]
    F = np.full((m, 3, 3), np.nan)
    inliers = np.zeros((m, N), dtype=bool)
    common = np.zeros(m, dtype=np.int64)
    ratio = np.full(m, np.nan)
    reason = []
    for k, (i, j) in enumerate(pairs):
        both = np.flatnonzero(seen[i] & seen[j])
        common[k] = both.size
        if both.size < MIN_COMMON_POINTS:
            reason.append(PAIR_REASONS[1])
            continue
        found = _consensus(x[i, both], x[j, both], threshold)
        if found is None:
            reason.append(PAIR_REASONS[2])
            continue
        inliers[k, both[found]] = True
        reason.append("")
    # a wrong match that some F accommodates (a pair whose points leave F loosely determined)
    # is in that pair's consensus; the other pairs of its view reject it: out of every pair
    used = np.array([r == "" for r in reason], dtype=bool)
    wrong = rejected_observations(pairs, inliers, used, seen)
    for k, (i, j) in enumerate(pairs):
        if not used[k]:
            continue
        if np.any(inliers[k] & (wrong[i] | wrong[j])):
            both = np.flatnonzero(seen[i] & seen[j] & ~wrong[i] & ~wrong[j])
            found = _refitted(x[i, both], x[j, both], inliers[k, both], threshold)
            inliers[k] = False
            if found is None:
                reason[k] = PAIR_REASONS[2]
                continue
            inliers[k, both[found]] = True
        kept = np.flatnonzero(inliers[k])
        F[k] = fundamental_from_points(x[i, kept], x[j, kept])
        ratio[k] = float(epipolar_inconsistency(x[i, kept], x[j, kept]))
    return PairGeometry(pairs=pairs, F=F, inliers=inliers, common=common, reason=tuple(reason), inconsistency=ratio)


def triangulate_tracks(P: NDArray[np.float64], y: NDArray[np.float64], use: NDArray[np.bool_]) -> NDArray[np.float64]:
    """DLT triangulation (N, 4) of every point from the views that ``use`` it (n, N): the rows
    of the other views are zero (they do not move the null vector), each row of unit norm.
    Cameras P (n, 3, 4) (NaN for a view not registered: give it no ``use``), points y (n, N, 2)
    in the cameras' image coordinates. Points used by fewer than two views are NaN."""
    Pz = np.where(np.isfinite(P), P, 0.0)
    yz = np.where(use[..., None], np.nan_to_num(y), 0.0)
    rows_u = yz[..., 0:1] * Pz[:, None, 2, :] - Pz[:, None, 0, :]
    rows_v = yz[..., 1:2] * Pz[:, None, 2, :] - Pz[:, None, 1, :]
    M = np.concatenate([rows_u, rows_v], axis=0) * np.concatenate([use, use], axis=0)[..., None]
    M = np.moveaxis(M, 1, 0)  # (N, 2n, 4)
    norms = np.linalg.norm(M, axis=-1, keepdims=True)
    M = M / np.where(norms > 0, norms, 1.0)
    _, _, Vt = np.linalg.svd(M)
    X = Vt[..., -1, :]
    return np.where((use.sum(axis=0) >= 2)[:, None], X, np.nan)


@dataclasses.dataclass(frozen=True)
class TrackReconstruction:
    """A reconstruction of partial tracks (projective, or metric for given intrinsics).

    Attributes
    ----------
    P : ndarray (n, 3, 4)
        Cameras in the coordinates the reconstruction was made in (normalised ``K_N^-1 x``, or
        calibrated ``K^-1 x``); NaN for a view that could not be resected.
    X : ndarray (N, 4)
        Points, NaN where not triangulated.
    use : ndarray (n, N) of bool
        The observations used: seen, inliers, of registered views and triangulated points.
    outliers : ndarray (n,) of int
        Observations of each view left out as outliers (reprojection error above the threshold
        or no pair's consensus).
    registered : ndarray (n,) of bool
        The views with a camera.
    """

    P: NDArray[np.float64]
    X: NDArray[np.float64]
    use: NDArray[np.bool_]
    outliers: NDArray[np.int64]
    registered: NDArray[np.bool_]


def _reprojection_errors(P: NDArray[np.float64], X: NDArray[np.float64], y: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
    """Reprojection errors (n, N) in pixels (``scale`` px per unit of y); inf for a point at
    infinity or behind no plane, NaN where P or X is."""
    proj = np.einsum("kab,jb->kja", P, X)
    w = proj[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        far = np.abs(w) <= AT_INFINITY * np.linalg.norm(proj, axis=-1)
        err = np.linalg.norm(proj[..., :2] / w[..., None] - y, axis=-1) * scale
    return np.where(far, np.inf, err)


def _nearest_camera(P: NDArray[np.float64]) -> NDArray[np.float64]:
    """``[R | t]`` nearest to a calibrated DLT camera: its sign set by ``det > 0``, the left
    block replaced by the nearest rotation and t divided by the block's mean singular value
    (as :func:`selfcal.images._metric.metric_reconstruction`)."""
    if np.linalg.det(P[:, :3]) < 0:
        P = -P
    U, S, Vt = np.linalg.svd(P[:, :3])
    return np.concatenate([U @ Vt, (P[:, 3] / S.mean())[:, None]], axis=1)


def track_reconstruction(
    x: NDArray[np.float64],
    geometry: PairGeometry,
    K: NDArray[np.float64],
    threshold: float,
    *,
    metric: bool = False,
    inliers: NDArray[np.bool_] | None = None,
) -> TrackReconstruction:
    """The incremental reconstruction of the tracks x (n, N, 2) (module docstring).

    Parameters
    ----------
    x : ndarray (n, N, 2)
        Pixels, NaN where unseen.
    geometry : PairGeometry
        The pairs' robust F (:func:`pair_geometry`); an observation takes part when it is an
        inlier of some pair.
    K : ndarray (3, 3)
        ``metric=False``: the normalising intrinsics K_N (the reconstruction is projective in
        ``K_N^-1 x``, camera 1 = ``[I | 0]``); ``metric=True``: the intrinsics (cameras
        ``[R | t]`` in ``K^-1 x``, first registered camera ``[I | 0]``).
    threshold : float
        Reprojection error (px) above which an observation is an outlier.
    inliers : ndarray (n, N) of bool, optional
        The observations to use instead of the pairs' consensus (e.g. a projective
        reconstruction's ``use``, for a metric one at a K that may be far off, with
        ``threshold`` inf).

    Raises
    ------
    ValueError
        No pair carries an equation, or fewer than three views could be registered.
    """
    n, N = x.shape[:2]
    used = geometry.used
    if not np.any(used):
        raise ValueError("x: expected a pair of images with 8 consistent common points but no pair has them")
    seen = ~np.isnan(x[..., 0])
    support = np.zeros((n, N), dtype=bool)
    for k in np.flatnonzero(used):
        i, j = geometry.pairs[k]
        support[i] |= geometry.inliers[k]
        support[j] |= geometry.inliers[k]
    if inliers is not None:
        support = np.asarray(inliers, dtype=bool)
    use = seen & support
    outliers = (seen & ~support).sum(axis=1).astype(np.int64)
    y = calibrated_points(np.where(seen[..., None], x, 0.0), K)
    scale = float(K[0, 0])
    counts = np.where(used, geometry.inliers.sum(axis=1), -1)
    first = int(np.argmax(counts))
    i, j = (int(v) for v in geometry.pairs[first])
    P = np.full((n, 3, 4), np.nan)
    pair_points = geometry.inliers[first]
    P[i] = np.eye(3, 4)
    if metric:
        E = K.T @ geometry.F[first] @ K
        R, t, _ = motion_from_essential(E / np.linalg.norm(E), y[i, pair_points], y[j, pair_points])
        P[j] = np.concatenate([R, t[:, None]], axis=1)
    else:
        _, P[j] = canonical_cameras_from_fundamental(K.T @ geometry.F[first] @ K)
    start = np.zeros((n, N), dtype=bool)
    start[[i, j]] = pair_points & use[[i, j]]
    X = triangulate_tracks(P, y, start)
    registered = np.zeros(n, dtype=bool)
    registered[[i, j]] = True

    def resected(k: int, X: NDArray[np.float64]) -> NDArray[np.float64] | None:
        points = np.flatnonzero(use[k] & np.all(np.isfinite(X), axis=1))
        if points.size < MIN_RESECTION_POINTS:
            return None
        for _ in range(2):  # resect, drop the view's outliers, resect its inliers
            try:
                camera = resect(X[points], y[k, points])
            except ValueError:
                return None
            if metric:
                camera = _nearest_camera(camera)
            err = _reprojection_errors(camera[None], X[points], y[k, points][None], scale)[0]
            bad = ~(err <= threshold)
            if not np.any(bad):
                break
            use[k, points[bad]] = False
            outliers[k] += int(bad.sum())
            points = points[~bad]
            if points.size < MIN_RESECTION_POINTS:
                return None
        return np.asarray(camera, dtype=np.float64)

    while not np.all(registered):
        finite = np.all(np.isfinite(X), axis=1)
        waiting = np.flatnonzero(~registered)
        order = waiting[np.argsort(-(use[waiting] & finite).sum(axis=1), kind="stable")]
        added = False
        for k in order:
            camera = resected(int(k), X)
            if camera is not None:
                P[k] = camera
                registered[k] = True
                added = True
                X = triangulate_tracks(P, y, use & registered[:, None])
                break
        if not added:
            break
    for _ in range(RECONSTRUCTION_REFINEMENTS):
        live = use & registered[:, None]
        X = triangulate_tracks(P, y, live)
        for k in np.flatnonzero(registered):
            camera = resected(int(k), X)
            if camera is not None:
                P[k] = camera
    if int(registered.sum()) < 3:
        raise ValueError(
            f"x: expected at least 3 views resected from the tracks but only {int(registered.sum())} could be"
            " (too few points seen in common)"
        )
    live = use & registered[:, None]
    if not metric:  # the frame of eq. (3): the first registered camera [I | 0]
        P[registered] = canonicalize(P[registered][None])[0]
    X = triangulate_tracks(P, y, live)
    err = _reprojection_errors(np.where(registered[:, None, None], P, 0.0), X, np.nan_to_num(y), scale)
    late = live & ~(err <= threshold)
    if np.any(late):
        outliers += late.sum(axis=1)
        live = live & ~late
        X = triangulate_tracks(P, y, live)
    live = live & np.all(np.isfinite(X), axis=1)[None, :]
    return TrackReconstruction(P=P, X=X, use=live, outliers=outliers.astype(np.int64), registered=registered)


def view_inconsistency(rec: TrackReconstruction, y: NDArray[np.float64]) -> NDArray[np.float64]:
    """``sigma_12 / sigma_11`` of every registered view's resection from the points it uses
    (:func:`selfcal.images.resection_inconsistency`), NaN elsewhere."""
    out = np.full(rec.P.shape[0], np.nan)
    for k in np.flatnonzero(rec.registered):
        points = np.flatnonzero(rec.use[k])
        if points.size >= MIN_RESECTION_POINTS:
            out[k] = float(resection_inconsistency(rec.X[points], y[k, points]))
    return out


@dataclasses.dataclass(frozen=True)
class TrackReport:
    """What the tracks gave, as plain data (:attr:`selfcal.ImageCalibration.tracks`).

    Attributes
    ----------
    pairs : tuple of dict
        Per pair ``{"views": (i, j), "common": int, "inliers": int, "outliers": int,
        "reason": str}`` (0-based views; ``reason`` "" when the pair carries an equation).
    views : tuple of dict
        Per view ``{"seen": int, "used": int, "outliers": int, "registered": bool}``: its
        observations, those the reconstruction used, those it left out as outliers, and
        whether the view has a camera (the dual-quadric routes; the Kruppa route uses the
        pairs alone, and for it ``used`` counts the observations some pair's consensus has).
    threshold : float
        The inlier threshold (px).
    """

    pairs: tuple[dict[str, Any], ...]
    views: tuple[dict[str, Any], ...]
    threshold: float


def relative_motion(rec: TrackReconstruction) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The motions ``(R_k, t_k)`` (v - 1, 3, 3), (v - 1, 3) of the registered views after the
    first relative to it, from a metric :func:`track_reconstruction` (``metric=True``)."""
    cams = rec.P[rec.registered]
    R, t = cams[:, :, :3], cams[:, :, 3]
    R_rel = R[1:] @ R[0].T
    t_rel = t[1:] - R_rel @ t[0]
    return R_rel, t_rel


def track_report(geometry: PairGeometry, x: NDArray[np.float64], rec: TrackReconstruction | None, threshold: float) -> TrackReport:
    """The plain-data :class:`TrackReport` of the pairs and, where there is one, the
    reconstruction (else the views' observations in some pair's consensus)."""
    seen = ~np.isnan(x[..., 0])
    pairs = tuple(
        {
            "views": (int(i), int(j)),
            "common": int(geometry.common[k]),
            "inliers": int(geometry.inliers[k].sum()),
            "outliers": int(geometry.common[k] - geometry.inliers[k].sum()) if geometry.reason[k] == "" else 0,
            "reason": geometry.reason[k],
        }
        for k, (i, j) in enumerate(geometry.pairs)
    )
    if rec is None:
        support = np.zeros_like(seen)
        for k in np.flatnonzero(geometry.used):
            i, j = geometry.pairs[k]
            support[i] |= geometry.inliers[k]
            support[j] |= geometry.inliers[k]
        used = seen & support
        views = tuple(
            {"seen": int(seen[k].sum()), "used": int(used[k].sum()), "outliers": int(seen[k].sum() - used[k].sum()),
             "registered": False}
            for k in range(seen.shape[0])
        )
    else:
        views = tuple(
            {"seen": int(seen[k].sum()), "used": int(rec.use[k].sum()), "outliers": int(rec.outliers[k]),
             "registered": bool(rec.registered[k])}
            for k in range(seen.shape[0])
        )
    return TrackReport(pairs=pairs, views=views, threshold=float(threshold))
