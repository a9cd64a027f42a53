"""Diagnosis of a user's cameras: which self-calibration method is critical, near-critical or
well-posed for this capture (critical motion sequences, Sturm 1997, 2000; paper sections 2-3).

The cameras come as relative motions ``R``, ``t`` with ``K``, as metric cameras ``P`` (n, 3, 4)
``= lambda_k K [R_k | t_k]`` with one K (a reconstruction in a Euclidean frame, as SfM tools
write them), or as fundamental matrices ``F`` with epipoles ``e`` and ``K``. Projective
cameras ``P`` (K factors that differ) and tracks ``x`` are what a user has before
self-calibration: they are diagnosed by :mod:`selfcal._diagnose_projective`. The diagnosis
builds the exact equations of each method at the cameras' own K (the Kruppa matrix ``A(s)``
with its scales, the scale-free Kruppa constraints of claim C11, the dual-quadric ``B(s')`` and
``B(s')`` with ``det Omega* = 0``) and reads their numerical null spaces, condition numbers and
the nearest critical family of the motion (:mod:`selfcal._motions`).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal import _generated as gen
from selfcal._calibrate import (
    RANK_LOSS_FACTOR,
    _equilibrated_svd,
    null_space_dimension,
    rank3_candidates,
)
from selfcal._diagnosis_thresholds import CAMERA_FILE_PRECISION, NEAR_CRITICAL_GAP
from selfcal._linalg import condition_number
from selfcal._motions import nearest_motion
from selfcal._simulate import image_pairs, simulation_from_motion
from selfcal._validation import EPS
from selfcal._vech import unvech, vech

__all__ = [
    "NEAR_CRITICAL_GAP",
    "DIAGNOSED_METHODS",
    "cameras_from_file",
    "diagnosis_from_cameras",
    "diagnosis_from_file",
    "summary_from_diagnosis",
]

#: The methods diagnosed, with their unknown counts.
DIAGNOSED_METHODS = ("kruppa", "kruppa_scale_free", "quadric", "quadric_rank3")

_LABEL = {
    "kruppa": "Kruppa (known scales)",
    "kruppa_scale_free": "Kruppa (unknown scales)",
    "quadric": "dual quadric (linear)",
    "quadric_rank3": "dual quadric with the rank-3 constraint",
}


def _array(data: Any, name: str, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    try:
        a = np.asarray(data, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name}: expected an array of numbers but got {type(data).__name__}"
        ) from None
    if a.ndim != len(shape) or any(
        s is not None and s != d for s, d in zip(shape, a.shape, strict=True)
    ):
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: expected shape {want} but got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite numbers but got NaN or inf")
    return a


def _read(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ValueError(
            f"FILE: expected a readable JSON or NPZ file but {str(path)!r} does not exist"
        )
    try:
        if path.suffix.lower() == ".npz":
            with path.open("rb") as binary, np.load(binary, allow_pickle=False) as npz:
                return {k: npz[k] for k in npz.files}
        with path.open(encoding="utf-8") as handle:
            data = json.load(handle)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as error:
        raise ValueError(
            f"FILE: expected JSON or NPZ but could not read {str(path)!r}: {error}"
        ) from None
    if not isinstance(data, dict):
        raise ValueError(
            f"FILE: expected a JSON object with P, or R, t, K, or F, e, K but got {type(data).__name__}"
        )
    return data


def _factor_camera(
    P: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``P = lambda K [R | t]``: K upper triangular with a positive diagonal and K33 = 1."""
    import scipy.linalg

    M = P[:, :3]
    if abs(np.linalg.det(M)) <= EPS * np.linalg.norm(M) ** 3:
        raise ValueError(
            "P: expected finite cameras (left 3x3 block invertible) but one is singular"
        )
    Kr, Q = scipy.linalg.rq(M)
    signs = np.sign(np.diag(Kr))
    Kr, Q = Kr * signs, signs[:, None] * Q
    scale = Kr[2, 2]
    t = np.linalg.solve(Kr, P[:, 3])
    if np.linalg.det(Q) < 0:
        Q, t = -Q, -t
    return Kr / scale, Q, t


def cameras_from_file(path: str | Path) -> dict[str, Any]:
    """Read and validate a cameras file (JSON object or NPZ archive).

    Accepted contents: ``P`` (n, 3, 4) metric cameras with one K; or ``R`` (n-1, 3, 3), ``t``
    (n-1, 3) and ``K`` (3, 3), the motions of cameras 2..n relative to camera 1
    (``selfcal.simulate``'s convention); or ``F`` (m, 3, 3), ``e`` (m, 3) and ``K`` (3, 3) for
    the pairs (1, k), k = 2..m+1 (``pairs = "first"``, the default) or every pair i < j
    (``"all"``). n >= 3. Returns a dict with ``kind`` and the arrays.
    """
    data = _read(Path(path))
    keys = set(data)
    if "P" in keys:
        P = _array(data["P"], "P", (None, 3, 4))
        if P.shape[0] < 3:
            raise ValueError(f"P: expected at least 3 cameras but got {P.shape[0]}")
        factors = [_factor_camera(p) for p in P]
        K = factors[0][0]
        spread = max(float(np.max(np.abs(f[0] - K))) for f in factors) / float(np.abs(K).max())
        if spread > CAMERA_FILE_PRECISION:  # no one K: a projective frame
            return {"kind": "projective", "P": P, "image_size": _size(data, "projective cameras P")}
        R1, t1 = factors[0][1], factors[0][2]
        R = np.stack([f[1] @ R1.T for f in factors[1:]])
        t = np.stack([f[2] - (f[1] @ R1.T) @ t1 for f in factors[1:]])
        return {"kind": "cameras", "K": K, "R": R, "t": t}
    if {"R", "t"} <= keys:
        if "K" not in keys:
            raise ValueError("K: expected the intrinsics (3, 3) with R and t but the file has no K")
        R = _array(data["R"], "R", (None, 3, 3))
        t = _array(data["t"], "t", (R.shape[0], 3))
        K = _array(data["K"], "K", (3, 3))
        if R.shape[0] < 2:
            raise ValueError(
                f"R: expected motions of at least 2 cameras besides camera 1 (n >= 3) but got n = {R.shape[0] + 1}"
            )
        return {"kind": "motion", "K": K, "R": R, "t": t}
    if {"F", "e"} <= keys:
        if "K" not in keys:
            raise ValueError("K: expected the intrinsics (3, 3) with F and e but the file has no K")
        F = _array(data["F"], "F", (None, 3, 3))
        e = _array(data["e"], "e", (F.shape[0], 3))
        K = _array(data["K"], "K", (3, 3))
        pairs = str(np.asarray(data.get("pairs", "first")))
        if pairs not in ("first", "all"):
            raise ValueError(f"pairs: expected 'first' or 'all' but got {pairs!r}")
        m = F.shape[0]
        n = (
            next((k for k in range(2, 64) if len(image_pairs(k, "all")) == m), None)
            if pairs == "all"
            else m + 1
        )
        if n is None or n < 3:
            raise ValueError(
                f"F: expected the pairs of at least 3 cameras ({pairs!r}) but got {m} matrices"
            )
        return {"kind": "fundamental", "K": K, "F": F, "e": e, "pairs": pairs}
    if "x" in keys:
        x = np.asarray(data["x"], dtype=float) if not isinstance(data["x"], list) else np.asarray(
            json.loads(json.dumps(data["x"]).replace("null", "NaN")), dtype=float
        )
        if x.ndim != 3 or x.shape[-1] != 2 or x.shape[0] < 3:
            raise ValueError(f"x: expected tracks of shape (n_images >= 3, n_points, 2) but got {x.shape}")
        if np.all(np.isnan(x)) or np.any(np.isinf(x)):
            raise ValueError("x: expected finite pixels with NaN where unseen but got none seen, or inf")
        size = _size(data, None) if "image_size" in keys else None
        return {"kind": "tracks", "x": x, "image_size": size}
    raise ValueError(f"FILE: expected keys P, or R, t, K, or F, e, K, or x but got {sorted(keys)}")


def _size(data: dict[str, Any], needed_by: str | None) -> tuple[float, float]:
    if "image_size" not in data:
        raise ValueError(
            f"image_size: expected (width, height) in pixels with {needed_by} (their equations are"
            " judged in Pollefeys' normalised coordinates) but the file has none"
        )
    size = _array(np.asarray(data["image_size"], dtype=float).reshape(-1), "image_size", (2,))
    if not np.all(size > 0):
        raise ValueError(f"image_size: expected positive sizes but got {size.tolist()}")
    return float(size[0]), float(size[1])


def _linear_entry(M: NDArray[np.float64], name: str, needed_null: int) -> dict[str, Any]:
    cols = M.shape[-1]
    padded, Vt, tol = _equilibrated_svd(M, name, 0)
    null_dim = int(null_space_dimension(padded, tol))
    equilibrated = M / np.where((s := np.abs(M).max(axis=-1, keepdims=True)) > 0, s, 1.0)
    gap = float(padded[cols - 1 - needed_null] / padded[0]) if padded[0] > 0 else 0.0
    return {
        "rank": cols - null_dim,
        "needed_rank": cols - needed_null,
        "null_dim": null_dim,
        # sigma_1 / sigma_(c-1); for the rank-3 route, which tolerates a 2-D null space,
        # sigma_1 / sigma_(c-2)
        "effective_condition": (
            float(condition_number(equilibrated, "effective"))
            if needed_null == 1
            else (float(padded[0] / padded[cols - 3]) if padded[cols - 3] > 0 else float("inf"))
        ),
        "dehomogenised_condition": float(condition_number(equilibrated, "dehomogenised")),
        "gap": gap,
        "_Vt": Vt,
    }


def _scale_free_entry(
    F: NDArray[np.float64], e: NDArray[np.float64], s: NDArray[np.float64], C: NDArray[np.float64]
) -> dict[str, Any]:
    x = vech(C)
    L, Rk = gen.kruppa_L(F), gen.kruppa_R(e)
    m = F.shape[0]
    # judged at K = I (normalised coordinates), where x, s and the entries are all of order 1
    A = (L - s[:, None, None] * Rk).reshape(-1, 6)
    Js = np.zeros((6 * m, m))
    for k in range(m):
        Js[6 * k : 6 * k + 6, k] = -(Rk[k] @ x)
    J = np.hstack([A, Js])
    norms = np.linalg.norm(J, axis=1, keepdims=True)
    J = J / np.where(norms > 0, norms, 1.0)
    sv_J = np.linalg.svd(J, compute_uv=False)
    sv_s = np.linalg.svd(
        Js / np.where((n := np.linalg.norm(Js, axis=1, keepdims=True)) > 0, n, 1.0),
        compute_uv=False,
    )
    tol_J = RANK_LOSS_FACTOR * max(J.shape) * EPS * sv_J[0]
    tol_s = RANK_LOSS_FACTOR * max(Js.shape) * EPS * sv_s[0]
    constraints = int(np.sum(sv_J > tol_J)) - int(np.sum(sv_s > tol_s))
    return {
        "rank": constraints,
        "needed_rank": 5,
        "null_dim": 6 - constraints,
        "effective_condition": None,
        "dehomogenised_condition": None,
        "gap": None,
    }


def _equations(
    cameras: dict[str, Any], K: NDArray[np.float64], pairs: str
) -> tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None
]:
    """F, e', s and (for motions) P of the cameras with intrinsics K; P in the frame a = 0,
    d = 1 (H = diag(K^-1, 1), so s' = 1)."""
    if cameras["kind"] == "fundamental":
        K0 = np.asarray(cameras["K"], dtype=float)
        # F = K0^-T E K0^-1 becomes K^-T E K^-1 = M^T F M with M = K0 K^-1; e' = K0 t -> K t
        M = K0 @ np.linalg.inv(K)
        F = M.T @ cameras["F"] @ M
        e = (K @ np.linalg.inv(K0) @ cameras["e"][..., None])[..., 0]
        x = vech(K @ K.T)
        lx, rx = gen.kruppa_L(F) @ x, gen.kruppa_R(e) @ x
        return F, e, np.sum(lx * rx, axis=-1) / np.sum(rx * rx, axis=-1), None
    sim = simulation_from_motion(
        K,
        cameras["R"][None],
        cameras["t"][None],
        a=np.zeros(3),
        d=1.0,
        pairs=pairs,  # type: ignore[arg-type]
    )
    return sim.F[0], sim.e[0], sim.s[0], sim.P[0]


def _method_entries(
    F: NDArray[np.float64],
    e: NDArray[np.float64],
    s: NDArray[np.float64],
    P: NDArray[np.float64] | None,
    C: NDArray[np.float64],
) -> dict[str, dict[str, Any]]:
    methods: dict[str, dict[str, Any]] = {}
    methods["kruppa"] = _linear_entry(gen.kruppa_block(F, e, s).reshape(-1, 6), "A", 1)
    methods["kruppa_scale_free"] = _scale_free_entry(F, e, s, C)
    if P is not None:
        B = gen.quadric_block(P, np.ones(P.shape[0])).reshape(-1, 10)
        methods["quadric"] = _linear_entry(B, "B", 1)
        rank3 = _linear_entry(B, "B", 2)
        rank3["needed_rank"] = 8
        if rank3["null_dim"] == 2:
            Vt = rank3["_Vt"]
            try:
                rank3["solutions"] = int(rank3_candidates(unvech(Vt[-1]), unvech(Vt[-2])).shape[0])
            except ValueError:
                rank3["solutions"] = None  # every member singular: a one-parameter family
        methods["quadric_rank3"] = rank3
    for entry in methods.values():
        entry.pop("_Vt", None)
    return methods


def diagnosis_from_cameras(cameras: dict[str, Any], pairs: str = "all") -> dict[str, Any]:
    """The diagnosis of validated cameras (:func:`cameras_from_file`).

    The verdict is read from the equations in normalised image coordinates (K = I, Hartley's
    normalisation, which every practical implementation applies): there the rows are of one
    size and a small singular value means geometry, not pixel units. The condition numbers are
    those of the paper's matrices at the cameras' own K (row-equilibrated).

    Returns ``{"input", "n_images", "pairs", "nearest_motion", "methods"}`` with, per method of
    :data:`DIAGNOSED_METHODS`: ``rank``, ``needed_rank``, ``null_dim`` and ``gap`` (the
    separating singular value over the largest, K = I), ``effective_condition`` and
    ``dehomogenised_condition`` (None for the nonlinear scale-free Kruppa constraints),
    ``nearest_motion`` and ``departure``, ``verdict`` (``ok``, ``near-critical`` or
    ``critical``) and ``advice``.
    """
    if cameras["kind"] in ("projective", "tracks"):
        from selfcal._diagnose_projective import projective_diagnosis

        return projective_diagnosis(cameras)
    K = np.asarray(cameras["K"], dtype=float)
    if cameras["kind"] == "fundamental":
        pairs = cameras["pairs"]
        m = cameras["F"].shape[0]
        n_images = (
            m + 1
            if pairs == "first"
            else next(k for k in range(3, 64) if len(image_pairs(k, "all")) == m)
        )
        nearest = None
    else:
        n_images = cameras["R"].shape[0] + 1
        nearest = nearest_motion(cameras["R"], cameras["t"])
    eye = np.eye(3)
    methods = _method_entries(*_equations(cameras, eye, pairs), eye)
    at_K = _method_entries(*_equations(cameras, K, pairs), K @ K.T)
    for name, entry in methods.items():
        entry["verdict"] = _verdict(name, entry)
        for kind in ("effective_condition", "dehomogenised_condition"):
            value = at_K[name][kind]
            # a critical method's condition number measures rounding (its null space is >= 2-D)
            finite = value is not None and np.isfinite(value) and entry["verdict"] != "critical"
            entry[kind] = float(value) if finite else None
        entry["nearest_motion"] = None if nearest is None else nearest["motion"]
        entry["departure"] = None if nearest is None else nearest["departure"]
    for name, entry in methods.items():
        entry["advice"] = _advice(name, entry, methods, nearest)
    return {
        "input": cameras["kind"],
        "n_images": int(n_images),
        "pairs": pairs,
        "nearest_motion": nearest,
        "methods": methods,
    }


def _verdict(name: str, entry: dict[str, Any]) -> str:
    if name == "quadric_rank3":
        if entry["null_dim"] >= 3 or (entry["null_dim"] == 2 and entry.get("solutions") != 1):
            return "critical"
    elif entry["null_dim"] >= 2:
        return "critical"
    gap = entry.get("gap")
    if gap is not None and gap < NEAR_CRITICAL_GAP:
        return "near-critical"
    return "ok"


def _advice(
    name: str, entry: dict[str, Any], methods: dict[str, Any], nearest: dict[str, Any] | None
) -> str:
    label = _LABEL[name]
    capture = (
        f"this capture ({nearest['motion'].replace('_', ' ')}, departure {nearest['departure']:.2g})"
        if nearest
        else "this capture"
    )
    usable = [
        m for m in DIAGNOSED_METHODS if m in methods and methods[m]["verdict"] == "ok" and m != name
    ]
    if usable:
        use = f"use the {_LABEL[usable[-1]]}"
    elif nearest and nearest["motion"] == "pure_translation":
        use = "no method can self-calibrate without rotation: add images after rotating the camera"
    else:
        use = "no method can self-calibrate here: add images with rotations about other axes"
    if entry["verdict"] == "critical":
        return f"{label} is degenerate for {capture} (null space of dimension {entry['null_dim']}); {use}"
    if entry["verdict"] == "near-critical":
        return (
            f"{label} is near-critical for {capture} (gap {entry['gap']:.2g} < {NEAR_CRITICAL_GAP:g}):"
            f" noise of an ordinary capture can make it degenerate; {use}"
        )
    return f"{label} is well-posed here"


def diagnosis_from_file(path: str | Path, pairs: str = "all") -> dict[str, Any]:
    """:func:`diagnosis_from_cameras` of :func:`cameras_from_file`."""
    if pairs not in ("first", "all"):
        raise ValueError(f"pairs: expected 'first' or 'all' but got {pairs!r}")
    return diagnosis_from_cameras(cameras_from_file(path), pairs)


def summary_from_diagnosis(diagnosis: dict[str, Any]) -> str:
    """A short human summary (a few lines) of a diagnosis."""
    nearest = diagnosis["nearest_motion"]
    lines = [
        f"{diagnosis['n_images']} cameras ({diagnosis['input']}, pairs {diagnosis['pairs']});"
        + (
            f" nearest critical family: {nearest['motion']} at departure {nearest['departure']:.3g}"
            if nearest
            else " motion family unknown (F and e fix each rotation only up to the twisted pair)"
            if diagnosis["input"] == "fundamental"
            else " motion family unknown (no route gave a K to upgrade the cameras by)"
        )
    ]
    if diagnosis["input"] in ("projective", "tracks"):
        for name, entry in diagnosis["methods"].items():
            motion = (
                f"nearest family {entry['nearest_motion']} (departure {entry['departure']:.3g})"
                if entry["nearest_motion"] is not None
                else entry["why_no_motion"]
            )
            lines.append(
                f"  {name}: {entry['verdict']} (family of dimension {entry['family_dim']}, gap"
                f" {entry['gap']:.3g}; {motion}): {entry['advice']}"
            )
        return "\n".join(lines) + "\n"
    for name, entry in diagnosis["methods"].items():
        cond = entry["effective_condition"]
        cond_text = f", effective condition {cond:.3g}" if cond is not None else ""
        lines.append(
            f"  {name}: {entry['verdict']} (rank {entry['rank']}, needs {entry['needed_rank']};"
            f" null space {entry['null_dim']}{cond_text}): {entry['advice']}"
        )
    if "quadric" not in diagnosis["methods"]:
        lines.append("  quadric methods: not diagnosed (they need the cameras P or R, t)")
    return "\n".join(lines) + "\n"
