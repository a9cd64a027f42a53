"""Motion families of critical motion sequences and the distance of a motion from each.

Sturm (1997, "Critical motion sequences for monocular self-calibration and uncalibrated
Euclidean reconstruction") classifies the camera motions for which self-calibration with
constant intrinsics is ambiguous; Sturm (2000, "A case against Kruppa's equations for camera
self-calibration") adds motions that are critical for the Kruppa equations only. The families
here are the ones a capture meets in practice:

* ``general``: the paper's random motions (section 3.3), drawn by :func:`selfcal.simulate`;
* ``pure_translation``: ``R_k = I``;
* ``parallel_axes``: every ``R_k`` about one axis ``u``, arbitrary translations;
* ``planar``: as ``parallel_axes`` with every camera centre in one plane orthogonal to ``u``;
* ``orbital``: a turntable, every camera the first one turned about one line that meets the
  first optical axis at the fixation point ``f``;
* ``fixating``: every centre on a sphere about ``f``, every optical axis through ``f``, any roll;
* ``half_turns``: every ``R_k`` (relative to image 1) a rotation by pi.

Conventions are :func:`selfcal.simulate`'s: camera 1 is ``K [I | 0]``, camera k is
``K [R_k | t_k]``, its centre is ``c_k = -R_k^T t_k`` and its optical axis is the third row of
``R_k``. A motion departs from its family by ``departure`` (radians): every camera k >= 2 is
turned about its own centre by that angle about a random axis (``R_k <- E_k R_k``,
``t_k <- E_k t_k``), which tilts a common rotation axis, brings a rotation off the identity or
off a half turn, and moves an optical axis off the fixation point by ``sin(departure)`` times
the sphere's radius.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import rotation_from_axis_angle
from selfcal._random import trial_draws
from selfcal._validation import EPS

__all__ = [
    "MOTIONS",
    "FAMILIES",
    "family_motion_draws",
    "depart_motions",
    "departure_from_motion",
    "nearest_motion",
]

#: Every motion :func:`selfcal.simulate` can draw; ``general`` first (the default).
MOTIONS = (
    "general",
    "pure_translation",
    "parallel_axes",
    "planar",
    "orbital",
    "fixating",
    "half_turns",
)
#: The critical-motion candidates, most specific first (a nearest-family tie goes to the first).
FAMILIES = ("pure_translation", "orbital", "planar", "half_turns", "parallel_axes", "fixating")

#: A fitted departure below this many eps (times the number of images, for the sums of the fit)
#: is rounding of the rotations and translations (orthonormal to ~10 eps, see
#: selfcal._geometry.ORTHONORMALITY_TOL), not a departure.
ROUNDING_FACTOR = 256


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _check_motion(motion: str) -> None:
    if motion not in MOTIONS:
        raise ValueError(f"motion: expected one of {list(MOTIONS)} but got {motion!r}")


def family_motion_draws(
    motion: str,
    n_images: int,
    seed: int,
    experiment: str,
    lo: float,
    hi: float,
    translation_scale: float,
    start: int,
    stop: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rotations (T, n-1, 3, 3) and translations (T, n-1, 3) of trials ``start .. stop-1`` of
    one critical family (not ``general``, which :func:`selfcal.simulate` draws itself).

    Angles are uniform on ``(lo, hi)`` (``half_turns``: pi); axes uniform on the sphere; the
    common axis ``u`` of a trial comes from the stream ``"family-axis"``; translations are
    ``translation_scale`` times standard normal 3-vectors (``planar``: their part orthogonal
    to ``u``); ``orbital`` and ``fixating`` put the fixation point at
    ``f = translation_scale * e3`` on the first optical axis, so the sphere's radius is
    ``translation_scale``.
    """
    _check_motion(motion)
    if motion == "general":
        raise ValueError("motion: 'general' is drawn by selfcal.simulate itself")
    T = stop - start
    u = _unit(trial_draws(seed, experiment, "family-axis", 0, (3,), start, stop))
    Rs, ts = [], []
    e3 = np.array([0.0, 0.0, 1.0])
    for image in range(2, n_images + 1):
        axis = _unit(trial_draws(seed, experiment, "axis", image, (3,), start, stop))
        w = trial_draws(seed, experiment, "angle", image, (), start, stop, "uniform")
        angle = lo + (hi - lo) * w
        z = translation_scale * trial_draws(
            seed, experiment, "translation", image, (3,), start, stop
        )
        if motion == "pure_translation":
            R = np.broadcast_to(np.eye(3), (T, 3, 3)).copy()
            t = z
        elif motion in ("parallel_axes", "planar", "orbital"):
            R = rotation_from_axis_angle(u, angle)
            t = z - np.sum(z * u, axis=-1, keepdims=True) * u if motion == "planar" else z
        elif motion == "half_turns":
            R = rotation_from_axis_angle(axis, np.full(T, np.pi))
            t = z
        else:  # fixating
            R = rotation_from_axis_angle(axis, angle)
        if motion in ("orbital", "fixating"):
            # c_k = f - r R_k^T e3 on the sphere |c - f| = r, optical axis R_k^T e3 through f:
            # t_k = -R_k c_k = r (e3 - R_k e3) for f = r e3
            t = translation_scale * (e3 - R[..., :, 2])
        Rs.append(R)
        ts.append(t)
    return np.stack(Rs, axis=1), np.stack(ts, axis=1)


def depart_motions(
    R: NDArray[np.float64],
    t: NDArray[np.float64],
    departure: float,
    seed: int,
    experiment: str,
    start: int,
    stop: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Turn every camera k >= 2 about its own centre by ``departure`` radians about a random
    axis (stream ``"departure-axis"``): ``R_k <- E_k R_k``, ``t_k <- E_k t_k``."""
    if departure == 0:
        return R, t
    axes = np.stack(
        [
            trial_draws(seed, experiment, "departure-axis", image, (3,), start, stop)
            for image in range(2, R.shape[-3] + 2)
        ],
        axis=1,
    )
    E = rotation_from_axis_angle(_unit(axes), np.full(axes.shape[:-1], float(departure)))
    return E @ R, (E @ t[..., None])[..., 0]


def _axis_angle(R: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Angle in [0, pi] (accurate everywhere, from atan2) of rotations (..., 3, 3)."""
    skew = R - np.swapaxes(R, -1, -2)
    sin = np.linalg.norm(skew, axis=(-2, -1)) / (2 * np.sqrt(2))
    cos = (np.trace(R, axis1=-2, axis2=-1) - 1) / 2
    return np.arctan2(sin, cos), skew


def _common_axis_residual(R: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    """max_k |(R_k - I) u| for the unit u that best solves R_k u = u, and that u."""
    stacked = (R - np.eye(3)).reshape(-1, 3)
    _, _, Vt = np.linalg.svd(stacked)
    u = Vt[-1]
    return float(np.max(np.linalg.norm((R - np.eye(3)) @ u, axis=-1))), u


def _fixation_residual(R: NDArray[np.float64], t: NDArray[np.float64]) -> float:
    """Largest distance of an optical axis from the best fixation point, and largest spread of
    the centres' distances from it, relative to the mean distance (the sphere's radius)."""
    centres = np.concatenate([np.zeros((1, 3)), -(np.swapaxes(R, -1, -2) @ t[..., None])[..., 0]])
    axes = np.concatenate([np.array([[0.0, 0.0, 1.0]]), R[..., 2, :]])
    proj = np.eye(3) - axes[:, :, None] * axes[:, None, :]
    # f on every optical axis, (I - a a^T)(f - c_k) = 0, and at one distance from every centre,
    # 2 (c_k - c_1) . f = |c_k|^2 - |c_1|^2 (each row divided by |c_k - c_1|, so both kinds of
    # row are in units of length): the distance rows fix f along the axes where those are
    # nearly one line (cameras facing each other across the sphere)
    rows_axis = proj.reshape(-1, 3)
    rhs_axis = np.einsum("kij,kj->ki", proj, centres).reshape(-1)
    chord = centres[1:] - centres[0]
    length = np.linalg.norm(chord, axis=-1)
    keep = length > 0
    rows_dist = 2 * chord[keep] / length[keep, None]
    rhs_dist = (np.sum(centres[1:] ** 2, axis=-1) - np.sum(centres[0] ** 2))[keep] / length[keep]
    f = np.linalg.lstsq(
        np.concatenate([rows_axis, rows_dist]), np.concatenate([rhs_axis, rhs_dist]), rcond=None
    )[0]
    radius = np.linalg.norm(centres - f, axis=-1)
    scale = float(np.mean(radius))
    if not scale > 0:
        return float("inf")
    off_axis = np.linalg.norm(np.einsum("kij,kj->ki", proj, f - centres), axis=-1)
    return float(max(np.max(off_axis), np.max(np.abs(radius - scale))) / scale)


def departure_from_motion(R: Any, t: Any, motion: str) -> float:
    """The fitted departure of one motion sequence from a family (dimensionless, ~radians).

    Parameters
    ----------
    R, t : array_like (n-1, 3, 3) and (n-1, 3)
        Motions of images 2..n relative to image 1 (:func:`selfcal.simulate`'s convention).
    motion : str
        One of :data:`FAMILIES`.

    Returns
    -------
    float
        0 up to rounding for a member: ``pure_translation`` the largest rotation angle;
        ``parallel_axes`` ``max_k |(R_k - I) u|`` for the best common axis u; ``planar`` that
        or the largest height of a centre along u relative to the largest centre distance;
        ``fixating`` the largest distance of an optical axis from the best fixation point (or
        spread of the centres' distances from it) relative to the sphere's radius; ``orbital``
        the larger of the ``parallel_axes`` and ``fixating`` ones (a fixating motion about one
        axis is a turntable); ``half_turns`` the largest ``pi - angle``.
    """
    if motion not in FAMILIES:
        raise ValueError(f"motion: expected one of {list(FAMILIES)} but got {motion!r}")
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    angle, _ = _axis_angle(R)
    if motion == "pure_translation":
        return float(np.max(angle))
    if motion == "half_turns":
        return float(np.max(np.pi - angle))
    if motion == "fixating":
        return _fixation_residual(R, t)
    axis_residual, u = _common_axis_residual(R)
    if motion == "parallel_axes":
        return axis_residual
    if motion == "orbital":
        return max(axis_residual, _fixation_residual(R, t))
    centres = -(np.swapaxes(R, -1, -2) @ t[..., None])[..., 0]
    size = float(np.max(np.linalg.norm(centres, axis=-1)))
    height = float(np.max(np.abs(centres @ u))) / size if size > 0 else 0.0
    return max(axis_residual, height)


def nearest_motion(R: Any, t: Any) -> dict[str, Any]:
    """The nearest family of one motion sequence and every family's fitted departure.

    Returns ``{"motion", "departure", "departures"}``: the family with the smallest fitted
    departure (:func:`departure_from_motion`), ties within rounding
    (:data:`ROUNDING_FACTOR` eps times the number of images) going to the most specific
    family (:data:`FAMILIES` order).
    """
    R = np.asarray(R, dtype=float)
    departures = {m: departure_from_motion(R, t, m) for m in FAMILIES}
    tol = ROUNDING_FACTOR * EPS * (R.shape[0] + 1)
    best = min(departures.values())
    motion = next(m for m in FAMILIES if departures[m] <= max(best, tol))
    return {"motion": motion, "departure": departures[motion], "departures": departures}
