"""The end-to-end experiment: images with pixel noise -> F (OpenCV) -> projective reconstruction
-> both self-calibration routes (pixel and normalised coordinates), linear and refined -> errors,
next to the paper's condition numbers of the same motions."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._linalg import CONDITION_KINDS, condition_number, row_normalize
from selfcal._matrices import kruppa_matrix, quadric_matrix
from selfcal._simulate import image_pairs, simulation_from_motion
from selfcal.beyond._scene import RigConfig, Scene, pixels_with_noise, scene_from_config
from selfcal.images._linear import LinearResult, intrinsics_error, kruppa_linear
from selfcal.images._quadric import plane_from_dual_quadric, quadric_linear
from selfcal.images._reconstruct import normalizing_intrinsics, projective_reconstruction
from selfcal.images._refine import refine_kruppa, refine_quadric
from selfcal.images._route import epipolar_rms, resection_rms
from selfcal.images._twoview import (
    epipole_from_fundamental,
    fundamental_distance,
    fundamental_from_points,
    fundamental_from_points_opencv,
)

__all__ = ["METHODS", "NOISE_LEVELS", "PARAMETERS", "run_end_to_end", "paper_conditions",
           "linear_steps_from_two_view"]

#: The four routes: Kruppa and the dual quadric, each in pixels and in Pollefeys' normalised
#: image coordinates.
METHODS = ("kruppa", "kruppa_n", "quadric", "quadric_n")

#: Pixel noise standard deviations (px) of the end-to-end study.
NOISE_LEVELS = (0.0, 0.25, 0.5, 1.0, 2.0)

#: The five intrinsic parameters whose errors are recorded, then their RMS relative to f.
PARAMETERS = ("fx", "fy", "skew", "u", "v", "relative")

Progress = Callable[[int, int], None]


def paper_conditions(scene: Scene) -> dict[str, NDArray[np.float64]]:
    """The paper's condition numbers of each trial's motion: exact F, e', s over the pairs
    (1, k), exact P, s' = 1 in the frame H(K, a, d) of section 3.3, row-normalised (remark 3),
    all three kinds. Keys ``kruppa_<kind>``, ``quadric_<kind>``, arrays (trials,)."""
    sim = simulation_from_motion(scene.K, scene.R, scene.t)
    A = row_normalize(kruppa_matrix(sim.F, sim.e, sim.s))
    B = row_normalize(quadric_matrix(sim.P, sim.s_quadric))
    out = {}
    for kind in CONDITION_KINDS:
        out[f"kruppa_{kind}"] = condition_number(A, kind)  # type: ignore[arg-type]
        out[f"quadric_{kind}"] = condition_number(B, kind)  # type: ignore[arg-type]
    return out


def linear_steps_from_two_view(
    F: NDArray[np.float64], e: NDArray[np.float64], P: NDArray[np.float64],
    P_N: NDArray[np.float64], K_N: NDArray[np.float64], x: NDArray[np.float64],
    X: NDArray[np.float64],
) -> dict[str, LinearResult]:
    """The four linear steps of the study on the same trials: Kruppa from F (T, m, 3, 3) and e'
    (T, m, 3), the dual quadric from the cameras P (T, n, 3, 4), each in pixels and in the
    normalised coordinates of K_N (``"kruppa"``, ``"kruppa_n"``, ``"quadric"``, ``"quadric_n"``),
    each judged against its data's inconsistency (from the pixels x (T, n, N, 2) and the
    reconstruction's points X (T, N, 4), as :func:`selfcal.calibrate_images` does)."""
    F_N = K_N.T @ F @ K_N
    e_N = np.linalg.solve(K_N, e[..., None])[..., 0]
    eye = np.eye(3)
    pairs_noise = epipolar_rms(x)
    camera_noise = resection_rms(x, X, K_N)
    return {
        "kruppa": kruppa_linear(F, e, K_N, inconsistency=pairs_noise),
        "kruppa_n": kruppa_linear(F_N, e_N, eye, inconsistency=pairs_noise),
        "quadric": quadric_linear(P, K_N, inconsistency=camera_noise),
        "quadric_n": quadric_linear(P_N, eye, inconsistency=camera_noise),
    }


def run_end_to_end(
    config: RigConfig,
    trials: int,
    seed: int,
    *,
    levels: Sequence[float] = NOISE_LEVELS,
    estimator: str = "opencv",
    methods: Sequence[str] = METHODS,
    refine: bool = True,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Run the experiment for one rig configuration.

    Parameters
    ----------
    config : RigConfig
    trials : int
        Trials (rigs) per noise level; the same rigs and the same standard normal pixel noise
        serve every level (common random numbers).
    seed : int
    levels : sequence of float
        Pixel noise standard deviations (px).
    estimator : {"opencv", "ours"}
        Which eight-point algorithm feeds the pipeline (the other is the cross-check).
    methods : subset of :data:`METHODS`
    refine : bool
        Run the nonlinear refinement (False: linear steps only).

    Returns
    -------
    dict of arrays
        Per (level, trial): ``err_<stage>_<method>_<param>`` (stage linear/refined),
        ``valid_<stage>_<method>``, ``status_linear_<method>`` (why there is no K, :data:`selfcal.
        images._linear.STATUSES`), ``residual_linear_<method>`` (the scale-free residual of the
        scales), ``converged_linear_<method>``, ``iterations_<method>``,
        ``nfev_<method>``, ``cond_est_<method>_<kind>`` (the row-normalised matrix whose null
        vector was taken), ``cond_paper_<side>_<kind>`` (:func:`paper_conditions`),
        ``F_opencv_vs_ours``, ``F_opencv_vs_ours_float32`` (pairs' max distance),
        ``F_error``; plus ``level`` and ``trial`` columns and ``meta``.
    """
    if estimator not in ("opencv", "ours"):
        raise ValueError(f"estimator: expected 'opencv' or 'ours' but got {estimator!r}")
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        raise ValueError(f"methods: expected a subset of {METHODS} but got {unknown}")
    scene = scene_from_config(config, trials, seed)
    K_N = normalizing_intrinsics(config.width, config.height)
    pairs = image_pairs(config.n_images, "all")
    i = [p[0] - 1 for p in pairs]
    j = [p[1] - 1 for p in pairs]
    exact = simulation_from_motion(scene.K, scene.R, scene.t, pairs="all")
    paper = paper_conditions(scene)
    L = len(levels)
    rows: dict[str, NDArray[Any]] = {}

    def put(name: str, value: Any) -> None:
        rows[name] = np.broadcast_to(np.asarray(value), (L * trials,)).copy()

    total = 1 + (L * trials if refine else 0)
    # per level: F (OpenCV and ours), epipoles, reconstruction; stacked (level-major) so that
    # the linear steps run as one batch
    Fs, es, Ps, PNs, xs, Xs, cross, cross32, ferr = [], [], [], [], [], [], [], [], []
    for sigma in levels:
        x = pixels_with_noise(scene, sigma, seed)
        F_cv = fundamental_from_points_opencv(x[:, i], x[:, j])
        F_ours = fundamental_from_points(x[:, i], x[:, j])
        x32 = x.astype(np.float32).astype(np.float64)
        F_ours32 = fundamental_from_points(x32[:, i], x32[:, j])
        F = F_cv if estimator == "opencv" else F_ours
        cross.append(fundamental_distance(F_cv, F_ours).max(axis=-1))
        cross32.append(fundamental_distance(F_cv, F_ours32).max(axis=-1))
        ferr.append(fundamental_distance(F, exact.F).max(axis=-1))
        P_N, P, X = projective_reconstruction(F[:, 0], x, K_N)
        # the inconsistency of the pixels the eight-point algorithm saw: OpenCV takes float32
        xs.append(x32 if estimator == "opencv" else x)
        Xs.append(X)
        Fs.append(F)
        es.append(epipole_from_fundamental(F))
        Ps.append(P)
        PNs.append(P_N)
    F, e, P, P_N, x_all, X_all = (np.concatenate(v) for v in (Fs, es, Ps, PNs, xs, Xs))
    K_true = np.broadcast_to(scene.K, (L * trials, 3, 3))
    put("level", np.repeat(np.asarray(levels, dtype=float), trials))
    put("trial", np.tile(np.arange(trials), L))
    put("aim_spread", np.tile(scene.extra["aim_spread"], L))
    put("F_opencv_vs_ours", np.concatenate(cross))
    put("F_opencv_vs_ours_float32", np.concatenate(cross32))
    put("F_error", np.concatenate(ferr))
    for name, value in paper.items():
        put(f"cond_paper_{name}", np.tile(value, L))
    linear = linear_steps_from_two_view(F, e, P, P_N, K_N, x_all, X_all)
    for m in methods:
        lin = linear[m]
        back = K_N if m.endswith("_n") else np.eye(3)
        err = intrinsics_error(back @ lin.K, K_true)
        for p in PARAMETERS:
            put(f"err_linear_{m}_{p}", np.where(lin.valid, err[p], np.nan))
        put(f"valid_linear_{m}", lin.valid)
        put(f"status_linear_{m}", lin.status)
        put(f"residual_linear_{m}", lin.residual)
        put(f"converged_linear_{m}", lin.converged)
        put(f"iterations_{m}", lin.iterations)
        for kind in CONDITION_KINDS:
            put(f"cond_est_{m}_{kind}", condition_number(lin.matrix, kind))  # type: ignore[arg-type]
    done = 1
    if progress is not None:
        progress(done, total)
    if refine:
        F_N = K_N.T @ F @ K_N
        e_N = np.linalg.solve(K_N, e[..., None])[..., 0]
        n_all = L * trials
        refined = {m: np.full((n_all, 3, 3), np.nan) for m in methods}
        valid = {m: np.zeros(n_all, dtype=bool) for m in methods}
        converged = {m: np.zeros(n_all, dtype=bool) for m in methods}
        nfev = {m: np.zeros(n_all, dtype=np.int64) for m in methods}
        for t in range(n_all):
            for m in methods:
                lin = linear[m]
                normalised = m.endswith("_n")
                prior = np.eye(3) if normalised else K_N
                start = lin.K[t] if lin.valid[t] else prior
                if m.startswith("kruppa"):
                    Ft, et = (F_N[t], e_N[t]) if normalised else (F[t], e[t])
                    fit = refine_kruppa(Ft, et, start, frame=prior)
                else:
                    Pt = P_N[t] if normalised else P[t]
                    assert lin.omega is not None
                    b = plane_from_dual_quadric(lin.omega[t]) if lin.valid[t] else np.zeros(3)
                    fit = refine_quadric(Pt[1:], start, b, frame=prior)
                refined[m][t] = (K_N @ fit.K) if normalised else fit.K
                valid[m][t] = fit.valid
                converged[m][t] = fit.converged
                nfev[m][t] = fit.nfev
            done += 1
            if progress is not None:
                progress(done, total)
        for m in methods:
            err = intrinsics_error(refined[m], K_true)
            for p in PARAMETERS:
                put(f"err_refined_{m}_{p}", np.where(valid[m], err[p], np.nan))
            put(f"valid_refined_{m}", valid[m])
            put(f"converged_refined_{m}", converged[m])
            put(f"nfev_{m}", nfev[m])
    data: dict[str, Any] = dict(rows)
    data["meta"] = {
        "config": config.as_dict(),
        "trials": trials,
        "seed": int(seed),
        "levels": [float(v) for v in levels],
        "estimator": estimator,
        "methods": list(methods),
        "pairs": [list(p) for p in pairs],
        "points_outside_image": scene.extra["points_outside_image"],
        "refined": bool(refine),
    }
    return data
