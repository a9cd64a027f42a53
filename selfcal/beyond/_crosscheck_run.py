"""Data of the PoseLib cross-check (special case: zero skew, unit aspect, known principal point)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from selfcal._simulate import simulation_from_motion
from selfcal.beyond._crosscheck import (
    focal_condition_number,
    focal_from_fundamental_kruppa,
    focals_from_fundamental_poselib,
)
from selfcal.beyond._scene import PAPER_RIG, pixels_with_noise, scene_from_config
from selfcal.images._twoview import fundamental_from_points_opencv

__all__ = ["SPECIAL_RIG", "crosscheck_data", "AGREEMENT_TOL"]

#: The paper's camera with zero skew (K12 = 0): unit aspect, square pixels, principal point at
#: the image centre, the special case of focal length from F.
SPECIAL_RIG = dataclasses.replace(
    PAPER_RIG, name="special", K=((1200.0, 0.0, 512.0), (0.0, 1200.0, 384.0), (0.0, 0.0, 1.0))
)

#: At zero noise, from the exact F, selfcal's focal length and PoseLib's must agree to half the
#: float64 digits, sqrt(eps) ~ 1.5e-8 relative: both solve the same equations exactly; ours
#: stops Levenberg-Marquardt at ~1e-12 and both inherit the componentwise conditioning of f
#: with respect to the entries of a pixel-coordinate F (measured up to ~1e4 here, so
#: eps * kappa <= ~1e-12). A convention slip (F transposed, a wrong principal point) gives a
#: disagreement of order 1.
AGREEMENT_TOL = float(np.sqrt(np.finfo(np.float64).eps))


def crosscheck_data(trials: int, seed: int, levels: Sequence[float]) -> dict[str, Any]:
    """Focal lengths of pair (1, 2) from selfcal's Kruppa route and from PoseLib.

    Returns
    -------
    dict
        ``rows``: list of per-(source, trial) dicts with ``source`` ("exact" for F from the
        motion, else the pixel noise level of OpenCV's F), ``f_selfcal``, ``f_poselib_1``,
        ``f_poselib_2``, ``ok_selfcal``, and, for the exact source, ``kappa`` (componentwise
        condition number of PoseLib's f); ``f_true``, ``settings``.
    """
    scene = scene_from_config(SPECIAL_RIG, trials, seed, experiment="beyond-poselib")
    exact = simulation_from_motion(scene.K, scene.R, scene.t)
    pp = np.array([SPECIAL_RIG.K[0][2], SPECIAL_RIG.K[1][2]])
    rows: list[dict[str, Any]] = []
    sources: list[tuple[str, np.ndarray]] = [("exact", exact.F[:, 0])]
    for sigma in levels:
        x = pixels_with_noise(scene, sigma, seed, experiment="beyond-poselib")
        sources.append((f"{sigma:g}", fundamental_from_points_opencv(x[:, 0], x[:, 1])))
    for source, F in sources:
        for t in range(trials):
            f_ours, ok = focal_from_fundamental_kruppa(F[t], pp)
            f1, f2 = focals_from_fundamental_poselib(F[t], pp)
            row = {
                "source": source,
                "trial": t,
                "f_selfcal": f_ours,
                "ok_selfcal": ok,
                "f_poselib_1": f1,
                "f_poselib_2": f2,
            }
            if source == "exact":
                row["kappa"] = focal_condition_number(F[t], pp)
            rows.append(row)
    return {
        "rows": rows,
        "f_true": SPECIAL_RIG.K[0][0],
        "settings": {
            "trials": trials,
            "seed": int(seed),
            "rig": SPECIAL_RIG.as_dict(),
            "levels": [float(v) for v in levels],
            "pair": [1, 2],
            "agreement_tol": AGREEMENT_TOL,
        },
    }
