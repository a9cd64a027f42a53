"""Near-critical captures end to end: the linear calibration error from noisy images.

The families whose cameras see one scene, ``fixating`` and ``orbital`` (the object walk-around
and the turntable, :mod:`selfcal._motions`), imaged with the paper's camera (section 3.3) and
0.5 px of pixel noise, through the pipeline of the study beyond the paper (normalised
eight-point F, projective reconstruction, the linear Kruppa and dual-quadric steps in
normalised coordinates, :mod:`selfcal.beyond`), as ``departure`` goes from 0.1 rad down to
1e-6. The other families draw cameras looking anywhere and are measured from exact data only
(:mod:`selfcal.audit._critical`).

Each trial's noise-free capture is also diagnosed as ``selfcal diagnose`` would
(:func:`selfcal._diagnose.diagnosis_from_cameras`, per method: ``ok``, ``near-critical`` or
``critical``): a K that a linear step returns on a capture flagged for that method is one the
step should not have returned, since the data cannot determine it; the curves count them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import selfcal as sc
from selfcal._diagnose import diagnosis_from_cameras
from selfcal._random import trial_draws
from selfcal.beyond._experiment import linear_steps_from_two_view
from selfcal.beyond._scene import PAPER_RIG
from selfcal.images._linear import intrinsics_error
from selfcal.images._reconstruct import normalizing_intrinsics, projective_reconstruction
from selfcal.images._twoview import epipole_from_fundamental, fundamental_from_points

__all__ = ["IMAGE_FAMILIES", "PIXEL_NOISE", "image_curves"]

#: Families whose every camera looks at the fixation point, so one scene is in every image.
IMAGE_FAMILIES = ("fixating", "orbital")
#: Pixel noise (standard deviation, px).
PIXEL_NOISE = 0.5
#: Sphere radius (camera distance to the fixation point) and scene-ball radius, world units:
#: the ball subtends about 11 degrees, inside the paper camera's 1024 x 768 field of view.
CAMERA_DISTANCE = 5.0
BALL_RADIUS = 1.0
#: Scene points per capture.
N_POINTS = 50
#: The method ``selfcal diagnose`` judges for each linear step of the curves: Kruppa with its
#: scales estimated has the equations of Kruppa with known scales, the linear dual quadric
#: those of B(s').
DIAGNOSED = {"kruppa_n": "kruppa", "quadric_n": "quadric"}


def _pixels(sim: sc.Simulation, seed: int, experiment: str) -> np.ndarray:
    """Pixels (T, n, N, 2) of a ball about the fixation point, with :data:`PIXEL_NOISE`."""
    T, n = sim.trials, sim.n_images
    z = trial_draws(seed, experiment, "points-direction", 0, (N_POINTS, 3), 0, T)
    u = trial_draws(seed, experiment, "points-radius", 0, (N_POINTS,), 0, T, "uniform")
    X = BALL_RADIUS * np.cbrt(u)[..., None] * z / np.linalg.norm(z, axis=-1, keepdims=True)
    X = X + np.array([0.0, 0.0, CAMERA_DISTANCE])  # camera 1's frame: f = r e3
    eye = np.broadcast_to(np.eye(3), (T, 1, 3, 3))
    R = np.concatenate([eye, sim.R], axis=1)
    t = np.concatenate([np.zeros((T, 1, 3)), sim.t], axis=1)
    cam = (R[:, :, None] @ X[:, None, :, :, None])[..., 0] + t[:, :, None]
    pix = (sim.K @ cam[..., None])[..., 0]
    x = pix[..., :2] / pix[..., 2:3]
    noise = np.stack(
        [
            trial_draws(seed, experiment, "pixel-noise", k, (N_POINTS, 2), 0, T)
            for k in range(1, n + 1)
        ],
        axis=1,
    )
    return x + PIXEL_NOISE * noise


def _flagged(sim: sc.Simulation, method: str) -> np.ndarray:
    """Per trial: does ``selfcal diagnose`` flag the noise-free capture near-critical or
    critical for ``method``?"""
    K = np.asarray(sim.K, dtype=float)
    out = []
    for t in range(sim.trials):
        cameras = {"kind": "motion", "K": K if K.ndim == 2 else K[t], "R": sim.R[t], "t": sim.t[t]}
        verdict = diagnosis_from_cameras(cameras, "all")["methods"][method]["verdict"]
        out.append(verdict != "ok")
    return np.array(out, dtype=bool)


def image_curves(seed: int, n_images: int, trials: int, departures: np.ndarray) -> dict[str, Any]:
    """Median (quartiles) relative RMS error of K from the linear steps in normalised
    coordinates, the share of trials with a valid K, and the valid Ks returned on captures
    ``selfcal diagnose`` flags for the method (their count and median error), per family,
    method and departure."""
    K_N = normalizing_intrinsics(PAPER_RIG.width, PAPER_RIG.height)
    K = np.array(PAPER_RIG.K)
    pairs = sc.image_pairs(n_images, "all")
    i = [p[0] - 1 for p in pairs]
    j = [p[1] - 1 for p in pairs]
    out: dict[str, Any] = {
        "departures": [float(d) for d in departures],
        "pixel_noise": PIXEL_NOISE,
        "families": {},
    }
    for motion in IMAGE_FAMILIES:
        family: dict[str, Any] = {
            m: {"error": [], "valid": [], "flagged": [], "returned_flagged": [], "flagged_error": []}
            for m in ("kruppa_n", "quadric_n")
        }
        for departure in departures:
            experiment = f"critical-images-{motion}"
            sim = sc.simulate(
                n_images,
                trials,
                seed,
                experiment=experiment,
                K=K,
                motion=motion,
                departure=float(departure),
                translation_scale=CAMERA_DISTANCE,
            )
            x = _pixels(sim, seed, experiment)
            F = fundamental_from_points(x[:, i], x[:, j])
            e = epipole_from_fundamental(F)
            P_N, P, X = projective_reconstruction(F[:, 0], x, K_N)
            linear = linear_steps_from_two_view(F, e, P, P_N, K_N, x, X)
            for method in ("kruppa_n", "quadric_n"):
                result = linear[method]
                err = intrinsics_error(K_N @ result.K, np.broadcast_to(K, result.K.shape))[
                    "relative"
                ]
                err = np.where(result.valid & np.isfinite(err), err, np.inf)
                q = np.quantile(err, [0.25, 0.5, 0.75], method="inverted_cdf")
                family[method]["error"].append([float(v) if np.isfinite(v) else None for v in q])
                family[method]["valid"].append(float(np.mean(np.isfinite(err))))
                flagged = _flagged(sim, DIAGNOSED[method])
                returned = flagged & np.isfinite(err)
                family[method]["flagged"].append(int(flagged.sum()))
                family[method]["returned_flagged"].append(int(returned.sum()))
                family[method]["flagged_error"].append(
                    float(np.median(err[returned])) if returned.any() else None
                )
        out["families"][motion] = family
    return out
