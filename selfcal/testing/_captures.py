"""Hypothesis strategies for image captures: cameras of one K looking at one point cloud.

A capture is what :func:`selfcal.calibrate_images` takes: the pixels of the same points in every
image. Its cameras sit on a sphere about the cloud at a drawn distance, each aimed at a drawn
point of the cloud (not at one common point: cameras whose optical axes all meet are a fixating
capture, critical for Kruppa's equations, Sturm 2000), with a drawn roll. Every point lies in
front of every camera by a margin, and the motion is away from every critical family. The K,
the cloud and the cameras come from drawn parameters;
the cloud's points from a drawn seed (they are many, and only their spread matters).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from numpy.typing import NDArray

from selfcal._geometry import rotation_from_axis_angle
from selfcal._motions import nearest_motion
from selfcal.testing._primitives import (
    ASPECT_RANGE,
    FOCAL_RANGE,
    SKEW_RANGE,
    log_uniform,
    unit_vectors,
)

__all__ = [
    "CAMERA_DISTANCE_RANGE",
    "AIM_RADIUS",
    "DEPTH_MARGIN",
    "CAPTURE_POINTS",
    "FAMILY_MARGIN",
    "BASELINE_MARGIN",
    "AXES_MARGIN",
    "FIELD_OF_VIEW_RANGE",
    "HEIGHT_RANGE",
    "CENTRE_OFFSET",
    "camera_intrinsics",
    "ImageCapture",
    "image_captures",
    "image_captures_with_unseen",
    "image_captures_on_priors",
]

#: Camera distance to the cloud's centre, in cloud radii (log-uniform): from a close
#: walk-around to a narrow view.
CAMERA_DISTANCE_RANGE = (3.0, 12.0)
#: Each camera aims at a point drawn in the ball of this radius (cloud radii) about the
#: centre: the optical axes do not meet, so the capture is not a fixating one.
AIM_RADIUS = 0.5
#: Every point is at least this fraction of the camera's distance in front of it.
DEPTH_MARGIN = 0.3
#: Points of a capture.
CAPTURE_POINTS = 60
#: Images of a capture by default.
IMAGE_COUNTS = st.integers(3, 8)
#: Every two camera centres are at least this far apart, relative to their distance from the
#: cloud: two views from one centre have no epipolar geometry (a homography relates them), so
#: their F, which every route needs, is not determined.
BASELINE_MARGIN = 0.2
#: The optical axes do not (nearly) meet: the point nearest to all of them is at least this
#: far (cloud radii) from one of them. Axes through one point make the capture critical for
#: the scale-free equations (every camera sees that point at its principal point, so the
#: point's rank-1 conic solves them), whatever the camera distances.
AXES_MARGIN = 0.1
#: Horizontal field of view (radians): the image width is ``2 fx tan(fov / 2)``.
FIELD_OF_VIEW_RANGE = (math.radians(30.0), math.radians(80.0))
#: Image height over width.
HEIGHT_RANGE = (0.6, 1.0)
#: The principal point's offset from the image centre, relative to the image size.
CENTRE_OFFSET = 0.1
#: A capture whose motion lies within this (radians, :func:`selfcal._motions.nearest_motion`'s
#: fitted departure) of a critical family is not drawn: there the family's conditioning, not
#: the route, decides the digits of K (one microradian out of a family leaves ~1e-7 of them).
#: Shrinking draws the cameras onto a few axes, where every family lies.
FAMILY_MARGIN = 0.05


@dataclass(frozen=True)
class ImageCapture:
    """A drawn capture.

    Attributes
    ----------
    K : ndarray (3, 3)
        The intrinsics of every camera.
    R, t : ndarray (n, 3, 3), (n, 3)
        Camera k maps a world point X to ``R_k X + t_k`` in its frame.
    X : ndarray (N, 3)
        The points (world frame; the cloud is the unit ball about the origin).
    x : ndarray (n, N, 2)
        Their pixels, exact to rounding.
    image_size : (float, float)
        ``(width, height)`` of the image (its pixels need not all fall inside).
    """

    K: NDArray[np.float64]
    R: NDArray[np.float64]
    t: NDArray[np.float64]
    X: NDArray[np.float64]
    x: NDArray[np.float64]
    image_size: tuple[float, float]

    @property
    def n_images(self) -> int:
        return int(self.x.shape[0])


def _look_at(centre: NDArray[np.float64], target: NDArray[np.float64], roll: float) -> NDArray[np.float64]:
    """The rotation of a camera at ``centre`` whose optical axis (z) points at ``target``."""
    z = target - centre
    z = z / np.linalg.norm(z)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x_axis = np.cross(helper, z)
    x_axis = x_axis / np.linalg.norm(x_axis)
    R = np.stack([x_axis, np.cross(z, x_axis), z])
    return rotation_from_axis_angle(np.array([0.0, 0.0, 1.0]), roll) @ R


def _axes_spread(centres: NDArray[np.float64], axes: NDArray[np.float64]) -> float:
    """The largest distance from the optical axes (lines through ``centres`` along ``axes``,
    unit) of the point nearest to all of them in the least-squares sense."""
    projectors = np.eye(3) - axes[:, :, None] * axes[:, None, :]
    # least squares: axes all parallel (a shrunk draw) leave the normal matrix singular
    point = np.linalg.lstsq(projectors.sum(axis=0), np.einsum("kij,kj->i", projectors, centres), rcond=None)[0]
    return float(np.max(np.linalg.norm(np.einsum("kij,kj->ki", projectors, point - centres), axis=-1)))


@st.composite
def camera_intrinsics(draw: st.DrawFn) -> tuple[NDArray[np.float64], tuple[float, float]]:
    """A K with skew and unequal focal lengths and the size of its image: the width from a
    field of view, the principal point near the image centre (unlike :func:`selfcal.testing.
    strategies.intrinsics`, whose principal point is anywhere)."""
    fx = draw(log_uniform(*FOCAL_RANGE))
    fy = fx * draw(log_uniform(*ASPECT_RANGE))
    width = 2 * fx * math.tan(draw(st.floats(*FIELD_OF_VIEW_RANGE)) / 2)
    height = width * draw(st.floats(*HEIGHT_RANGE))
    u = width * (0.5 + draw(st.floats(-CENTRE_OFFSET, CENTRE_OFFSET)))
    v = height * (0.5 + draw(st.floats(-CENTRE_OFFSET, CENTRE_OFFSET)))
    skew = fx * draw(st.floats(*SKEW_RANGE))
    return np.array([[fx, skew, u], [0.0, fy, v], [0.0, 0.0, 1.0]]), (width, height)


@st.composite
def image_captures(
    draw: st.DrawFn,
    n_images: int | st.SearchStrategy[int] = IMAGE_COUNTS,
    *,
    K: NDArray[np.float64] | None = None,
    n_points: int = CAPTURE_POINTS,
) -> ImageCapture:
    """A capture of ``n_images`` cameras of one K (drawn by :func:`camera_intrinsics` unless
    given, with an image of twice its principal point) in general position (module
    docstring)."""
    n = draw(n_images) if isinstance(n_images, st.SearchStrategy) else n_images
    if K is None:
        K, size = draw(camera_intrinsics())
    else:
        K = np.asarray(K, dtype=float)
        size = (2 * float(K[0, 2]), 2 * float(K[1, 2]))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.Generator(np.random.PCG64(seed))
    direction = rng.standard_normal((n_points, 3))
    radius = np.cbrt(rng.uniform(size=(n_points, 1)))
    X = radius * direction / np.linalg.norm(direction, axis=-1, keepdims=True)
    R, t = [], []
    for _ in range(n):
        centre = draw(unit_vectors()) * draw(log_uniform(*CAMERA_DISTANCE_RANGE))
        aim = draw(unit_vectors()) * draw(st.floats(0.0, AIM_RADIUS))
        Rk = _look_at(centre, aim, draw(st.floats(-math.pi, math.pi)))
        R.append(Rk)
        t.append(-Rk @ centre)
    R_all, t_all = np.stack(R), np.stack(t)
    centres = -np.einsum("kji,kj->ki", R_all, t_all)
    apart = np.linalg.norm(centres[:, None] - centres[None], axis=-1)
    scale = np.linalg.norm(centres, axis=-1)
    assume(bool(np.all(apart[np.triu_indices(n, 1)] >= BASELINE_MARGIN * np.minimum.outer(scale, scale)[np.triu_indices(n, 1)])))
    assume(_axes_spread(centres, R_all[:, 2]) >= AXES_MARGIN)
    R_rel = R_all[1:] @ R_all[0].T
    t_rel = t_all[1:] - R_rel @ t_all[0]
    assume(nearest_motion(R_rel, t_rel)["departure"] >= FAMILY_MARGIN)
    cam = np.einsum("kij,nj->kni", R_all, X) + t_all[:, None, :]
    distance = np.linalg.norm(t_all, axis=-1)
    assume(bool(np.all(cam[..., 2] > DEPTH_MARGIN * distance[:, None])))
    pix = cam @ K.T
    x = pix[..., :2] / pix[..., 2:3]
    return ImageCapture(K=K, R=R_all, t=t_all, X=X, x=x, image_size=size)


#: The share of observations a capture with unseen points hides (each drawn independently).
UNSEEN_SHARE = (0.0, 0.35)
#: Points every image of such a capture still sees: every pair keeps at least this many in
#: common (eight for F, the rest so that RANSAC's consensus and the resections have margin).
ALWAYS_SEEN = 20


@st.composite
def image_captures_with_unseen(
    draw: st.DrawFn, n_images: int | st.SearchStrategy[int] = IMAGE_COUNTS, *, n_points: int = 100
) -> ImageCapture:
    """A capture of :func:`image_captures` whose images each miss a drawn share of the points
    (NaN in ``x``), all but the first :data:`ALWAYS_SEEN`, which every image sees: every view
    sees >= 8 points in common with every other."""
    capture = draw(image_captures(n_images, n_points=n_points))
    share = draw(st.floats(*UNSEEN_SHARE))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.Generator(np.random.PCG64(seed))
    hidden = rng.uniform(size=capture.x.shape[:2]) < share
    hidden[:, :ALWAYS_SEEN] = False
    x = np.where(hidden[..., None], np.nan, capture.x)
    return ImageCapture(K=capture.K, R=capture.R, t=capture.t, X=capture.X, x=x, image_size=capture.image_size)


@st.composite
def image_captures_on_priors(
    draw: st.DrawFn, *, zero_skew: bool = False, square_pixels: bool = False,
    n_images: int | st.SearchStrategy[int] = IMAGE_COUNTS,
) -> ImageCapture:
    """A capture of :func:`image_captures` whose K (from :func:`camera_intrinsics`) satisfies
    the priors asked for: skew 0, ``fy = fx``. Its principal point is the image centre, so a
    known principal point is ``K[:2, 2]``."""
    K, _ = draw(camera_intrinsics())
    K = np.array(K)
    if zero_skew:
        K[0, 1] = 0.0
    if square_pixels:
        K[1, 1] = K[0, 0]
    return draw(image_captures(n_images, K=K))
