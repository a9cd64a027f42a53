"""Critical motions in the audit: finding B6 and the report section "Critical motions".

Sturm (2000, "A case against Kruppa's equations for camera self-calibration") argues that the
Kruppa equations have critical motions the absolute dual quadric does not. The paper never tests
motions other than random ones, yet its conclusion (claim C14) compares the two formulations'
robustness. This module judges B6, "The Kruppa equations are critical for every motion for which
the rank-3 dual quadric is, and for more", from exact ranks
(:func:`selfcal.exact.criticality_exact` on the rational families of
:mod:`selfcal.exact._motions`), and measures how the linear methods degrade as a motion
approaches a family (:func:`selfcal.simulate` with ``departure`` from 1 down to 1e-6): the
effective and dehomogenised condition numbers of the row-normalised A(s) and B(s') at exact
scales, the linear-step calibration error with scale noise, and for the families one scene
can be imaged in, the error end to end from noisy images
(:mod:`selfcal.audit._critical_images`).

A curve toward a family that is critical for its method (by the exact table) should grow as the
departure shrinks: the separating singular value falls with it. A curve that does not grow
(:data:`BLIND_SLOPE`) is *blind* to that critical family: the row normalisation the paper uses
divides away a factor that vanishes with the departure (measured beside it: the size of the
unnormalised blocks relative to their terms), so the paper's measure reports a well-conditioned
problem where the exact rank reports none. The section states each such curve as a finding and
the figure marks it; it also marks the end-to-end Ks returned on captures that
``selfcal diagnose`` flags near-critical or critical for the method. The section and the figure
are rendered by :mod:`selfcal.audit._critical_report`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import selfcal as sc
from selfcal import _generated as gen
from selfcal._motions import FAMILIES, MOTIONS
from selfcal.audit._critical_images import IMAGE_FAMILIES, image_curves
from selfcal.audit._decisions import decision_exact, tally, verdict_from_decisions
from selfcal.exact import CRITICAL_METHODS, criticality_exact, simulation_from_family_exact

__all__ = [
    "CRITICAL_SIZES",
    "blind_curves",
    "critical_data",
    "critical_finding",
    "families_critical_for",
    "table_entry",
]

#: Run sizes: images of the near-critical curves, trials per departure, departures (log-spaced
#: from 1 to 1e-6), and the image counts of the exact table.
CRITICAL_SIZES: dict[str, dict[str, Any]] = {
    "default": {
        "n_images": 5,
        "trials": 40,
        "departures": 13,
        "table_images": (3, 4, 5, 6),
        "image_trials": 10,
        "image_departures": (0.1, 1e-2, 1e-3, 1e-4, 1e-6),
    },
    "quick": {
        "n_images": 5,
        "trials": 8,
        "departures": 7,
        "table_images": (3, 4, 5, 6),
        "image_trials": 4,
        "image_departures": (0.1, 1e-3, 1e-6),
    },
}
#: Relative scale noise of the calibration-error curves (std of s / s_true - 1): a tenth of the
#: paper's smallest level, so that far from the family the error is that of good data.
SCALE_NOISE = 0.01
#: Departures at most this large enter the log-log slopes (the curves bend above it).
SLOPE_MAX_DEPARTURE = 0.1
#: The methods of the curves, with their matrix builders.
CURVE_METHODS = ("kruppa", "quadric")
#: A matrix whose rank falls at the family loses a singular value in proportion to the departure
#: d (first order), so its condition number grows as d^-1: every critical curve but the blind
#: ones measures a slope of about -1. A curve toward a critical family whose slope is above this
#: does not grow with the approach, and the measure is blind to the family.
BLIND_SLOPE = -0.5
_KRUPPA_VARIANTS = ("kruppa", "kruppa_scale_free")


def _table(seed: int, images: tuple[int, ...]) -> list[dict[str, Any]]:
    rows = []
    for motion in MOTIONS:
        for pairs in ("first", "all"):
            for n in images:
                sim = simulation_from_family_exact(motion, n, seed=seed, pairs=pairs)
                for row in criticality_exact(sim):
                    rows.append(
                        {
                            "motion": motion,
                            "method": row["method"],
                            "n_images": n,
                            "pairs": pairs,
                            "rank": row["rank"],
                            "needed_rank": row["needed_rank"],
                            "null_dim": row["null_dim"],
                            "solution_dim": row["solution_dim"],
                            "critical": bool(row["critical"]),
                        }
                    )
    return rows


def _relative_f_error(K: np.ndarray, K_true: np.ndarray) -> np.ndarray:
    f = K_true[1, 1]
    err = np.maximum(np.abs(K[..., 0, 0] - K_true[0, 0]), np.abs(K[..., 1, 1] - K_true[1, 1])) / f
    return np.where(np.isfinite(err), err, np.inf)


def _quartiles(values: np.ndarray) -> list[float | None]:
    # order statistics (no interpolation between an error and an infinite one: no K)
    q = np.quantile(values, [0.25, 0.5, 0.75], method="inverted_cdf")
    return [float(v) if np.isfinite(v) else None for v in q]


def _curves(seed: int, size: dict[str, Any]) -> dict[str, Any]:
    departures = np.logspace(0, -6, size["departures"])
    out: dict[str, Any] = {"departures": departures.tolist(), "families": {}}
    n, trials = size["n_images"], size["trials"]
    for motion in FAMILIES:
        family: dict[str, Any] = {
            m: {"effective": [], "dehomogenised": [], "error": [], "valid": [], "block_size": []}
            for m in CURVE_METHODS
        }
        for departure in departures:
            sim = sc.simulate(
                n,
                trials,
                seed,
                experiment=f"critical-{motion}",
                motion=motion,
                departure=float(departure),
                pairs="all",
            )
            s_noisy = sc.perturb_scales(
                sim.s, SCALE_NOISE, seed=seed, experiment=f"critical-{motion}"
            )
            sq_noisy = sc.perturb_scales(
                sim.s_quadric,
                SCALE_NOISE,
                seed=seed,
                experiment=f"critical-{motion}",
                stream="scale-noise-quadric",
            )
            exact = {
                "kruppa": sc.row_normalize(sc.kruppa_matrix(sim.F, sim.e, sim.s)),
                "quadric": sc.row_normalize(sc.quadric_matrix(sim.P, sim.s_quadric)),
            }
            blocks = {
                "kruppa": _block_size(gen.kruppa_L(sim.F), gen.kruppa_R(sim.e), sim.s),
                "quadric": _block_size(gen.quadric_L(sim.P), gen.quadric_R(sim.P), sim.s_quadric),
            }
            noisy = {
                "kruppa": sc.kruppa_matrix(sim.F, sim.e, s_noisy),
                "quadric": sc.quadric_matrix(sim.P, sq_noisy),
            }
            for method in CURVE_METHODS:
                curve = family[method]
                curve["effective"].append(
                    _quartiles(sc.condition_number(exact[method], "effective"))
                )
                curve["dehomogenised"].append(
                    _quartiles(sc.condition_number(exact[method], "dehomogenised"))
                )
                curve["block_size"].append(blocks[method])
                calibrate = sc.calibrate_kruppa if method == "kruppa" else sc.calibrate_quadric
                try:
                    K, ok = calibrate(noisy[method], return_valid=True)
                    err = np.where(ok, _relative_f_error(K, sim.K), np.inf)
                except ValueError:  # rank loss at rounding level: no K at all
                    err = np.full(trials, np.inf)
                curve["error"].append(_quartiles(err))
                curve["valid"].append(float(np.mean(np.isfinite(err))))
        for method in CURVE_METHODS:
            for quantity in ("effective", "error"):
                family[method][f"slope_{quantity}"] = _slope(
                    departures, [q[1] for q in family[method][quantity]]
                )
            family[method]["slope_block_size"] = _slope(departures, family[method]["block_size"])
        out["families"][motion] = family
    return out


def _block_size(L: np.ndarray, R: np.ndarray, s: np.ndarray) -> float:
    """Median over trials of the smallest relative size ||L_k - s_k R_k|| / (||L_k|| + |s_k|
    ||R_k||) of a pair's (or camera's) block: about 1 for a general motion, proportional to the
    departure where the blocks themselves vanish at the family (row normalisation hides that)."""
    block = np.linalg.norm(L - s[..., None, None] * R, axis=(-2, -1))
    terms = np.linalg.norm(L, axis=(-2, -1)) + np.abs(s) * np.linalg.norm(R, axis=(-2, -1))
    return float(np.median(np.min(block / terms, axis=-1)))


def _slope(departures: np.ndarray, medians: list[float | None]) -> float | None:
    """Least-squares slope of log10(median) against log10(departure) for departures up to
    :data:`SLOPE_MAX_DEPARTURE` with a finite median (None with fewer than three: most
    calibrations gave no K)."""
    pts = [
        (d, m)
        for d, m in zip(departures, medians, strict=True)
        if d <= SLOPE_MAX_DEPARTURE and m is not None and m > 0
    ]
    if len(pts) < 3:
        return None
    x = np.log10([p[0] for p in pts])
    y = np.log10([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def critical_data(seed: int, quick: bool) -> dict[str, Any]:
    """The exact table and the near-critical curves (JSON-ready)."""
    size = CRITICAL_SIZES["quick" if quick else "default"]
    return {
        "seed": int(seed),
        "size": {k: list(v) if isinstance(v, tuple) else v for k, v in size.items()},
        "scale_noise": SCALE_NOISE,
        "table": _table(int(seed), tuple(size["table_images"])),
        "curves": _curves(int(seed), size),
        "images": image_curves(
            int(seed), size["n_images"], size["image_trials"], np.array(size["image_departures"])
        ),
    }


def _critical_set(table: list[dict[str, Any]], method: str) -> set[tuple[str, int, str]]:
    return {
        (r["motion"], r["n_images"], r["pairs"])
        for r in table
        if r["method"] == method and r["critical"]
    }


def families_critical_for(table: list[dict[str, Any]], method: str) -> list[str]:
    """Families critical for ``method`` at every image count and pairing of the table."""
    out = []
    for motion in MOTIONS:
        rows = [r for r in table if r["motion"] == motion and r["method"] == method]
        if rows and all(r["critical"] for r in rows):
            out.append(motion)
    return out


def table_entry(table: list[dict[str, Any]], motion: str, method: str, n_images: int) -> dict[str, Any] | None:
    return next(
        (r for r in table
         if r["motion"] == motion and r["method"] == method and r["n_images"] == n_images
         and r["pairs"] == "all"),
        None,
    )


def blind_curves(data: dict[str, Any]) -> list[dict[str, Any]]:
    """The near-critical curves that do not see their critical family: the family is critical for
    the method in the exact table (the curves' image count, all pairs) and the log-log slope of
    the median effective condition number is above :data:`BLIND_SLOPE`. Each with its slope, the
    slope of the blocks' relative size, the exact rank, and the range of the other critical
    curves' slopes."""
    n = data["size"]["n_images"]
    families = data["curves"]["families"]
    critical = []
    for motion, family in families.items():
        for method in CURVE_METHODS:
            row = table_entry(data["table"], motion, method, n)
            slope = family[method]["slope_effective"]
            if row is not None and row["critical"] and slope is not None:
                critical.append((motion, method, slope, row))
    others = [c[2] for c in critical if c[2] <= BLIND_SLOPE]
    return [
        {
            "motion": motion,
            "method": method,
            "slope_effective": slope,
            "slope_block_size": families[motion][method].get("slope_block_size"),
            "rank": row["rank"],
            "needed_rank": row["needed_rank"],
            "other_slopes": [min(others), max(others)] if others else None,
        }
        for motion, method, slope, row in critical
        if slope > BLIND_SLOPE
    ]


def critical_finding(data: dict[str, Any], figures: list[str]) -> dict[str, Any]:
    """Finding B6 from :func:`critical_data`."""
    table = data["table"]
    rank3 = _critical_set(table, "quadric_rank3")
    linear = _critical_set(table, "quadric")
    subset = {v: rank3 <= _critical_set(table, v) for v in _KRUPPA_VARIANTS}
    more = {
        v: sorted(set(families_critical_for(table, v)) - set(families_critical_for(table, "quadric_rank3")))
        for v in _KRUPPA_VARIANTS
    }
    decision = decision_exact(all(subset.values()) and all(more.values()))
    verdict = verdict_from_decisions([decision])
    always = {m: families_critical_for(table, m) for m in CRITICAL_METHODS}
    dims = {
        (r["motion"], r["method"]): r["solution_dim"]
        for r in table
        if r["n_images"] == max(data["size"]["table_images"]) and r["pairs"] == "all"
    }
    kruppa_only = more["kruppa"]

    def yes(flag: bool) -> str:
        return "yes" if flag else "no"

    summary = (
        f"exact ranks over {len(MOTIONS)} motion families, n = {min(data['size']['table_images'])}"
        f"..{max(data['size']['table_images'])}, both pairings: each of the {len(rank3)}"
        " configurations critical for the rank-3 dual quadric is critical for Kruppa with known"
        f" scales: {yes(subset['kruppa'])}, with unknown scales: {yes(subset['kruppa_scale_free'])};"
        f" families critical for Kruppa but not for the rank-3 quadric: {', '.join(kruppa_only) or 'none'}"
        + "".join(
            f" (solution family of dimension {dims.get((m, 'kruppa'))} for Kruppa,"
            f" {dims.get((m, 'quadric'))} for the linear B(s'), {dims.get((m, 'quadric_rank3'))}"
            " with the rank-3 constraint)"
            for m in kruppa_only
        )
        + "; the paper's linear B(s') is critical wherever Kruppa is:"
        f" {yes(linear >= _critical_set(table, 'kruppa'))}, so only the rank-3 constraint"
        " separates the two formulations"
    )
    return {
        "id": "B6",
        "title": "Critical motions: Kruppa versus the rank-3 dual quadric",
        "statement": (
            "The Kruppa equations are critical for every motion for which the rank-3 dual"
            " quadric is, and for more"
        ),
        "verdict": verdict,
        "summary": summary,
        "evidence": {
            "decisions": tally([decision]),
            "deciding": {
                "text": (
                    f"Exact ranks: all {len(rank3)} configurations critical for the rank-3 dual"
                    f" quadric are critical for Kruppa ({yes(subset['kruppa'])}); Kruppa alone is"
                    f" critical for {', '.join(kruppa_only) or 'no family'}."
                ),
                "rank3_critical_configurations": len(rank3),
                "kruppa_only_families": list(kruppa_only),
            },
            "table": [
                {
                    k: r[k]
                    for k in (
                        "motion",
                        "method",
                        "n_images",
                        "pairs",
                        "rank",
                        "needed_rank",
                        "solution_dim",
                        "critical",
                    )
                }
                for r in table
            ],
            "kruppa_contains_rank3": subset,
            "kruppa_only_families": more,
            "always_critical": always,
            "slopes": {
                m: {
                    meth: {
                        q: data["curves"]["families"][m][meth][f"slope_{q}"]
                        for q in ("effective", "error")
                    }
                    for meth in CURVE_METHODS
                }
                for m in FAMILIES
            },
            "blind_curves": blind_curves(data),
            "image_slopes": {
                m: {
                    meth: _slope(
                        np.array(data["images"]["departures"]),
                        [q[1] for q in data["images"]["families"][m][meth]["error"]],
                    )
                    for meth in ("kruppa_n", "quadric_n")
                }
                for m in IMAGE_FAMILIES
            },
        },
        "figures": figures,
    }
