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
``selfcal diagnose`` flags near-critical or critical for the method.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

import selfcal as sc
from selfcal import _generated as gen
from selfcal._io import write_json_atomic
from selfcal._motions import FAMILIES, MOTIONS
from selfcal.audit._critical_images import IMAGE_FAMILIES, image_curves
from selfcal.audit._decisions import decision_exact, tally, verdict_from_decisions
from selfcal.exact import CRITICAL_METHODS, criticality_exact, simulation_from_family_exact

__all__ = ["CRITICAL_SIZES", "critical_data", "critical_finding", "run_critical"]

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
#: The figure marks an end-to-end point whose valid Ks come from captures that
#: ``selfcal diagnose`` flags for the method in at least this share (most of them).
FLAGGED_MAJORITY = 0.5
#: Why a measure is blind to a family, where the algebra says it (method, family).
BLIND_REASONS = {
    ("kruppa", "pure_translation"): (
        "for a pure translation F = lambda [e']x, so L(F) = lambda^2 R(e') and A(s) ="
        " (lambda^2 - s) R(e'): at the exact scale every block of A(s) is zero, and near the family"
        " it is the departure times a fixed matrix, which row normalisation rescales to size one"
    ),
}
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


def _families_where(table: list[dict[str, Any]], method: str) -> list[str]:
    """Families critical for ``method`` at every image count and pairing of the table."""
    out = []
    for motion in MOTIONS:
        rows = [r for r in table if r["motion"] == motion and r["method"] == method]
        if rows and all(r["critical"] for r in rows):
            out.append(motion)
    return out


def _critical_at(table: list[dict[str, Any]], motion: str, method: str, n_images: int) -> dict[str, Any] | None:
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
            row = _critical_at(data["table"], motion, method, n)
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
        v: sorted(set(_families_where(table, v)) - set(_families_where(table, "quadric_rank3")))
        for v in _KRUPPA_VARIANTS
    }
    decision = decision_exact(all(subset.values()) and all(more.values()))
    verdict = verdict_from_decisions([decision])
    always = {m: _families_where(table, m) for m in CRITICAL_METHODS}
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


def plot_critical(data: dict[str, Any], path: Path) -> None:
    """Median effective condition number and calibration error against departure, per family
    (columns: Kruppa A(s), dual quadric B(s')). A curve blind to its critical family
    (:func:`blind_curves`) is drawn dotted with open markers and labelled so; a family critical
    for no method is labelled a control; end-to-end points where most returned Ks come from
    captures ``selfcal diagnose`` flags for the method are drawn as crosses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    departures = data["curves"]["departures"]
    blind = {(b["motion"], b["method"]) for b in blind_curves(data)}
    n = data["size"]["n_images"]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for col, method in enumerate(CURVE_METHODS):
        for motion in FAMILIES:
            curve = data["curves"]["families"][motion][method]
            row_table = _critical_at(data["table"], motion, method, n)
            label = motion
            style: dict[str, Any] = {"marker": "o", "markersize": 3}
            if (motion, method) in blind:
                label = f"{motion}: critical, row normalisation hides it"
                style = {"marker": "o", "markersize": 4, "linestyle": ":", "markerfacecolor": "none"}
            elif row_table is not None and not row_table["critical"]:
                label = f"{motion} (not critical: control)"
            for row, quantity in enumerate(("effective", "error")):
                y = [q[1] if q[1] is not None else np.nan for q in curve[quantity]]
                axes[row][col].loglog(departures, y, label=label, **style)
        images = data["images"]
        for motion in IMAGE_FAMILIES:
            entry = images["families"][motion][f"{method}_n"]
            y = [q[1] if q[1] is not None else np.nan for q in entry["error"]]
            (line,) = axes[1][col].loglog(
                images["departures"],
                y,
                linestyle="--",
                marker="s",
                markersize=3,
                label=f"{motion}, {images['pixel_noise']:g} px images",
            )
            returned = entry.get("returned_flagged", [])
            bad = [
                (d, v) for d, v, k, ok in zip(images["departures"], y, returned, entry["valid"], strict=False)
                if np.isfinite(v) and k > 0 and k >= FLAGGED_MAJORITY * ok * data["size"]["image_trials"]
            ]
            if bad:
                axes[1][col].scatter(
                    *zip(*bad, strict=True), marker="x", s=60, color=line.get_color(), zorder=3,
                    label=f"{motion}: Ks on captures diagnosed near-critical (should not be returned)",
                )
        axes[1][col].legend(fontsize=6)
        axes[0][col].set_title({"kruppa": "Kruppa A(s)", "quadric": "dual quadric B(s')"}[method])
        axes[0][col].set_ylabel("median effective condition number")
        axes[1][col].set_ylabel("median relative error of K")
        axes[1][col].set_xlabel("departure from the family (rad)")
        axes[0][col].legend(fontsize=6)
    fig.tight_layout()
    from selfcal._io import write_figure_atomic
    from selfcal.audit._render import FIGURE_DPI

    write_figure_atomic(fig, path, FIGURE_DPI)
    plt.close(fig)


def _blind_markdown(data: dict[str, Any], finding: dict[str, Any]) -> list[str]:
    """The finding in words: every curve blind to its critical family."""
    lines = []
    for b in finding["evidence"]["blind_curves"]:
        others = b["other_slopes"]
        reason = BLIND_REASONS.get((b["method"], b["motion"]))
        block = b["slope_block_size"]
        lines += [
            "",
            f"**The paper's measure is blind to {b['motion']} for {b['method']}.** Toward that"
            f" family the row-normalised effective condition number of {b['method']} does not grow"
            f" (log-log slope {b['slope_effective']:.2f}"
            + (f", against {others[0]:.2f} to {others[1]:.2f} for every other critical family and"
               " method" if others else "")
            + f"), although the exact rank there is {b['rank']} of the {b['needed_rank']} a unique"
            " solution needs (table above). "
            + (f"The reason: {reason}. " if reason else "")
            + (
                f"The unnormalised blocks vanish with the departure themselves (their smallest size"
                f" relative to their terms has slope {block:.2f}), and row normalisation divides"
                " that vanishing factor away: "
                if block is not None else "Row normalisation divides the vanishing factor away: "
            )
            + "the curve in the figure (dotted, open markers) is the conditioning of the normalised"
            " first-order term, not of the calibration problem, which the exact rank shows"
            " degenerate.",
        ]
    return lines


def _returned_markdown(data: dict[str, Any]) -> list[str]:
    """The Ks that should not have been returned: valid linear Ks on captures ``selfcal
    diagnose`` flags near-critical or critical for the method."""
    images = data["images"]
    parts = []
    for motion in IMAGE_FAMILIES:
        for method in ("kruppa_n", "quadric_n"):
            entry = images["families"][motion][method]
            for d, flagged, returned, err in zip(
                images["departures"], entry["flagged"], entry["returned_flagged"], entry["flagged_error"],
                strict=True,
            ):
                if returned:
                    parts.append(
                        f"{motion}, {method} at {d:g} rad: {returned} of the {flagged} flagged captures"
                        f" (of {data['size']['image_trials']}), median error {err:.3g}"
                    )
    if not parts:
        return ["", "No linear step returned a K on a capture `selfcal diagnose` flags for it."]
    return [
        "",
        "**Ks that should not have been returned.** A linear step judges its own null-space gap"
        " against its data's inconsistency (near-critical when the noise can close the gap),"
        " while `selfcal diagnose` judges the noise-free capture: on captures that it flags"
        " near-critical or critical for the method (`*` in the table above), the step still"
        " returned a positive-definite K, one point of a family of solutions the data cannot tell"
        " apart: " + "; ".join(parts) + ".",
    ]


def critical_markdown(data: dict[str, Any], finding: dict[str, Any], figure: str) -> str:
    """The report section "Critical motions" (every number from ``data``)."""
    table = data["table"]
    n_max = max(data["size"]["table_images"])
    lines = [
        '<a id="b6"></a>',
        "",
        "## Critical motions",
        "",
        f"**B6** ({finding['verdict']}): {finding['statement']}. {finding['summary']}.",
        "",
        f"Exact ranks (rational motions, python-flint) with {n_max} images, all pairs; a cell is"
        " `critical (d)` when the method admits a d-dimensional family of solutions (up to"
        " scale), `unique` otherwise. Every image count and pairing is in `critical/critical.json`.",
        "",
        "| motion | " + " | ".join(CRITICAL_METHODS) + " |",
        "|---|" + "---|" * len(CRITICAL_METHODS),
    ]
    for motion in MOTIONS:
        cells = []
        for method in CRITICAL_METHODS:
            r = next(
                x
                for x in table
                if x["motion"] == motion
                and x["method"] == method
                and x["n_images"] == n_max
                and x["pairs"] == "all"
            )
            cells.append(f"critical ({r['solution_dim']})" if r["critical"] else "unique")
        lines.append(f"| {motion} | " + " | ".join(cells) + " |")
    groups: dict[tuple[str, int], tuple[set[str], set[str]]] = {}
    for r in table:
        if r["critical"] and r["motion"] not in _families_where(table, r["method"]):
            methods, pairings = groups.setdefault((r["motion"], r["n_images"]), (set(), set()))
            methods.add(r["method"])
            pairings.add(r["pairs"])
    if groups:
        lines += [
            "",
            "Critical only for some image counts: "
            + "; ".join(
                f"{motion} with {n} images ({', '.join(sorted(methods))}; pairs"
                f" {' and '.join(sorted(pairings))})"
                for (motion, n), (methods, pairings) in sorted(groups.items())
            )
            + ".",
        ]
    lines += [
        "",
        f"Near-critical: {data['size']['n_images']} images, all pairs, {data['size']['trials']} trials per"
        f" departure; log-log slope of the median against the departure (departures <= {SLOPE_MAX_DEPARTURE:g};"
        " toward a critical family a measure that sees it grows, a slope near -1):",
        "",
        "| family | Kruppa: condition | Kruppa: error | quadric: condition | quadric: error |",
        "|---|---|---|---|---|",
    ]
    slopes = finding["evidence"]["slopes"]

    def fmt(v: float | None) -> str:
        return "no K (median)" if v is None else f"{v:.2f}"

    for motion in FAMILIES:
        s = slopes[motion]
        lines.append(
            f"| {motion} | {fmt(s['kruppa']['effective'])} | {fmt(s['kruppa']['error'])} |"
            f" {fmt(s['quadric']['effective'])} | {fmt(s['quadric']['error'])} |"
        )
    lines += _blind_markdown(data, finding)
    images = data["images"]
    lines += [
        "",
        f"End to end from images ({images['pixel_noise']:g} px noise, the pipeline of B1..B5,"
        f" normalised coordinates, {data['size']['image_trials']} trials per departure): median"
        " relative RMS error of K (share of trials with a valid K; `*` k: k of the valid Ks come"
        " from captures `selfcal diagnose` flags near-critical or critical for the method)",
        "",
        "| family | method | " + " | ".join(f"{d:g} rad" for d in images["departures"]) + " |",
        "|---|---|" + "---|" * len(images["departures"]),
    ]
    for motion in IMAGE_FAMILIES:
        for method in ("kruppa_n", "quadric_n"):
            curve = images["families"][motion][method]
            cells = [
                ("no K" if q[1] is None else f"{q[1]:.3g}") + f" ({v:.0%})"
                + (f" `*` {k}" if k else "")
                for q, v, k in zip(curve["error"], curve["valid"], curve["returned_flagged"], strict=True)
            ]
            lines.append(f"| {motion} | {method} | " + " | ".join(cells) + " |")
    lines += _returned_markdown(data)
    lines += ["", f"![condition number and calibration error against departure]({figure})", ""]
    return "\n".join(lines)


def run_critical(out_dir: Path, seed: int, quick: bool) -> dict[str, Any]:
    """Run the stage: ``critical.json`` and ``critical_motions.png`` into ``out_dir``; returns
    ``{"findings": [B6], "markdown": str}`` with figure paths relative to ``out_dir``."""
    out_dir = Path(out_dir)
    data = critical_data(seed, quick)
    write_json_atomic(out_dir / "critical.json", data)
    figure = "critical_motions.png"
    plot_critical(data, out_dir / figure)
    finding = critical_finding(data, [figure])
    return {"findings": [finding], "markdown": critical_markdown(data, finding, figure)}


def critical_section(folder: Path, seed: int, quick: bool) -> dict[str, Any]:
    """:func:`run_critical` for the audit report: figure paths prefixed by the folder's name
    (the report's README sits beside it), and ``c14_note``, the sentence C14's summary cites."""
    result = run_critical(folder, seed, quick)
    prefix = Path(folder).name
    finding = result["findings"][0]
    markdown = result["markdown"]
    for name in finding["figures"]:
        markdown = markdown.replace(f"]({name})", f"]({prefix}/{name})")
    markdown = markdown.replace("`critical/critical.json`", f"`{prefix}/critical.json`")
    finding["figures"] = [f"{prefix}/{name}" for name in finding["figures"]]
    finding["claim"] = finding["statement"]
    always = finding["evidence"]["always_critical"]
    note = (
        f"; at critical motions (B6, {finding['verdict']}) Kruppa is critical for"
        f" {', '.join(always['kruppa'])} and the rank-3 dual quadric only for"
        f" {', '.join(always['quadric_rank3'])}"
    )
    return {"findings": [finding], "markdown": markdown, "c14_note": note}
