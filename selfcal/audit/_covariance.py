"""The predicted calibration error: the data of finding B7 and of the re-judgement of C14.

Two measurements of the first-order standard deviation of fx, ``sigma * ||d fx / d x||`` at the
noise-free images (:func:`selfcal.calibrate_images`; Hartley and Zisserman, sec. 5.2), against
the RMS error of fx over noise draws of the same geometry (the end-to-end study's rigs,
:mod:`selfcal.beyond`):

* validation: one fixed geometry per rig (the rig's first), every noise level of
  :data:`SIGMAS`, :data:`VALIDATION_DRAWS` draws per (rig, method, sigma) cell;
* the maximum-likelihood covariance (the metric bundle adjustment, :mod:`selfcal.images._bundle`):
  :data:`ML_DRAWS` draws of the rig's first geometry, each adjusted from either linear step's K;
* ranking: :data:`RANKING_GEOMETRIES` geometries per rig at :data:`RANKING_SIGMA`, each with
  :data:`RANKING_DRAWS` draws, for Spearman's rho of predicted against observed error, the
  per-geometry agreement of the two methods' orderings (B7), the share of geometries in which
  Kruppa's predicted error is lower (C14 re-judged) and the ratio against the motion's spread
  (where first order breaks down), and the maximum-likelihood std of each geometry (the bound
  the linear steps are measured against).

The work is cut into parts (:func:`covariance_parts`) that read nothing of each other, run
anywhere (:func:`covariance_part`) and are put together in a fixed order
(:func:`covariance_merge`), so a pool of processes gives the same bytes as one process. Every
noise draw is keyed by (seed, experiment, rig, camera, trial) with trial = geometry x draws +
draw (:func:`selfcal._random.trial_draws`). Findings and rendering:
:mod:`selfcal.audit._covariance_report`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._random import trial_draws
from selfcal.beyond._scene import OTHER_RIG, PAPER_RIG, RigConfig, Scene, scene_from_config
from selfcal.images._calibrate import calibrate_images

__all__ = [
    "COVARIANCE_SIZES",
    "RATIO_BAND",
    "RANKING_SIGMA",
    "SIGMAS",
    "covariance_data",
    "covariance_merge",
    "covariance_part",
    "covariance_parts",
    "rms_comparison",
    "zero_noise_class",
]

#: Pixel noise levels of the validation (px).
SIGMAS = (0.1, 0.25, 0.5, 1.0)

#: First order fits a cell when the ratio predicted / observed RMS error of fx lies in this band
#: (first order within 25 %, symmetric in the log), judged by an equivalence test on the
#: ratio's bootstrap interval over the draws (selfcal.audit._covariance_report), so a cell is
#: neither passed nor failed for its sampling noise alone.
RATIO_BAND = (0.8, 1.25)

#: Noise draws per validation cell: for Gaussian errors the ratio's 95 % interval is then about
#: +-4.4 %, narrow next to the band's 25 %.
VALIDATION_DRAWS = 1000

#: The noise level of the ranking, B7 and the C14 re-judgement (px).
RANKING_SIGMA = 0.5

#: Geometries per rig of the ranking: Spearman's rho of 20 pairs has a bootstrap interval of
#: about +-0.2 near rho = 0.8, narrow enough to tell 0.8 from B1's 0.47.
RANKING_GEOMETRIES = 20

#: Noise draws per ranking geometry: the observed RMS to about +-14 % (95 %).
RANKING_DRAWS = 100

#: Geometries per ranking part: a part is a few seconds of work, so the two cores stay busy.
RANKING_CHUNK = 5

#: Noise draws per (rig, start) of the bundle adjustment's check: each draw is one bundle
#: adjustment (~50 ms), so fewer than the linear validation's; the ratio's 95 % interval is
#: then about +-10 %, still inside the band's 25 %.
ML_DRAWS = 200

#: Two bundle adjustments of one draw reach the same minimum when their fx agree to this
#: relative distance: converged adjustments stop at a step of ~256 eps kappa (selfcal.images._bundle),
#: far below it, while different minima differ by percents.
SAME_MINIMUM_TOL = 1e-6

#: Work per run. The default is the size described above (measured on the 2-core machine at
#: the default seed: about 110 s of CPU, 40 s of it the bundle adjustments, spread over the
#: pool); quick is a smoke test.
COVARIANCE_SIZES: dict[str, dict[str, Any]] = {
    "default": {
        "rigs": ("paper", "other"), "sigmas": SIGMAS, "validation_draws": VALIDATION_DRAWS,
        "geometries": RANKING_GEOMETRIES, "ranking_draws": RANKING_DRAWS,
        "ranking_sigma": RANKING_SIGMA, "chunk": RANKING_CHUNK, "ml_draws": ML_DRAWS,
    },
    "quick": {
        "rigs": ("other",), "sigmas": (0.25, 1.0), "validation_draws": 40,
        "geometries": 4, "ranking_draws": 12, "ranking_sigma": 0.25, "chunk": 2, "ml_draws": 6,
    },
}

METHODS = ("kruppa", "quadric")
COORDINATES = {"normalised": True, "pixels": False}
RIGS: dict[str, RigConfig] = {"paper": PAPER_RIG, "other": OTHER_RIG}

Part = tuple[str, str, float]


def _size(quick: bool) -> dict[str, Any]:
    return COVARIANCE_SIZES["quick" if quick else "default"]


def covariance_parts(quick: bool) -> list[Part]:
    """The independent parts of a run, in the order :func:`covariance_merge` expects:
    ``("validation", rig, sigma)``, ``("ranking", rig, first geometry)`` and ``("ml", rig,
    index of the method whose linear K starts the bundle adjustments)``."""
    size = _size(quick)
    parts: list[Part] = []
    for rig in size["rigs"]:
        parts += [("validation", rig, float(s)) for s in size["sigmas"]]
        parts += [("ranking", rig, float(g)) for g in range(0, size["geometries"], size["chunk"])]
        parts += [("ml", rig, float(k)) for k in range(len(METHODS))]
    return parts


def _noise(scene: Scene, seed: int, experiment: str, geometries: range, draws: int) -> NDArray[np.float64]:
    """Standard normal pixel noise (len(geometries), draws, n, N, 2); trial = g * draws + r."""
    _, n, N, _ = scene.x.shape
    start, stop = geometries.start * draws, geometries.stop * draws
    z = np.stack(
        [
            trial_draws(seed, experiment, f"pixel-noise/{scene.config.name}", cam, (N, 2), start, stop)
            for cam in range(1, n + 1)
        ],
        axis=1,
    )
    return z.reshape(len(geometries), draws, n, N, 2)


#: 1 / Phi^-1(3/4): the median absolute deviation of a Gaussian times this is its standard
#: deviation.
MAD_TO_SIGMA = 1.482602218505602

#: The linear step is exact at zero noise when its fx is within this relative distance of the
#: truth: the routes give rounding times conditioning (tests/test_images.py bounds it by 1e-9
#: on drawn captures in normalised coordinates; the pixel routes carry the image size's square).
ZERO_NOISE_TOL = 1e-6


def zero_noise_class(fx0: float, fx_true: float) -> str | None:
    """``"exact"`` or ``"wrong"`` (a K farther than :data:`ZERO_NOISE_TOL` from the truth) for
    the linear step's fx at zero noise; None where the route gave no K."""
    if not np.isfinite(fx0):
        return None
    return "exact" if abs(fx0 - fx_true) / abs(fx_true) <= ZERO_NOISE_TOL else "wrong"


def _predicted(x: NDArray[np.float64], config: RigConfig) -> dict[str, NDArray[np.float64]]:
    """Per (method, coordinates), for every geometry: the predicted std of fx per unit sigma
    (NaN where the route gives no K or the chain has no derivative: a critical capture, no
    definite conic) and, under ``"{method}_{coords}_fx"``, the linear step's fx at zero noise."""
    out = {}
    for method in METHODS:
        for coords, normalized in COORDINATES.items():
            res = calibrate_images(
                x, method, sigma=1.0, image_size=(config.width, config.height), normalized=normalized
            )
            assert res.std is not None
            out[f"{method}_{coords}"] = np.where(res.valid, res.std[..., 0], np.nan)
            out[f"{method}_{coords}_fx"] = np.where(res.valid, res.params[..., 0], np.nan)
    return out


def _errors(
    x: NDArray[np.float64], z: NDArray[np.float64], sigma: float, config: RigConfig, method: str
) -> NDArray[np.float64]:
    """Error of fx (G, R) over the draws, NaN where the conic is not definite."""
    res = calibrate_images(
        x[:, None] + sigma * z, method, image_size=(config.width, config.height), normalized=True
    )
    return np.where(res.valid, res.params[..., 0] - float(config.K[0][0]), np.nan)


def _opt(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def rms_comparison(predicted: float | None, err: NDArray[np.float64]) -> dict[str, Any]:
    """A predicted std of fx against the Monte Carlo errors ``err`` (NaN: a draw without an
    estimate): the draws and the failed ones, every draw's error (None for a failure: the
    intervals and decisions, which count a failure as the largest error, are taken from them in
    :mod:`selfcal.audit._covariance_report`), and the RMS, ratio and median error of the draws
    with an estimate. None where undefined."""
    failed = ~np.isfinite(err)
    e = err[~failed]
    valid = int(e.size)
    rms = float(np.sqrt(np.mean(e**2))) if valid else None
    o = rms if rms else None
    ratio = predicted / o if predicted is not None and o is not None else None
    median = float(np.median(e)) if valid else None
    return {"observed_rms_fx": o, "ratio": ratio, "median_error": median, "valid_draws": valid,
            "draws": int(err.size), "failed_draws": int(failed.sum()),
            "errors_fx": [None if bad else float(v) for v, bad in zip(err, failed, strict=True)]}


def _cell(pred: float, err: NDArray[np.float64], fx0: float, fx_true: float) -> dict[str, Any]:
    """One prediction against its Monte Carlo errors: the RMS (bias included,
    :func:`rms_comparison`) and the robust spread :data:`MAD_TO_SIGMA` x MAD around the median
    of the draws with an estimate (the first-order spread), and the linear step's error at zero
    noise. None where undefined."""
    p = _opt(pred)
    out = rms_comparison(p, err)
    e = err[np.isfinite(err)]
    median = out["median_error"]
    mad = float(MAD_TO_SIGMA * np.median(np.abs(e - median))) if median is not None else None
    robust = p / mad if p is not None and mad else None
    return {**out, "predicted_rms_fx": p, "robust_spread": mad, "robust_ratio": robust,
            "zero_noise_error": _opt(fx0 - fx_true), "zero_noise": zero_noise_class(fx0, fx_true)}


def _validation_part(seed: int, size: dict[str, Any], rig: str, sigma: float) -> dict[str, Any]:
    config = RIGS[rig]
    scene = scene_from_config(config, 1, seed)
    R = size["validation_draws"]
    z = _noise(scene, seed, "covariance/validation", range(0, 1), R)
    fx_true = float(config.K[0][0])
    cells = []
    for method in METHODS:
        res = calibrate_images(scene.x, method, sigma=1.0, image_size=(config.width, config.height))
        assert res.std is not None
        pred = sigma * res.std[0, 0] if res.valid[0] else np.nan
        fx0 = res.params[0, 0] if res.valid[0] else np.nan
        err = _errors(scene.x, z, sigma, config, method)
        cells.append({"rig": rig, "geometry": 0, "method": method, "sigma": float(sigma),
                      "aim_spread": float(scene.extra["aim_spread"][0]),
                      **_cell(pred, err[0], fx0, fx_true), "draws": R})
    return {"cells": cells}


def _ranking_part(seed: int, size: dict[str, Any], rig: str, first: int) -> dict[str, Any]:
    config = RIGS[rig]
    scene_all = scene_from_config(config, size["geometries"], seed)
    picked = range(first, min(first + size["chunk"], size["geometries"]))
    x = scene_all.x[picked.start:picked.stop]
    sigma, R = size["ranking_sigma"], size["ranking_draws"]
    fx_true = float(config.K[0][0])
    predicted = _predicted(x, config)
    z = _noise(scene_all, seed, "covariance/ranking", picked, R)
    errors = {m: _errors(x, z, sigma, config, m) for m in METHODS}
    ml = _ml_std(x, config)
    rows = []
    for k, g in enumerate(picked):
        row: dict[str, Any] = {"rig": rig, "geometry": g,
                               "aim_spread": float(scene_all.extra["aim_spread"][g]), "draws": R}
        for method in METHODS:
            for coords in COORDINATES:
                v = predicted[f"{method}_{coords}"][k]
                row[f"predicted_{method}_{coords}"] = float(sigma * v) if np.isfinite(v) else None
        row["ml_std_fx"] = _opt(sigma * ml[k])
        for m in METHODS:
            cell = _cell(sigma * predicted[f"{m}_normalised"][k], errors[m][k],
                         predicted[f"{m}_normalised_fx"][k], fx_true)
            row[f"observed_{m}"] = cell.pop("observed_rms_fx")
            cell.pop("predicted_rms_fx")
            row.update({f"{key}_{m}": value for key, value in cell.items()})
        rows.append(row)
    return {"geometries": rows}


def _ml_std(x: NDArray[np.float64], config: RigConfig, method: str = "quadric") -> NDArray[np.float64]:
    """The maximum-likelihood (bundle-adjusted) std of fx per unit sigma at noise-free images
    (G,), started from ``method``'s linear K; NaN where the adjustment fails."""
    res = calibrate_images(x, method, sigma=1.0, bundle=True, image_size=(config.width, config.height))
    assert res.std is not None
    return np.where(res.valid, res.std[..., 0], np.nan)


def _ml_part(seed: int, size: dict[str, Any], rig: str, index: int) -> dict[str, Any]:
    """Bundle adjustments of :data:`ML_DRAWS` noisy draws of the rig's first geometry at the
    ranking noise level, started from the linear K of ``METHODS[index]``: the fitted fx of
    every draw (None where it failed) and the predicted ML std at the noise-free images."""
    config = RIGS[rig]
    method = METHODS[index]
    scene = scene_from_config(config, 1, seed)
    R, sigma = size["ml_draws"], size["ranking_sigma"]
    z = _noise(scene, seed, "covariance/ml", range(0, 1), R)
    fit = calibrate_images(scene.x[:, None] + sigma * z, method, bundle=True,
                           image_size=(config.width, config.height))
    fx = [float(v) if ok else None for v, ok in zip(fit.params[0, :, 0], fit.valid[0], strict=True)]
    predicted = _ml_std(scene.x, config, method)[0]
    return {"ml": [{"rig": rig, "start": method, "sigma": float(sigma), "draws": R,
                    "aim_spread": float(scene.extra["aim_spread"][0]),
                    "predicted_ml_std_fx": _opt(sigma * predicted),
                    "fx_true": float(config.K[0][0]), "fx": fx}]}


def covariance_part(seed: int, quick: bool, part: Part) -> dict[str, Any]:
    """Compute one part of :func:`covariance_parts` (JSON-safe)."""
    kind, rig, value = part
    size = _size(quick)
    if kind == "validation":
        return _validation_part(seed, size, rig, value)
    if kind == "ranking":
        return _ranking_part(seed, size, rig, int(value))
    if kind == "ml":
        return _ml_part(seed, size, rig, int(value))
    raise ValueError(f"part: expected 'validation', 'ranking' or 'ml' but got {kind!r}")


def covariance_merge(seed: int, quick: bool, results: list[dict[str, Any]]) -> dict[str, Any]:
    """Put the parts' results (in the order of :func:`covariance_parts`) together."""
    size = _size(quick)
    cells = [c for r in results for c in r.get("cells", [])]
    geometries = [g for r in results for g in r.get("geometries", [])]
    ml = [m for r in results for m in r.get("ml", [])]
    return {
        "ml": ml,
        "size": {k: (list(v) if isinstance(v, tuple) else v) for k, v in size.items()},
        "seed": int(seed), "cells": cells, "geometries": geometries,
        "ranking_sigma": float(size["ranking_sigma"]),
    }


def covariance_data(seed: int, quick: bool) -> dict[str, Any]:
    """Every part, one after another, merged: JSON-safe data (lists), no rendering."""
    return covariance_merge(
        seed, quick, [covariance_part(seed, quick, p) for p in covariance_parts(quick)]
    )
