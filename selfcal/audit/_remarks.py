"""The number of images and the paper's remarks: claims C5 (section 5 (3)) and C6-C8 (remarks 1-3).

C5: from 3 to 6 images both condition numbers fall, most from 3 to 4. C6 (remark 1): the size of
the translation affects the quadric condition number, not the Kruppa one. C7 (remark 2): both
depend on the rotation angle. C8 (remark 3): row normalisation lowers the condition number.

Every cell is decided by a test of :mod:`selfcal.audit._decisions` and the cells make the
verdict by its one table. "No effect" (C6's Kruppa half) is shown only by an equivalence test
against :data:`MATERIAL_CHANGE`; "depends on the angle" (C7) is measured between the sweep's end
points, fixed before the data are seen, against the factor :data:`DEPENDENCE_FACTOR`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import stats

from selfcal._validation import EPS
from selfcal.audit._config import KINDS, AuditConfig
from selfcal.audit._decisions import (
    decision_every_trial,
    decision_from_effect,
    decision_from_subtests,
    tally,
    verdict_from_decisions,
)
from selfcal.audit._finding import Finding, fmt_g, fmt_interval, fmt_pct, fmt_rate
from selfcal.audit._intervals import (
    CONFIDENCE,
    FAMILY_LEVEL,
    MEDIAN_RESAMPLES,
    bootstrap_indices,
    bootstrap_interval,
    failure_upper_bound,
    holm_adjusted,
    median_rows,
    percentile_bounds,
)
from selfcal.audit._resampling import resampled_medians
from selfcal.audit._sweeps import (
    Setting,
    at_rounding_level,
    run_point,
    run_points,
)

__all__ = [
    "claim_C5",
    "claim_C6",
    "claim_C7",
    "claim_C8",
    "MATERIAL_CHANGE",
    "DEPENDENCE_FACTOR",
    "DEPENDENCE_P",
    "INVARIANCE_FACTOR",
]


#: A relative change of a condition number above 50 % is called an effect ("affects the
#: condition number"), one below it none (the margin of the equivalence test); the measured
#: changes are either at rounding level or far above this.
MATERIAL_CHANGE = 0.5

#: "Depends on the angle": the medians at the sweep's end points differ by more than this
#: factor (the margin of the effect test on the log ratio) ...
DEPENDENCE_FACTOR = 2.0
#: ... beside the omnibus Kruskal-Wallis test over every angle, reported at this level (Holm
#: across the cells).
DEPENDENCE_P = 1e-3

#: Invariance under a change that leaves the row-normalised matrix mathematically the same: the
#: rows agree to a few ulps, a perturbation of relative size delta moves kappa by about
#: kappa * delta / sigma_min-relative, i.e. |d kappa| / kappa <= INVARIANCE_FACTOR * kappa * eps.
INVARIANCE_FACTOR = 64.0


# ------------------------------------------------------------------------ number of images
def _fall_intervals(values: list[Any], idx: Any) -> dict[str, Any]:
    """Paired bootstrap intervals of the falls med(n) / med(n+1) and of the first fall over
    each later one; the motions of image k are the same for every n, so trials pair.

    The "every" test of :mod:`selfcal.audit._decisions`: "shown" when every interval (level
    :data:`CONFIDENCE`) lies on the claim's side (an intersection of tests, no correction);
    "refuted" when some interval lies on the other side at the Bonferroni level across the
    cell's comparisons; "tie" otherwise. A comparison with an undefined resample is a tie.
    """
    with np.errstate(all="ignore"):
        log_med = np.log(resampled_medians(np.stack([np.asarray(v) for v in values], axis=1), idx).T)
        falls = log_med[:-1] - log_med[1:]  # (steps, resamples), > 0: a fall
        firsts = falls[0] - falls[1:]  # > 0: the first fall is the biggest
    comparisons = np.concatenate([falls, firsts])
    m = comparisons.shape[0]
    finite = np.all(np.isfinite(comparisons), axis=1)
    raw = np.array([percentile_bounds(row, CONFIDENCE) for row in comparisons])
    strict = np.array([percentile_bounds(row, 1 - FAMILY_LEVEL / m) for row in comparisons])

    def sides(bounds: Any) -> list[str]:
        return [
            "tie" if not ok else ("above" if lo > 0 else ("below" if hi < 0 else "tie"))
            for (lo, hi), ok in zip(bounds, finite, strict=True)
        ]

    decision = decision_from_subtests(sides(raw), sides(strict), "above")
    steps = falls.shape[0]
    return {
        "fall_ratio_interval": np.exp(raw[:steps]).tolist(),
        "first_over_later_fall_interval": np.exp(raw[steps:]).tolist(),
        "decision": decision,
    }


def claim_C5(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    grid = [
        Setting("default", "paper setting / natural reading", {}),
        Setting("translation scale", "0.01", {"translation_scale": 1e-2}),
        Setting("translation scale", "100", {"translation_scale": 1e2}),
        Setting("Kruppa pairs", "all pairs (i, j)", {"pairs": "all"}),
    ]
    cells = []
    raw: dict[str, dict[str, Any]] = {}
    idx = bootstrap_indices(cfg.seed, "C5-bootstrap", cfg.trials, MEDIAN_RESAMPLES)
    counts = list(cfg.image_counts)
    every = run_points(
        [run_point(cfg, "C5", setting, n_images=n) for setting in grid for n in counts]
    )
    for g, setting in enumerate(grid):
        results = dict(zip(counts, every[g * len(counts) : (g + 1) * len(counts)], strict=True))
        for method in ("kruppa", "quadric"):
            for kind in KINDS:
                med = np.array(
                    [np.median(results[n][f"{method}_{kind}"]) for n in cfg.image_counts]
                )
                rounding = max(
                    at_rounding_level(results[n][f"{method}_{kind}"]) for n in cfg.image_counts
                )
                falls = med[:-1] / med[1:]
                decreasing = bool(np.all(falls > 1))
                biggest_first = bool(np.argmax(falls) == 0)
                flattening = bool(falls[-1] < falls[0])
                resolved = _fall_intervals(
                    [results[n][f"{method}_{kind}"] for n in cfg.image_counts], idx
                )
                cells.append(
                    {
                        "setting": setting.to_json(),
                        "method": method,
                        "kind": kind,
                        "image_counts": list(cfg.image_counts),
                        "median": med.tolist(),
                        "fall_ratio": falls.tolist(),
                        "decreasing": decreasing,
                        "biggest_fall_3_to_4": biggest_first,
                        "flattening": flattening,
                        "holds": decreasing and biggest_first and flattening,
                        **resolved,
                        "meaningful": rounding < 0.5,
                    }
                )
                if setting.is_default:
                    raw[f"C5_{method}_{kind}"] = {
                        "trial": np.arange(cfg.trials),
                        **{f"n{n}": results[n][f"{method}_{kind}"] for n in cfg.image_counts},
                    }
    meaningful = [c for c in cells if c["meaningful"]]
    verdict = verdict_from_decisions(c["decision"] for c in meaningful)
    default = [c for c in cells if c["setting"]["factor"] == "default" and c["meaningful"]]
    parts = [
        f"{c['method']} {c['kind']}: medians "
        + " > ".join(fmt_g(v) for v in c["median"])
        + f" ({'monotone' if c['decreasing'] else 'not monotone'},"
        f" biggest fall {'3->4' if c['biggest_fall_3_to_4'] else 'elsewhere'}; falls x"
        + ", x".join(
            f"{fmt_g(f)} [{fmt_g(lo)}, {fmt_g(hi)}]"
            for f, (lo, hi) in zip(c["fall_ratio"], c["fall_ratio_interval"], strict=True)
        )
        + f": {c['decision']})"
        for c in default
    ]
    decided = tally(c["decision"] for c in meaningful)
    summary = (
        f"monotone fall with the biggest step 3->4 and a flattening tail is shown (every"
        f" {fmt_pct(CONFIDENCE)} paired bootstrap interval of the median ratios on the claim's"
        f" side) in {decided['shown']}, refuted (an interval on the other side at the cell's"
        f" Bonferroni level) in {decided['refuted']} and a tie in {decided['tie']} of"
        f" {len(meaningful)} meaningful cells (point estimates: holds in"
        f" {sum(c['holds'] for c in meaningful)}); at the paper's setting " + "; ".join(parts)
    )
    first = default[0] if default else None
    deciding = {
        "text": (
            f"Paper's setting: the fall is shown with intervals in"
            f" {sum(c['decision'] == 'shown' for c in default)} of {len(default)} meaningful"
            f" (method, kind) cells and refuted in {sum(c['decision'] == 'refuted' for c in default)}."
        ),
        "decisions": decided,
        "example": {k: first[k] for k in ("method", "kind", "fall_ratio", "fall_ratio_interval")}
        if first
        else None,
    }
    return Finding(
        "C5",
        "3 to 6 images: both condition numbers fall, most from 3 to 4",
        "",
        verdict,
        summary,
        {"cells": cells, "decisions": decided, "deciding": deciding},
        raw,
    )


# ----------------------------------------------------------------------- translation size
def claim_C6(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    scales = sorted(set(cfg.translation_scales) | {1.0})
    points = [run_point(cfg, "C6", None, translation_scale=s) for s in scales]
    results = dict(zip(scales, run_points(points), strict=True))
    base = results[1.0]
    idx = bootstrap_indices(cfg.seed, "C6-bootstrap", cfg.trials, MEDIAN_RESAMPLES)
    cells: list[dict[str, Any]] = []
    raw: dict[str, dict[str, Any]] = {"C6_median_vs_translation": {"translation_scale": scales}}
    for method in ("kruppa", "quadric"):
        for kind in KINDS:
            ref = base[f"{method}_{kind}"]
            dev = np.max([np.abs(results[s][f"{method}_{kind}"] / ref - 1) for s in scales], axis=0)
            tolerance = INVARIANCE_FACTOR * ref * EPS
            rounding = max(at_rounding_level(results[s][f"{method}_{kind}"]) for s in scales)
            invariant = int(np.sum(dev <= tolerance))
            cells.append(
                {
                    "method": method,
                    "kind": kind,
                    "trials_invariant": invariant,
                    "trials": int(ref.size),
                    "failure_upper_bound": failure_upper_bound(
                        int(ref.size) - invariant, int(ref.size)
                    ),
                    "median_max_relative_change": float(np.median(dev)),
                    "median_max_relative_change_interval": list(
                        bootstrap_interval(dev, median_rows, idx)[1:]
                    ),
                    "max_relative_change": float(np.max(dev)),
                    "meaningful": rounding < 0.5,
                }
            )
            raw["C6_median_vs_translation"][f"{method}_{kind}"] = [
                float(np.median(results[s][f"{method}_{kind}"])) for s in scales
            ]
    meaningful = [c for c in cells if c["meaningful"]]
    kruppa = [c for c in meaningful if c["method"] == "kruppa"]
    quadric = [c for c in meaningful if c["method"] == "quadric"]
    # Kruppa: "no effect" (the median change's interval below the margin, TOST); the quadric:
    # "effect" (its interval above the margin); each against MATERIAL_CHANGE
    for c in cells:
        low, high = c["median_max_relative_change_interval"]
        c["claim"] = "no effect" if c["method"] == "kruppa" else "effect"
        c["decision"] = (
            decision_from_effect(low, high, MATERIAL_CHANGE, c["claim"]) if c["meaningful"] else None
        )
    counts = tally(c["decision"] for c in meaningful)
    verdict = verdict_from_decisions(c["decision"] for c in meaningful)
    summary = (
        f"translation scale {fmt_g(scales[0])} to {fmt_g(scales[-1])}: Kruppa "
        + ", ".join(
            f"{c['kind']} invariant in {c['trials_invariant']}/{c['trials']} trials"
            f" (failure rate < {fmt_rate(c['failure_upper_bound'])} at {fmt_pct(CONFIDENCE)};"
            f" max change {fmt_g(c['max_relative_change'])}; median change 95 % CI"
            f" {fmt_g(c['median_max_relative_change_interval'][0])} to"
            f" {fmt_g(c['median_max_relative_change_interval'][1])} against the margin"
            f" {fmt_pct(MATERIAL_CHANGE)}: {c['decision']})"
            for c in kruppa
        )
        + "; quadric "
        + ", ".join(
            f"{c['kind']} median max change x{fmt_g(1 + c['median_max_relative_change'])}"
            f" ({fmt_interval([1 + v for v in c['median_max_relative_change_interval']])}"
            f" against x{fmt_g(1 + MATERIAL_CHANGE)}: {c['decision']})"
            for c in quadric
        )
        + f"; equivalence (no effect) and effect both against the margin {fmt_pct(MATERIAL_CHANGE)}"
    )
    return Finding(
        "C6",
        "Translation size: no effect on Kruppa, an effect on the quadric",
        "",
        verdict,
        summary,
        {
            "scales": scales,
            "cells": cells,
            "invariance_factor": INVARIANCE_FACTOR,
            "margin": MATERIAL_CHANGE,
            "decisions": counts,
            "deciding": {
                "text": (
                    "Kruppa invariant in "
                    + ", ".join(f"{c['trials_invariant']}/{c['trials']} ({c['kind']})" for c in kruppa)
                    + f" trials, no effect by equivalence within the {fmt_pct(MATERIAL_CHANGE)} margin;"
                    " quadric median change at least x"
                    + fmt_g(
                        min(
                            (1 + c["median_max_relative_change_interval"][0] for c in quadric),
                            default=float("nan"),
                        )
                    )
                    + " (lower 95 % bound)."
                ),
            },
        },
        raw,
    )


# --------------------------------------------------------------------------- rotation angle
def claim_C7(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    """Dependence on the rotation angle, per (method, kind): the paired ratio of the medians at
    the sweep's end points (its first and last angle at which the kind is not at rounding
    level: a rule fixed before the data, not the angles of the largest and smallest median),
    decided against the factor :data:`DEPENDENCE_FACTOR` by the effect test; the omnibus
    Kruskal-Wallis test over every such angle (Holm across the cells) is reported beside it."""
    angles = list(cfg.angle_grid_deg)
    points = [run_point(cfg, "C7", None, angle_range=(np.radians(a), np.radians(a))) for a in angles]
    results = dict(zip(angles, run_points(points), strict=True))
    idx = bootstrap_indices(cfg.seed, "C7-bootstrap", cfg.trials, MEDIAN_RESAMPLES)
    margin = float(np.log(DEPENDENCE_FACTOR))
    cells = []
    raw: dict[str, dict[str, Any]] = {"C7_vs_angle": {"angle_deg": angles}}
    for method in ("kruppa", "quadric"):
        for kind in KINDS:
            groups = [results[a][f"{method}_{kind}"] for a in angles]
            med = np.array([np.median(g) for g in groups])
            q1 = [float(np.quantile(g, 0.25)) for g in groups]
            q3 = [float(np.quantile(g, 0.75)) for g in groups]
            # an angle at which most trials are at rounding level is a degenerate motion
            # (rank loss), reported as such and left out of the dependence test
            ok = [at_rounding_level(g) < 0.5 for g in groups]
            kept = [a for a, keep in zip(angles, ok, strict=True) if keep]
            cell: dict[str, Any] = {
                "method": method,
                "kind": kind,
                "median": med.tolist(),
                "degenerate_angles_deg": [a for a, keep in zip(angles, ok, strict=True) if not keep],
                "meaningful": len(kept) >= 2,
                "end_points_deg": None,
                "end_point_ratio": None,
                "end_point_ratio_interval": None,
                "kruskal_p": 1.0,
                "decision": None,
            }
            if len(kept) >= 2:
                first, last = results[kept[0]][f"{method}_{kind}"], results[kept[-1]][f"{method}_{kind}"]
                # paired over the trials: every angle sees the same axes and translations
                with np.errstate(all="ignore"):
                    medians = resampled_medians(np.stack([first, last], axis=1), idx)
                    logs = np.log(medians[:, 1] / medians[:, 0])
                lo, hi = percentile_bounds(logs, CONFIDENCE)
                estimate = float(np.log(np.median(last) / np.median(first)))
                cell.update(
                    end_points_deg=[kept[0], kept[-1]],
                    end_point_ratio=float(np.exp(estimate)),
                    end_point_ratio_interval=[float(np.exp(lo)), float(np.exp(hi))],
                    kruskal_p=float(stats.kruskal(*[results[a][f"{method}_{kind}"] for a in kept]).pvalue),
                    decision=decision_from_effect(lo, hi, margin, "effect"),
                )
            cells.append(cell)
            raw["C7_vs_angle"][f"{method}_{kind}_median"] = med.tolist()
            raw["C7_vs_angle"][f"{method}_{kind}_q1"] = q1
            raw["C7_vs_angle"][f"{method}_{kind}_q3"] = q3
    meaningful = [c for c in cells if c["meaningful"]]
    adjusted = holm_adjusted([c["kruskal_p"] for c in meaningful])
    for c, q in zip(meaningful, adjusted, strict=True):
        c["kruskal_p_holm"] = q
    verdict = verdict_from_decisions(c["decision"] for c in meaningful)
    counts = tally(c["decision"] for c in meaningful)

    def ratio(c: dict[str, Any]) -> str:
        lo, hi = c["end_point_ratio_interval"]
        a, b = c["end_points_deg"]
        return f"x{fmt_g(c['end_point_ratio'])} [{fmt_g(lo)}, {fmt_g(hi)}] from {fmt_g(a)} to {fmt_g(b)} deg"

    summary = (
        f"angle {fmt_g(angles[0])} to {fmt_g(angles[-1])} deg, median at the sweep's last angle over"
        f" its first (fixed before the data; paired {fmt_pct(CONFIDENCE)} bootstrap), an effect"
        f" when beyond x{fmt_g(DEPENDENCE_FACTOR)} either way, none when within: "
        + "; ".join(
            f"{c['method']} {c['kind']} {ratio(c)} ({c['decision']}; Kruskal-Wallis over every"
            f" angle p = {c['kruskal_p']:.2g}, Holm {c['kruskal_p_holm']:.2g})"
            + (f", rank loss at {c['degenerate_angles_deg']} deg" if c["degenerate_angles_deg"] else "")
            for c in meaningful
        )
    )
    return Finding(
        "C7",
        "Both condition numbers depend on the rotation angle",
        "",
        verdict,
        summary,
        {
            "angles_deg": angles,
            "cells": cells,
            "dependence_factor": DEPENDENCE_FACTOR,
            "dependence_p": DEPENDENCE_P,
            "decisions": counts,
            "deciding": {
                "text": "; ".join(
                    f"{c['method']} {c['kind']} x{fmt_g(c['end_point_ratio'])}"
                    f" [{fmt_g(c['end_point_ratio_interval'][0])},"
                    f" {fmt_g(c['end_point_ratio_interval'][1])}]: {c['decision']}"
                    for c in meaningful
                )
                + f" (end points; margin x{fmt_g(DEPENDENCE_FACTOR)}).",
            },
        },
        raw,
    )


# ----------------------------------------------------------------------- row normalisation
def claim_C8(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    cells = []
    raw: dict[str, dict[str, Any]] = {}
    noises = (0.0, 0.5)
    every = run_points(
        [
            run_point(cfg, "C8", None, scale_noise=noise, **({} if on else {"normalize": False}))
            for noise in noises
            for on in (True, False)
        ]
    )
    for i, noise in enumerate(noises):
        on, off = every[2 * i], every[2 * i + 1]
        for method in ("kruppa", "quadric"):
            for kind in KINDS:
                a, b = on[f"{method}_{kind}"], off[f"{method}_{kind}"]
                lower = int(np.sum(a < b))
                cells.append(
                    {
                        "scale_noise": noise,
                        "method": method,
                        "kind": kind,
                        "trials_lower": lower,
                        "trials": int(a.size),
                        "failure_upper_bound": failure_upper_bound(
                            int(a.size) - lower, int(a.size)
                        ),
                        "median_ratio_normalised_over_raw": float(np.median(a / b)),
                        "holds": lower == a.size,
                        "decision": decision_every_trial(lower, int(np.sum(a > b)), int(a.size)),
                        "meaningful": max(at_rounding_level(a), at_rounding_level(b)) < 0.5,
                    }
                )
                raw.setdefault(f"C8_noise{noise:g}", {"trial": np.arange(cfg.trials)})
                raw[f"C8_noise{noise:g}"][f"{method}_{kind}_normalised"] = a
                raw[f"C8_noise{noise:g}"][f"{method}_{kind}_raw"] = b
    meaningful = [c for c in cells if c["meaningful"]]
    verdict = verdict_from_decisions(c["decision"] for c in meaningful)
    summary = "row normalisation lowers cond in " + "; ".join(
        f"{c['method']} {c['kind']} (noise {c['scale_noise']:g}): {c['trials_lower']}/{c['trials']}"
        f" trials (failure rate < {fmt_rate(c['failure_upper_bound'])}), median ratio {fmt_g(c['median_ratio_normalised_over_raw'])}"
        for c in meaningful
    )
    return Finding(
        "C8",
        "Row normalisation lowers the condition number",
        "",
        verdict,
        summary,
        {
            "cells": cells,
            "decisions": tally(c["decision"] for c in meaningful),
            "deciding": {
                "text": (
                    f"Normalised rows give the lower condition number in"
                    f" {sum(c['trials_lower'] for c in meaningful)} of"
                    f" {sum(c['trials'] for c in meaningful)} (cell, trial) pairs; each"
                    f" {cfg.trials}/{cfg.trials} cell bounds the failure rate below"
                    f" {fmt_rate(failure_upper_bound(0, cfg.trials))}."
                ),
            },
        },
        raw,
    )
