"""Simulated captures for the bundle adjustment at the size of a real one: cameras on an arc
around a cloud of points, each point seen in a random share of the images (the tracks of a
real capture), pixel noise, and a start near the truth (for :mod:`selfcal.images._bundle`,
which takes an explicit start when points are not seen in every image).

Every draw comes from :func:`selfcal._random.generator_for` keyed by the seed and the stream,
so the same seed gives the same capture.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import rotation_from_axis_angle
from selfcal._random import generator_for
from selfcal.images._bundle import reconstruction_in_gauge
from selfcal.images._metric import MetricReconstruction

__all__ = ["ArcCapture", "arc_capture", "look_at"]

#: The camera of the simulated captures: 1280 x 960 pixels, a 60 degree horizontal field.
ARC_K = np.array([[1100.0, 0.0, 640.0], [0.0, 1100.0, 480.0], [0.0, 0.0, 1.0]])

EXPERIMENT = "capture/arc"


@dataclass(frozen=True)
class ArcCapture:
    """A simulated capture.

    Attributes
    ----------
    x : ndarray (n, N, 2)
        Noisy pixels, NaN where a point is not seen.
    x_all : ndarray (n, N, 2)
        The same noisy pixels of every observation, seen or not (for controls).
    K : ndarray (3, 3)
        True intrinsics.
    truth : MetricReconstruction
        True cameras and points, in the gauge of the bundle adjustment.
    K_start : ndarray (3, 3)
        Start intrinsics (the truth perturbed).
    start : MetricReconstruction
        Start cameras and points: the truth perturbed, moved into the gauge.
    """

    x: NDArray[np.float64]
    x_all: NDArray[np.float64]
    K: NDArray[np.float64]
    truth: MetricReconstruction
    K_start: NDArray[np.float64]
    start: MetricReconstruction


def look_at(centre: NDArray[np.float64], target: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotations (..., 3, 3), world -> camera, of cameras at ``centre`` (..., 3) whose optical
    axis (+z) points at ``target`` (..., 3) and whose image rows (+y) run as near to world -y
    as the axis allows (world up is +y)."""
    z = target - centre
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    down = np.broadcast_to(np.array([0.0, -1.0, 0.0]), z.shape)
    x = np.cross(down, z)
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-2)


def _small_rotations(g: np.random.Generator, count: int, angle: float) -> NDArray[np.float64]:
    axis = g.standard_normal((count, 3))
    return np.asarray(rotation_from_axis_angle(axis, angle * g.standard_normal(count)), dtype=np.float64)


def arc_capture(
    n_views: int = 10,
    n_points: int = 10_000,
    *,
    sigma: float = 0.5,
    visibility: float = 0.7,
    seed: int = 0,
    arc_degrees: float = 60.0,
    distance: float = 6.0,
    start_error: float = 1e-2,
) -> ArcCapture:
    """Cameras on an arc (``arc_degrees`` about the y axis, ``distance`` from the origin), each
    aimed at a point near the origin, points uniform in the unit ball; each observation seen
    with probability ``visibility``, Gaussian noise of ``sigma`` px. The start: rotations off
    by ~``start_error`` rad, camera centres and points by ~``start_error`` (the ball's radius
    is 1), fx, fy by ~3 % and the principal point by ~10 px.
    """
    g = generator_for(seed, EXPERIMENT, "geometry", 0, 0)
    angles = np.radians(np.linspace(-arc_degrees / 2, arc_degrees / 2, n_views))
    centres = distance * np.stack([np.sin(angles), np.zeros(n_views), -np.cos(angles)], axis=-1)
    centres[:, 1] += 0.3 * g.standard_normal(n_views)
    aims = 0.1 * g.standard_normal((n_views, 3))
    R = look_at(centres, aims)
    t = -np.einsum("kab,kb->ka", R, centres)
    direction = g.standard_normal((n_points, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    X = direction * g.random(n_points)[:, None] ** (1 / 3)
    Xc = np.einsum("kab,jb->kja", R, X) + t[:, None, :]
    pixels = Xc @ ARC_K.T
    pixels = pixels[..., :2] / pixels[..., 2:]
    noise = generator_for(seed, EXPERIMENT, "pixel-noise", 0, 0).standard_normal(pixels.shape)
    seen = generator_for(seed, EXPERIMENT, "visibility", 0, 0).random((n_views, n_points)) < visibility
    x_all = pixels + sigma * noise
    x = np.where(seen[..., None], x_all, np.nan)
    p = generator_for(seed, EXPERIMENT, "start", 0, 0)
    R0 = _small_rotations(p, n_views, start_error) @ R
    centres0 = centres + start_error * p.standard_normal(centres.shape)
    t0 = -np.einsum("kab,kb->ka", R0, centres0)
    X0 = X + start_error * p.standard_normal(X.shape)
    K0 = ARC_K.copy()
    K0[0, 0] *= 1 + 0.03 * p.standard_normal()
    K0[1, 1] *= 1 + 0.03 * p.standard_normal()
    K0[:2, 2] += 10 * p.standard_normal(2)
    return ArcCapture(
        x=x, x_all=x_all, K=ARC_K.copy(), truth=reconstruction_in_gauge(R, t, X), K_start=K0,
        start=reconstruction_in_gauge(R0, t0, X0),
    )
