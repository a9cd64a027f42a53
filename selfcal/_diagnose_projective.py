"""Diagnosis of what a user has before self-calibration: projective cameras in any frame, or
tracks (critical motion sequences, Sturm 1997, 2000; paper sections 2-3; finding B6).

The scales ``s`` (eq. (1)) and ``s'`` (eq. (3)) are unknown here, so the scale-free equations
are judged (:mod:`selfcal.images._scales`): each route is calibrated first (its linear step,
:mod:`selfcal.images._linear`) and the Jacobian of its scale-free residual is read at the
solution found: the dimension of the family of solutions through it (``LinearResult.family``,
the singular values at the rounding level) and the gap that separates it from one
(``LinearResult.gap``). Both are those of the equations, which a change of projective frame
does not move (the residual of the image of the absolute conic does not depend on the frame),
so a critical capture shows as a family of solutions whatever frame its cameras come in. Then
the cameras are upgraded by the calibrated K (the plane at infinity fitted to the cameras for
that K, :func:`selfcal.images._quadric.dual_quadric_from_conic`) and the motion's nearest
critical family is named (:mod:`selfcal._motions`), or a sentence says why there is none.
Tracks go through the robust routes (:mod:`selfcal.images._tracks`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._calibrate import intrinsics_from_conic
from selfcal._diagnosis_thresholds import CAMERA_FILE_PRECISION, NEAR_CRITICAL_GAP
from selfcal._motions import nearest_motion
from selfcal._simulate import image_pairs
from selfcal._vech import unvech
from selfcal.images._calibration import IMAGE_METHODS
from selfcal.images._linear import LinearResult, kruppa_linear
from selfcal.images._quadric import dual_quadric_from_conic, plane_from_dual_quadric, quadric_linear
from selfcal.images._reconstruct import (
    canonicalize,
    fundamental_from_cameras,
    normalizing_intrinsics,
)
from selfcal.images._route import nearest_family, tracks_route
from selfcal.images._tracks import inlier_threshold, pair_geometry, track_reconstruction

__all__ = ["projective_diagnosis"]

_LABEL = {
    "kruppa": "Kruppa (unknown scales)",
    "quadric": "dual quadric (unknown scales)",
    "quadric_rank3": "dual quadric with the rank-3 constraint (unknown scales)",
}


def _normalised_cameras(P: NDArray[np.float64], K_N: NDArray[np.float64]) -> NDArray[np.float64]:
    """``K_N^-1 P_k`` in the frame where camera 1 is ``[I | 0]`` (:func:`canonicalize`)."""
    return np.asarray(canonicalize((np.linalg.inv(K_N) @ P)[None])[0], dtype=np.float64)


def _linear_of_cameras(P_N: NDArray[np.float64], method: str) -> LinearResult:
    n = P_N.shape[0]
    noise = np.array([CAMERA_FILE_PRECISION])
    if method == "kruppa":
        pairs = image_pairs(n, "all")
        i = [p[0] - 1 for p in pairs]
        j = [p[1] - 1 for p in pairs]
        F, e = fundamental_from_cameras(P_N[i], P_N[j])
        return kruppa_linear(F[None], e[None], np.eye(3), inconsistency=noise)
    return quadric_linear(P_N[None], np.eye(3), inconsistency=noise, rank3=method == "quadric_rank3")


def _solution_intrinsics(lin: LinearResult) -> NDArray[np.float64] | None:
    """K of the solution's conic (normalised coordinates), where it is definite."""
    if not np.all(np.isfinite(lin.solution[0, :6])):
        return None
    K, ok = intrinsics_from_conic(unvech(lin.solution[0, :6]))
    return np.asarray(K, dtype=np.float64) if bool(ok) else None


def _motion_of_cameras(P_N: NDArray[np.float64], K: NDArray[np.float64]) -> dict[str, Any] | None:
    """The nearest family of the cameras upgraded by K (normalised coordinates): the plane at
    infinity fitted for ``C = K K^T``, ``P_k H = lambda_k K [R_k | t_k]``."""
    import scipy.linalg

    omega = unvech(dual_quadric_from_conic(P_N[None], (K @ K.T)[None])[0])
    b = plane_from_dual_quadric(omega)
    if not np.all(np.isfinite(b)):
        return None
    H = np.eye(4)
    H[:3, :3] = K
    H[3, :3] = -b @ K
    R, t = [], []
    for camera in P_N @ H:
        M = np.linalg.solve(K, camera)
        Kr, Q = scipy.linalg.rq(M[:, :3])
        signs = np.sign(np.diag(Kr))
        Kr, Q = Kr * signs, signs[:, None] * Q
        tk = np.linalg.solve(Kr, M[:, 3])
        if np.linalg.det(Q) < 0:
            Q, tk = -Q, -tk
        R.append(Q)
        t.append(tk)
    R_all, t_all = np.stack(R), np.stack(t)
    R_rel = R_all[1:] @ R_all[0].T
    t_rel = t_all[1:] - R_rel @ t_all[0]
    return dict(nearest_motion(R_rel, t_rel))


def _verdict(lin: LinearResult) -> str:
    status = str(lin.status[0])
    if status == "critical":
        return "critical"
    if status == "near-critical" or float(lin.gap[0]) < NEAR_CRITICAL_GAP:
        return "near-critical"
    return "ok"


def _entry(lin: LinearResult, method: str, K_N: NDArray[np.float64], motion: dict[str, Any] | None, why: str) -> dict[str, Any]:
    K = _solution_intrinsics(lin)
    verdict = _verdict(lin)
    K_pixels = None if K is None else (K_N @ K)
    entry: dict[str, Any] = {
        "status": str(lin.status[0]),
        "family_dim": int(lin.family[0]),
        "gap": float(lin.gap[0]),
        "residual": float(lin.residual[0]),
        "K": None if K_pixels is None else (K_pixels / K_pixels[2, 2]).tolist(),
        "verdict": verdict,
        "nearest_motion": None if motion is None else motion["motion"],
        "departure": None if motion is None else float(motion["departure"]),
        "why_no_motion": "" if motion is not None else why,
    }
    label = _LABEL[method]
    if verdict == "critical":
        entry["advice"] = (
            f"{label}: the capture is critical, its scale-free equations have a family of solutions"
            f" of dimension {entry['family_dim']}, so K is not determined"
        )
    elif verdict == "near-critical":
        entry["advice"] = (
            f"{label}: near-critical (gap {entry['gap']:.2g}): noise of an ordinary capture can make"
            " it a family of solutions"
        )
    else:
        entry["advice"] = f"{label} is well-posed here (status {entry['status']})"
    return entry


def projective_diagnosis(cameras: dict[str, Any]) -> dict[str, Any]:
    """The diagnosis of projective cameras or tracks (module docstring).

    Parameters
    ----------
    cameras : dict
        ``{"kind": "projective", "P": (n, 3, 4), "image_size": (w, h)}`` (pixels, any frame)
        or ``{"kind": "tracks", "x": (n, N, 2), "image_size": (w, h) or None}``.

    Returns
    -------
    dict
        ``{"input", "n_images", "nearest_motion", "methods"}`` with, per route of
        :data:`selfcal.images.IMAGE_METHODS`: ``status`` (the linear step's), ``family_dim``
        (the dimension of the scale-free equations' family of solutions at the solution
        found), ``gap``, ``residual``, ``K`` (of the solution's conic, px, or None),
        ``verdict`` (``ok``, ``near-critical``, ``critical``), ``nearest_motion`` and
        ``departure`` after the upgrade by that K, or ``why_no_motion``, and ``advice``.
    """
    kind = cameras["kind"]
    methods: dict[str, dict[str, Any]] = {}
    if kind == "projective":
        P = np.asarray(cameras["P"], dtype=np.float64)
        K_N = normalizing_intrinsics(*cameras["image_size"])
        P_N = _normalised_cameras(P, K_N)
        n = P.shape[0]
        for method in IMAGE_METHODS:
            lin = _linear_of_cameras(P_N, method)
            K = _solution_intrinsics(lin)
            motion = None if K is None else _motion_of_cameras(P_N, K)
            why = "the solution's conic is not definite: no K to upgrade the cameras by" if K is None else (
                "the plane at infinity for this K is not determined by the cameras"
            )
            methods[method] = _entry(lin, method, K_N, motion, why)
    else:
        x = np.asarray(cameras["x"], dtype=np.float64)
        size = cameras.get("image_size") or (
            float(np.ceil(np.nanmax(x[..., 0]))), float(np.ceil(np.nanmax(x[..., 1])))
        )
        K_N = normalizing_intrinsics(*size)
        threshold = inlier_threshold(size)
        geometry = pair_geometry(x, threshold)
        use = track_reconstruction(x, geometry, K_N, threshold).use
        n = x.shape[0]
        for method in IMAGE_METHODS:
            lin = tracks_route(x, method, K_N, True, threshold, geometry).route.linear
            K = _solution_intrinsics(lin)
            motion = None if K is None else nearest_family(x, K_N @ K, (geometry, use))
            why = "the solution's conic is not definite: no K to upgrade the cameras by" if K is None else (
                "no metric reconstruction of the tracks for this K"
            )
            methods[method] = _entry(lin, method, K_N, motion, why)
    found = [methods[m] for m in IMAGE_METHODS if methods[m]["nearest_motion"] is not None]
    nearest = None
    if found:
        best = min(found, key=lambda e: (e["verdict"] != "ok", e["departure"]))
        nearest = {"motion": best["nearest_motion"], "departure": best["departure"]}
    return {"input": kind, "n_images": int(n), "pairs": "all", "nearest_motion": nearest, "methods": methods}
