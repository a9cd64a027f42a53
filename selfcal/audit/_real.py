"""The real captures' data (the report's "Real captures" section, findings R1..R4): every
image route of :func:`selfcal.calibrate_images` on the shipped captures with ground truth.

The paper (sec. 5) and the audit's other sections judge the two formulations on simulated
general motions; practitioners calibrate real captures, which sit close to critical families
(Sturm, CVPR 1997; Kahl, Triggs and Astroem, JMIV 2000). Here every route (Kruppa, the paper's
dual quadric, the rank-3 dual quadric), without priors and with practitioners' priors (zero
skew, square pixels, the principal point at the image centre; Pollefeys et al., IJCV 2004,
sec. 5.3), linear and bundle-adjusted (Hartley and Zisserman sec. 18.1), runs on the captures of
:mod:`selfcal.datasets`, and each K is measured against the published one: the fountain-P11
(Strecha et al., CVPR 2008), the Middlebury temple's turntable ring (its views 1-11) and all its
16 views, the dino ring (Seitz et al., CVPR 2006) and Oxford VGG's model house (K the mean of
VGG's cameras' K factors).

The points are subsampled deterministically (:func:`subsample`) so that the section's runs fit
the audit's budget; randomness enters only through :func:`selfcal._random.generator_for`, so one
seed gives byte-identical data. :func:`real_data` computes everything the section prints and
:mod:`selfcal.audit._real_report` renders it, reading nothing else.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._random import generator_for
from selfcal._tracks_file import WITHIN_STD, calibration_entry, linear_std_applies
from selfcal.audit._decisions import (
    decision_exact,
    decision_from_side,
    tally,
    verdict_from_decisions,
)
from selfcal.images._calibration import IMAGE_METHODS
from selfcal.images._priors import Priors

__all__ = [
    "ACCURATE_SHARE",
    "CAPTURES",
    "PRIOR_SETS",
    "QUICK_CAPTURES",
    "QUICK_POINTS",
    "REAL_POINTS",
    "SIGMA",
    "TIE_SHARE",
    "WITHIN_STD",
    "real_data",
    "subsample",
]

#: The captures: (id, dataset name, 0-based views or None for all, what it is).
CAPTURES: tuple[tuple[str, str, tuple[int, ...] | None, str], ...] = (
    ("fountain-p11", "fountain-p11", None, "Strecha's fountain-P11, 10 views on an arc"),
    ("temple-ring", "temple-sparse-ring", tuple(range(11)), "the Middlebury temple's views 1-11, a turntable ring"),
    ("temple", "temple-sparse-ring", None, "the Middlebury temple, all 16 views (the cameras fixate the object)"),
    ("dino-ring", "dino-sparse-ring", None, "the Middlebury dino ring, 16 views about one axis"),
    ("model-house", "model-house", None, "Oxford VGG's model house, 10 views"),
)
#: The quick run's captures (a smoke test of the section, not its evidence).
QUICK_CAPTURES = ("temple-ring",)

#: Points kept per capture (:func:`subsample`): the bundle adjustment's cost grows with them,
#: and the section must fit the audit's budget of about 40 s on two cores (measured 24 s for
#: the five captures at 60 points on one core, 71 s on a core shared with other work; 52 to
#: 100 s at 100 points; most of it in the bundle adjustments).
REAL_POINTS = 60
#: Points kept per capture in a quick run.
QUICK_POINTS = 40

#: Pixel noise (px) of the bundle adjustment's predicted std. The captures publish no noise
#: level; the std scales linearly with it, so ``|error| / std`` at 1 px is the noise level (px)
#: at which the error would be one std.
SIGMA = 1.0

#: A K is accurate when fx and fy are both within this share of the ground truth's.
ACCURATE_SHARE = 0.10

#: Two routes' errors are a tie when they differ by less than this share of the larger: a
#: bundle adjustment from one start gives one K to its convergence (LM tolerance 4 eps relative
#: on the cost), far inside this.
TIE_SHARE = 1e-6

#: The priors: none, and practitioners' (the principal point at the image centre, not the
#: ground truth's: a user knows only the image).
PRIOR_SETS = ("none", "zero-skew, square-pixels, principal point at the centre")


def subsample(x: NDArray[np.float64], n_points: int, seed: int, key: str) -> NDArray[np.int64]:
    """The indices (sorted) of the ``n_points`` points of tracks x (n, N, 2) kept: those seen
    in at least two views, the most-seen first, ties ordered by a keyed uniform draw
    (:func:`selfcal._random.generator_for` with ``key``)."""
    seen = (~np.isnan(x[..., 0])).sum(axis=0)
    draw = generator_for(seed, "real-captures", key, 0, 0).random(x.shape[1])
    order = np.lexsort((draw, -seen))
    order = order[seen[order] >= 2][:n_points]
    return np.sort(order).astype(np.int64)


def _priors(name: str, size: tuple[float, float]) -> Priors | None:
    if name == "none":
        return None
    return Priors(zero_skew=True, square_pixels=True, principal_point=(size[0] / 2, size[1] / 2))


def _row(
    capture: str, method: str, priors: str, bundle: bool, entry: dict[str, Any], truth: NDArray[np.float64],
    shared: str | None,
) -> dict[str, Any]:
    d = entry["diagnosis"]
    nearest = d.get("nearest_motion")
    row: dict[str, Any] = {
        "capture": capture, "method": method, "priors": priors, "bundle": bundle,
        "status": d["status"], "reason": d["reason"], "start": d["start"],
        "nearest_motion": None if nearest is None else {"motion": nearest["motion"], "departure": nearest["departure"]},
        "params": entry["params"], "std": entry["std"], "shared": shared,
        "error_px": None, "error_percent": None, "within_std": None, "std_ratio": None,
    }
    if entry["params"] is not None:
        error = np.asarray(entry["params"][:2]) - truth[:2]
        row["error_px"] = error.tolist()
        row["error_percent"] = (100 * error / truth[:2]).tolist()
        if entry["std"] is not None:
            std = np.asarray(entry["std"][:2])
            row["within_std"] = bool(np.all(np.abs(error) <= WITHIN_STD * std))
            row["std_ratio"] = (np.abs(error) / std).tolist()
    return row


def _capture_rows(capture: str, x: NDArray[np.float64], size: tuple[float, float], truth: NDArray[np.float64]) -> list[dict[str, Any]]:
    """Every (priors, route, linear or bundle) row of one capture. A bundle adjustment from the
    same start (the same linear K, or the priors alone where the linear step gave none) is run
    once and shared (``shared`` names the route that ran it)."""
    rows = []
    for prior_name in PRIOR_SETS:
        priors = _priors(prior_name, size)
        bundles: dict[Any, tuple[str, dict[str, Any]]] = {}
        for method in IMAGE_METHODS:
            linear = calibration_entry(x, method, priors, None, False, size)
            tracks = linear["diagnosis"]["tracks"]
            if linear["params"] is not None and linear_std_applies(x, priors, tracks["views"]):
                linear = calibration_entry(x, method, priors, SIGMA, False, size)
            rows.append(_row(capture, method, prior_name, False, linear, truth, None))
            key = None if linear["params"] is None else tuple(linear["params"])
            if key in bundles:
                owner, entry = bundles[key]
                shared: str | None = owner
            else:
                entry = calibration_entry(x, method, priors, SIGMA, True, size)
                bundles[key] = (method, entry)
                shared = None
            rows.append(_row(capture, method, prior_name, True, copy.deepcopy(entry), truth, shared))
    return rows


def _error(row: dict[str, Any]) -> float:
    """The larger relative error of fx and fy; a refusal is the worst outcome (inf)."""
    if row["error_percent"] is None:
        return float("inf")
    return float(np.max(np.abs(row["error_percent"])))


def _cells_r1(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """R1's cells: each bundle adjustment run (shared ones once) that returned K with a std."""
    return [
        {"capture": r["capture"], "method": r["method"], "priors": r["priors"],
         "decision": decision_exact(bool(r["within_std"]))}
        for r in rows if r["bundle"] and r["shared"] is None and r["within_std"] is not None
    ]


def _cells_r2(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """R2's cells: every route's run (shared bundle adjustments once); a refusal is refuted."""
    return [
        {"capture": r["capture"], "method": r["method"], "priors": r["priors"], "bundle": r["bundle"],
         "decision": decision_exact(_error(r) <= 100 * ACCURATE_SHARE)}
        for r in rows if r["shared"] is None
    ]


def _cells_r3(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """R3's cells: every run (shared ones once) whose status says its K is valid."""
    return [
        {"capture": r["capture"], "method": r["method"], "priors": r["priors"], "bundle": r["bundle"],
         "decision": decision_exact(_error(r) <= 100 * ACCURATE_SHARE)}
        for r in rows if r["shared"] is None and r["status"] == "ok"
    ]


def _cells_r4(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """R4's cells (C14 on real captures): (capture, priors, linear or bundle, dual quadric)
    with Kruppa's error against the dual quadric's, a refusal the worst outcome."""
    out = []
    index = {(r["capture"], r["method"], r["priors"], r["bundle"]): r for r in rows}
    for (capture, method, priors, bundle), kruppa in index.items():
        if method != "kruppa":
            continue
        for other in ("quadric", "quadric_rank3"):
            a, b = _error(kruppa), _error(index[(capture, other, priors, bundle)])
            if a == b or (np.isfinite(a) and np.isfinite(b) and abs(a - b) <= TIE_SHARE * max(a, b)):
                side = "tie"  # equal errors, both refused, or one start's bundle adjustment
            else:
                side = "below" if a < b else "above"
            decision = decision_from_side(side, "below")  # Kruppa's error minus the quadric's
            out.append({"capture": capture, "quadric": other, "priors": priors, "bundle": bundle,
                        "kruppa_error": None if not np.isfinite(a) else a,
                        "quadric_error": None if not np.isfinite(b) else b, "decision": decision})
    return out


#: The findings: id -> (title, statement, the bottom line's short form of it, cells).
FINDINGS = {
    "R1": ("Real captures: the predicted std",
           f"The bundle adjustment's predicted std (at {SIGMA:g} px) covers its error on real captures"
           f" (|error| <= {WITHIN_STD:g} std for fx and fy)",
           f"the bundle adjustment's error within {WITHIN_STD:g} predicted std", _cells_r1),
    "R2": ("Real captures: accuracy",
           f"Every route returns fx and fy within {100 * ACCURATE_SHARE:.0f} % of the ground truth on"
           " real captures (a refusal counts as a miss)",
           f"fx and fy within {100 * ACCURATE_SHARE:.0f} % of the ground truth, a refusal a miss", _cells_r2),
    "R3": ("Real captures: what is reported valid",
           f"A K that selfcal reports valid on a real capture lies within {100 * ACCURATE_SHARE:.0f} % of"
           " the ground truth in fx and fy",
           f"a K reported valid within {100 * ACCURATE_SHARE:.0f} % of the ground truth", _cells_r3),
    "R4": ("Real captures: C14",
           "C14 on real captures: the Kruppa route's K is closer to the ground truth than the dual"
           " quadric's (a refusal the worst outcome)",
           "Kruppa closer to the ground truth than the quadric, a refusal the worst", _cells_r4),
}


def _finding(fid: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    title, statement, short, cells_of = FINDINGS[fid]
    cells = cells_of(rows)
    decisions = [c["decision"] for c in cells]
    counts = tally(decisions)
    verdict = verdict_from_decisions(decisions)
    text = (
        f"{counts['shown']} of {len(cells)} cells shown, {counts['refuted']} refuted,"
        f" {counts['tie']} ties"
    )
    return {
        "id": fid, "title": title, "statement": statement, "claim": statement, "verdict": verdict,
        "summary": text,
        "evidence": {"decisions": counts, "deciding": {"text": f"{short}: {text}"}, "cells": cells},
        "figures": [],
    }


def real_data(seed: int, quick: bool) -> dict[str, Any]:
    """Everything the section prints, as plain data (``real/real.json``).

    Returns
    -------
    dict
        ``settings`` (points per capture, sigma, k, the accuracy share, the priors), ``captures``
        (per capture: its dataset, views, points kept of those seen twice, image size, the
        ground truth's fx, fy, skew, u0, v0), ``rows`` (per capture, priors, route and linear
        or bundle: status, reason, start, nearest motion family, params, std, the error of fx
        and fy in px and %, whether it lies within k std, whose bundle adjustment it shares)
        and ``findings`` (R1..R4 with their cells and decisions).
    """
    from selfcal import datasets

    n_points = QUICK_POINTS if quick else REAL_POINTS
    captures, rows = [], []
    for cid, name, views, what in CAPTURES:
        if quick and cid not in QUICK_CAPTURES:
            continue
        ds = datasets.load(name)
        x = np.array(ds.x)
        if views is not None:
            x = x[list(views)]
        seen_twice = int(np.sum((~np.isnan(x[..., 0])).sum(axis=0) >= 2))
        keep = subsample(x, n_points, seed, cid)
        x = x[:, keep]
        size = (float(ds.image_size[0]), float(ds.image_size[1]))
        if ds.K is not None:
            K = np.asarray(ds.K, dtype=np.float64)
        elif ds.K_views is not None:
            K = np.mean(ds.K_views, axis=0)
        else:
            raise ValueError(f"{name}: expected a capture with ground truth K but it has none")
        truth = np.array([K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]])
        captures.append({
            "id": cid, "dataset": name, "what": what,
            "views": list(range(x.shape[0])) if views is None else list(views),
            "points": int(keep.size), "seen_twice": seen_twice, "image_size": list(size),
            "truth": truth.tolist(), "truth_source": "published K" if ds.K is not None else "mean of the cameras' K",
            "observations": int(np.sum(~np.isnan(x[..., 0]))),
        })
        rows += _capture_rows(cid, x, size, truth)
    return {
        "settings": {
            "seed": seed, "quick": quick, "points": n_points, "sigma": SIGMA, "within_std": WITHIN_STD,
            "accurate_share": ACCURATE_SHARE, "tie_share": TIE_SHARE, "priors": list(PRIOR_SETS),
            "methods": list(IMAGE_METHODS),
        },
        "captures": captures,
        "rows": rows,
        "findings": [_finding(fid, rows) for fid in FINDINGS],
    }
