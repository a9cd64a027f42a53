"""Calibrations of a user's tracks as plain data: ``selfcal calibrate FILE`` and every route on a
shipped capture.

A tracks file is an NPZ archive or a JSON object holding ``x`` (n_images, n_points, 2) in
pixels, NaN (JSON: ``NaN`` or ``null``) where a point is not seen, and optionally
``image_size`` (width, height); a name of :func:`selfcal.datasets.names` reads a shipped
capture. :func:`calibration_report` runs the robust routes of :func:`selfcal.calibrate_images`
(RANSAC per pair, the reconstruction of partial tracks, :mod:`selfcal.images._tracks`) with
the priors asked for and says, per method, K, its parameters and standard deviations, the
residual and the diagnosis (the status and its one-line reason, the gap, the inconsistency,
the nearest motion family when known). :func:`dataset_calibrations` runs every route with and
without the priors and the bundle adjustment on a shipped capture and measures each K against
the ground truth.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal.images._calibrate import calibrate_images
from selfcal.images._calibration import IMAGE_METHODS
from selfcal.images._priors import Priors, checked_priors
from selfcal.images._reconstruct import normalizing_intrinsics
from selfcal.images._route import CalibrationRefused, nearest_family
from selfcal.images._tracks import inlier_threshold, pair_geometry, track_reconstruction

__all__ = [
    "WITHIN_STD",
    "calibration_entry",
    "calibration_report",
    "linear_std_applies",
    "dataset_calibrations",
    "summary_from_report",
    "tracks_from_file",
]


def _array_x(data: Any) -> NDArray[np.float64]:
    raw = data
    if isinstance(raw, list):  # JSON null for an unseen coordinate
        raw = json.loads(json.dumps(raw).replace("null", "NaN"))
    try:
        x = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"x: expected an array of pixels (n_images, n_points, 2) but got {type(data).__name__}"
        ) from None
    if x.ndim != 3 or x.shape[-1] != 2:
        raise ValueError(f"x: expected shape (n_images, n_points, 2) but got {x.shape}")
    if np.all(np.isnan(x)):
        raise ValueError("x: expected some seen points but every coordinate is NaN")
    return x


def _image_size(data: Any) -> tuple[float, float] | None:
    if data is None:
        return None
    try:
        size = np.asarray(data, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"image_size: expected (width, height) in pixels but got {data!r}") from None
    if size.shape != (2,) or not np.all(np.isfinite(size)) or not np.all(size > 0):
        raise ValueError(f"image_size: expected two positive numbers (width, height) but got {size.tolist()}")
    return float(size[0]), float(size[1])


def tracks_from_file(source: str | Path) -> dict[str, Any]:
    """``{"x", "image_size", "source", "K"}`` of a tracks file or a shipped capture's name
    (``K`` its ground truth, None for a file). Raises a ValueError saying what was expected."""
    from selfcal import datasets

    text = str(source)
    path = Path(text)
    if not path.is_file() and text in datasets.names():
        ds = datasets.load(text)
        K = ds.K if ds.K is not None else None
        return {"x": np.array(ds.x), "image_size": tuple(float(v) for v in ds.image_size), "source": text, "K": K}
    if not path.is_file():
        raise ValueError(
            f"FILE: expected a readable .npz or .json file or one of {', '.join(datasets.names())} but"
            f" {text!r} is none"
        )
    try:
        if path.suffix.lower() == ".npz":
            with path.open("rb") as binary, np.load(binary, allow_pickle=False) as npz:
                data: Any = {k: npz[k] for k in npz.files}
        else:
            with path.open(encoding="utf-8") as handle:
                data = json.load(handle)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as error:
        raise ValueError(f"FILE: expected JSON or NPZ but could not read {text!r}: {error}") from None
    if not isinstance(data, dict):
        raise ValueError(f"FILE: expected an object with x (and image_size) but got {type(data).__name__}")
    if "x" not in data:
        raise ValueError(f"FILE: expected the key x (the tracks) but got {sorted(data)}")
    return {"x": _array_x(data["x"]), "image_size": _image_size(data.get("image_size")), "source": text, "K": None}


def _number(value: Any) -> float | None:
    """One finite float of a scalar or a 0-d array (an unbatched result's), else None."""
    a = np.asarray(value, dtype=np.float64).reshape(-1)
    if a.size != 1:
        raise ValueError(f"expected one number but got {a.size}")
    number = float(a[0])
    return number if np.isfinite(number) else None


def _matrix(value: Any) -> list[Any] | None:
    if value is None:
        return None
    a = np.asarray(value, dtype=np.float64)
    return None if not np.all(np.isfinite(a)) else a.tolist()


def linear_std_applies(x: NDArray[np.float64], priors: Priors | None, views: Any) -> bool:
    """Whether the linear step's first-order covariance describes a calibration of the tracks
    x (n, N, 2): every point seen in every view, no view with an outlier (``views``: the
    track report's, each with its ``"outliers"``) and no priors (whose step is nonlinear)."""
    return priors is None and not np.any(np.isnan(x)) and all(int(v["outliers"]) == 0 for v in views)


def calibration_entry(
    x: NDArray[np.float64], method: str, priors: Priors | None, sigma: float | None, bundle: bool,
    image_size: tuple[float, float] | None,
) -> dict[str, Any]:
    """One method's plain-data result, an entry of :func:`calibration_report`'s ``methods``
    (``sigma`` gives the maximum-likelihood std with ``bundle``, else the linear step's
    first-order std where it applies, :func:`linear_std_applies`; ``image_size`` None: the
    points' extent)."""
    size = image_size
    if size is None:
        size = (float(np.ceil(np.nanmax(x[..., 0]))), float(np.ceil(np.nanmax(x[..., 1]))))
    noise = sigma if bundle else None
    try:
        res = calibrate_images(
            x, method, noise, image_size=size, priors=priors, robust=True, bundle=bundle
        )
    except CalibrationRefused as refused:
        return {
            "K": None, "params": None, "std": None, "residual": _number(refused.residual),
            "diagnosis": {
                "status": refused.status, "reason": str(refused), "gap": _number(refused.gap),
                "inconsistency": _number(refused.inconsistency), "nearest_motion": refused.nearest,
                "start": refused.start, "tracks": refused.tracks_summary,
            },
        }
    except ValueError as error:
        return {
            "K": None, "params": None, "std": None, "residual": None,
            "diagnosis": {"status": "refused", "reason": str(error), "gap": None, "inconsistency": None,
                          "nearest_motion": None, "start": None, "tracks": None},
        }
    why_no_std = (
        "std: the linear step's covariance is for complete tracks without outliers or priors;"
        " --bundle gives the maximum-likelihood one"
    )
    if sigma is not None and not bundle and res.tracks is not None and linear_std_applies(x, priors, res.tracks.views):
        try:
            res = calibrate_images(x, method, sigma, image_size=size, robust=True)
        except ValueError as error:  # no first-order covariance here: say why
            why_no_std = f"std: {error}"
    threshold = inlier_threshold(size)
    geometry = pair_geometry(x, threshold)
    try:
        use = track_reconstruction(x, geometry, normalizing_intrinsics(*size), threshold).use
        nearest = nearest_family(x, res.K, (geometry, use))
    except ValueError:
        nearest = None
    std = None if res.std is None else np.asarray(res.std).tolist()
    note = res.reason or ""
    if sigma is not None and res.std is None:
        note = (note + "; " if note else "") + why_no_std
    return {
        "K": _matrix(res.K), "params": _matrix(res.params), "std": std,
        "residual": _number(res.residual),
        "diagnosis": {
            "status": str(res.status), "reason": note, "gap": _number(res.gap),
            "inconsistency": _number(res.inconsistency), "nearest_motion": nearest,
            "start": str(res.start), "tracks": None if res.tracks is None else _tracks_summary(res.tracks),
        },
    }


def _tracks_summary(report: Any) -> dict[str, Any]:
    return {
        "threshold": report.threshold,
        "pairs": [dict(p, views=list(p["views"])) for p in report.pairs],
        "views": [dict(v) for v in report.views],
    }


def calibration_report(
    x: Any, methods: tuple[str, ...] = IMAGE_METHODS, *, priors: Priors | None = None,
    sigma: float | None = None, bundle: bool = False, image_size: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """``{"methods": {name: {"K", "params", "std", "residual", "diagnosis"}}}`` of the tracks
    x (n, N, 2) (NaN where unseen), every value plain (lists, floats, str, None).

    ``diagnosis``: ``status`` (:data:`selfcal.images._linear.STATUSES`, or ``"refused"`` when
    the tracks give no route at all), ``reason`` (one line; "" for "ok"), ``gap``,
    ``inconsistency``, ``nearest_motion`` (``{"motion", "departure", ...}`` of the motion
    reconstructed with the K found, or None when there is none), ``start`` and ``tracks``
    (per pair and per view: common points, inliers, outliers). ``std`` needs ``sigma`` and
    ``bundle`` (the maximum-likelihood covariance of partial tracks).
    """
    priors = checked_priors(priors)
    arr = np.asarray(x, dtype=np.float64)
    return {"methods": {m: calibration_entry(arr, m, priors, sigma, bundle, image_size) for m in methods}}


def summary_from_report(report: dict[str, Any]) -> str:
    """A few lines of text per method of :func:`calibration_report`."""
    lines = []
    for name, entry in report["methods"].items():
        d = entry["diagnosis"]
        if entry["params"] is not None:
            fx, fy, skew, u, v = entry["params"]
            lines.append(
                f"{name}: {d['status']} fx {fx:.6g} fy {fy:.6g} skew {skew:.3g} u0 {u:.6g} v0 {v:.6g} px"
                f" (start {d['start']})"
            )
            if entry["std"] is not None:
                lines.append("  std " + " ".join(f"{s:.3g}" for s in entry["std"]) + " px")
        else:
            lines.append(f"{name}: {d['status']}")
        if d["reason"]:
            lines.append(f"  {d['reason']}")
        if d["nearest_motion"] is not None:
            nm = d["nearest_motion"]
            lines.append(f"  nearest motion family {nm['motion']} (departure {nm['departure']:.3g} rad)")
    return "\n".join(lines) + "\n"


#: An error lies within the predicted std when it is at most this many of them, per parameter
#: (a Gaussian's 99.7 %); a parameter the priors hold has std 0 and error 0.
WITHIN_STD = 3.0


def _prior_sets(K: NDArray[np.float64] | None) -> list[tuple[str, Priors | None]]:
    """The priors tried besides none: practitioners' zero skew and square pixels, then with the
    principal point of the ground truth too."""
    sets: list[tuple[str, Priors | None]] = [("none", None), ("zero-skew, square-pixels", Priors(True, True))]
    if K is not None:
        sets.append(("zero-skew, square-pixels, principal point", Priors(True, True, (float(K[0, 2]), float(K[1, 2])))))
    return sets


def dataset_calibrations(
    name: str, views: Any = None, *, methods: tuple[str, ...] = IMAGE_METHODS, sigma: float | None = 1.0,
) -> list[dict[str, Any]]:
    """Every route on a shipped capture (:func:`selfcal.datasets.load`), with and without the
    priors and the bundle adjustment, as plain data.

    Parameters
    ----------
    name : str
        A name of :func:`selfcal.datasets.names`.
    views : sequence of int, optional
        The views to use (0-based; default all).
    methods : tuple of str
    sigma : float or None
        Pixel noise (px) for the bundle adjustment's maximum-likelihood std.

    Returns
    -------
    list of dict
        One per (method, priors, bundle): ``method``, ``priors`` (their names), ``bundle``,
        the :func:`calibration_report` entry's fields, and against the ground truth K
        (the published K; for the model house the mean of its cameras' K factors)
        ``error_px`` (``params - truth``, 5 numbers), ``error_percent`` (of the true fx) and
        ``within_std`` (|error| <= 3 std per parameter, None without std).
    """
    from selfcal import datasets

    ds = datasets.load(name)
    x = np.array(ds.x)
    if views is not None:
        x = x[np.asarray(list(views), dtype=int)]
    size = (float(ds.image_size[0]), float(ds.image_size[1]))
    K = ds.K if ds.K is not None else (None if ds.K_views is None else np.mean(ds.K_views, axis=0))
    truth = None if K is None else np.array([K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]])
    out = []
    for prior_name, priors in _prior_sets(K):
        for method in methods:
            for bundle in (False, True):
                entry = calibration_entry(x, method, priors, sigma, bundle, size)
                row: dict[str, Any] = {"capture": name, "method": method, "priors": prior_name, "bundle": bundle, **entry}
                if truth is not None and entry["params"] is not None:
                    error = np.asarray(entry["params"]) - truth
                    row["error_px"] = error.tolist()
                    row["error_percent"] = (100 * error / truth[0]).tolist()
                    std = entry["std"]
                    row["within_std"] = None if std is None else bool(np.all(np.abs(error) <= WITHIN_STD * np.asarray(std)))
                else:
                    row["error_px"] = row["error_percent"] = row["within_std"] = None
                out.append(row)
    return out

