"""From the experiments' data to the B findings (verdicts, summaries, evidence). No plotting.

Every finding's cells are decided by a test of :mod:`selfcal.audit._decisions` and combined by
its one table. A trial without an estimate is the largest error (+inf) in every comparison, and
each cell reports its failures with a Wilson interval beside its error statistic. The same
geometries serve every noise level, so statistics pooled over the levels resample geometries.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from selfcal._linalg import CONDITION_KINDS
from selfcal.audit._decisions import (
    decision_exact,
    decision_from_side,
    decision_from_subtests,
    tally,
    verdict_from_decisions,
)
from selfcal.audit._intervals import CONFIDENCE as INTERVAL_CONFIDENCE
from selfcal.audit._intervals import (
    FAMILY_LEVEL,
    MEDIAN_RESAMPLES,
    bootstrap_indices,
    clustered_share_interval,
    errors_with_failures,
    failure_record,
    paired_median_difference,
    shares_differ,
    side_of_interval,
)
from selfcal.beyond._crosscheck_run import AGREEMENT_TOL
from selfcal.beyond._gauge import GAUGES
from selfcal.beyond._stats import stratified_spearman

__all__ = ["correlations", "median_difference", "method_comparison", "normalisation_effect", "crosscheck_summary",
           "gauge_summary", "clean"]

_SIDE = {"kruppa": "kruppa", "kruppa_n": "kruppa", "quadric": "quadric", "quadric_n": "quadric"}


def clean(value: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, NaN to None, +-inf to the strings "inf"/"-inf"."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return [clean(v) for v in value.tolist()]
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        if np.isnan(v):
            return None
        if np.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    return value


def _error_or_inf(data: dict[str, Any], stage: str, method: str) -> np.ndarray:
    err = data[f"err_{stage}_{method}_relative"]
    return np.where(np.isfinite(err), err, np.inf)


def correlations(runs: dict[str, dict[str, Any]], seed: int) -> dict[str, Any]:
    """Stratified Spearman rho (noise levels > 0 as strata; the bootstrap resamples geometries,
    each with its trials at every level) between each condition number and
    the calibration error of the linear step (failures rank worst), per config, method,
    source (``paper``: the paper's A and B of the exact motion; ``estimated``: the matrix whose
    null vector was taken) and kind; plus the refined error against the paper's kinds."""
    out: dict[str, Any] = {}
    for cname, data in runs.items():
        noisy = data["level"] > 0
        strata = data["level"][noisy]
        for m in data["meta"]["methods"]:
            for stage, sources in (("linear", ("paper", "estimated")), ("refined", ("paper",))):
                if f"err_{stage}_{m}_relative" not in data:
                    continue
                err = _error_or_inf(data, stage, m)[noisy]
                for source in sources:
                    for kind in CONDITION_KINDS:
                        col = (f"cond_paper_{_SIDE[m]}_{kind}" if source == "paper"
                               else f"cond_est_{m}_{kind}")
                        key = f"{cname}/{m}/{stage}/{source}/{kind}"
                        res = stratified_spearman(data[col][noisy], err, strata, seed=seed, key=key,
                                                  clusters=data["trial"][noisy])
                        out[key] = res
    return out


def b1_verdict(corr: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """Per (config, method, kind) of the paper's measure, the side of the 95 % interval of the
    rank correlation with the linear-step error: above 0 shows the statement, below 0 refutes
    it, else a tie; the cells make the verdict by the audit's one table."""
    paper = {k: v for k, v in corr.items() if "/linear/paper/" in k and v["rho"] is not None}
    decisions = {k: decision_from_side(side_of_interval(v["low"], v["high"]), "above")
                 for k, v in paper.items()}
    predicts = {k: d == "shown" for k, d in decisions.items()}
    opposite = sorted(k for k, d in decisions.items() if d == "refuted")
    n_yes = int(sum(predicts.values()))
    verdict = verdict_from_decisions(decisions.values())
    by_kind = {}
    for kind in CONDITION_KINDS:
        rows = {k: v for k, v in paper.items() if k.endswith(f"/{kind}")}
        rhos = [v["rho"] for v in rows.values()]
        by_kind[kind] = {
            "predicting": int(sum(predicts[k] for k in rows)),
            "of": len(rows),
            "rho_min": min(rhos) if rhos else None,
            "rho_max": max(rhos) if rhos else None,
        }
    est = {k: v for k, v in corr.items() if "/linear/estimated/" in k and v["rho"] is not None}
    est_yes = int(sum(v["low"] > 0 for v in est.values()))
    return verdict, {
        "decisions": tally(decisions.values()),
        "paper_measure_predicting": n_yes,
        "paper_measure_opposite": len(opposite),
        "paper_measure_opposite_cells": opposite,
        "paper_measure_rho_max": max((v["rho"] for v in paper.values()), default=None),
        "paper_measure_cells": len(predicts),
        "by_kind": by_kind,
        "estimated_measure_predicting": est_yes,
        "estimated_measure_cells": len(est),
        "rule": "a cell predicts when the 95% bootstrap CI of the stratified Spearman rho between"
        " the condition number and the linear-step error lies above 0 (geometries resampled),"
        " and shows the opposite when it lies below 0",
    }


def _median(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else None


def _order_statistic(err: np.ndarray, q: float) -> float | None:
    """The q-quantile of errors with every failure as +inf (an order statistic: no interpolation
    with an infinite error); None where it is a failure."""
    v = float(np.quantile(errors_with_failures(err), q, method="inverted_cdf"))
    return v if np.isfinite(v) else None


def per_level_summary(data: dict[str, Any]) -> dict[str, Any]:
    """Median / quartiles of the relative error (a failure, no positive-definite C, counted as
    the largest error: None where the quantile is one), the failures with their Wilson interval,
    and the failure and convergence rates per (method, stage, level)."""
    out: dict[str, Any] = {}
    for m in data["meta"]["methods"]:
        for stage in ("linear", "refined"):
            if f"err_{stage}_{m}_relative" not in data:
                continue
            for level in data["meta"]["levels"]:
                sel = data["level"] == level
                err = data[f"err_{stage}_{m}_relative"][sel]
                failed = ~(data[f"valid_{stage}_{m}"][sel].astype(bool) & np.isfinite(err))
                conv = data[f"converged_{stage}_{m}"][sel]
                out[f"{m}/{stage}/{level:g}"] = {
                    "median": _order_statistic(err, 0.5),
                    "q25": _order_statistic(err, 0.25),
                    "q75": _order_statistic(err, 0.75),
                    "q90": _order_statistic(err, 0.9),
                    "failures": failure_record(int(failed.sum()), int(failed.size)),
                    "failure_rate": float(failed.mean()),
                    "nonconvergence_rate": float(1 - conv.mean()),
                    "median_abs_fx": _order_statistic(np.abs(data[f"err_{stage}_{m}_fx"][sel]), 0.5),
                    "median_abs_u": _order_statistic(np.abs(data[f"err_{stage}_{m}_u"][sel]), 0.5),
                    "median_abs_skew": _order_statistic(np.abs(data[f"err_{stage}_{m}_skew"][sel]), 0.5),
                }
    return out


def median_difference(
    better: np.ndarray, worse: np.ndarray, seed: int, key: str
) -> dict[str, Any]:
    """``median(worse) - median(better)`` over paired trials with its paired percentile
    bootstrap interval (:data:`MEDIAN_RESAMPLES` resamples keyed by (seed, key),
    :func:`selfcal.audit._intervals.paired_median_difference`: a failure is +inf, the largest
    error) and its decision: "shown" (interval above 0: ``better`` has the lower median),
    "refuted" (below) or "tie". Infinite values are reported as None.
    """
    better = np.asarray(better, dtype=float)
    worse = np.asarray(worse, dtype=float)
    if better.shape != worse.shape or better.ndim != 1:
        raise ValueError(
            f"better, worse: expected two 1-d arrays of one length but got {better.shape}, {worse.shape}"
        )
    idx = bootstrap_indices(seed, key, better.size, MEDIAN_RESAMPLES)
    estimate, low, high = paired_median_difference(better, worse, idx, INTERVAL_CONFIDENCE)
    decision = decision_from_side(side_of_interval(low, high), "above")

    def finite(v: float) -> float | None:
        return v if np.isfinite(v) else None

    return {"difference": finite(estimate), "low": finite(low), "high": finite(high),
            "decision": decision}


def method_comparison(runs: dict[str, dict[str, Any]], seed: int) -> tuple[str, dict[str, Any]]:
    """Kruppa vs dual quadric end to end, refined errors, same coordinates (pixels / normalised).

    Per (config, coordinates, noise level > 0) cell, the quadric's median refined error minus
    Kruppa's, with its paired bootstrap interval (:func:`median_difference`, a failure the
    largest error): "shown" (Kruppa better), "refuted" (the quadric better) or a tie. The
    verdict follows the audit's one table (:func:`selfcal.audit._decisions.verdict_from_decisions`:
    confirmed, Kruppa better in every cell; refuted, the quadric better in every cell;
    conditional, each better in some; inconclusive, ties with one side or none). A cell counts
    only when both routes' refinements converged in at least :data:`MIN_CONVERGED` of its trials
    (else the evaluation cap, not the method, would decide it); excluded cells are listed. Also:
    how often the paper's per-trial comparison (cond(A) < cond(B), effective kind) names the
    method with the smaller error, pooled over levels and coordinates with an interval that
    resamples geometries (each is seen at every noise level)."""
    cells: dict[str, Any] = {}
    kruppa_wins = 0
    total = 0
    excluded: list[str] = []
    by_coords: dict[str, list[int]] = {}
    hits: dict[tuple[str, int], int] = {}
    judged: dict[tuple[str, int], int] = {}
    decisions: list[str] = []
    for cname, data in runs.items():
        summary = per_level_summary(data)
        for kr, qu in (("kruppa", "quadric"), ("kruppa_n", "quadric_n")):
            for level in data["meta"]["levels"]:
                if level == 0:
                    continue
                mk = summary[f"{kr}/refined/{level:g}"]["median"]
                mq = summary[f"{qu}/refined/{level:g}"]["median"]
                sel = data["level"] == level
                ek = _error_or_inf(data, "refined", kr)[sel]
                eq = _error_or_inf(data, "refined", qu)[sel]
                paired = float(np.mean(ek < eq))
                key = f"{cname}/{kr}-vs-{qu}/{level:g}"
                cells[key] = {
                    "kruppa_median": mk, "quadric_median": mq, "kruppa_better_share": paired,
                    "kruppa_failures": summary[f"{kr}/refined/{level:g}"]["failures"],
                    "quadric_failures": summary[f"{qu}/refined/{level:g}"]["failures"],
                }
                conv = min(float(np.mean(data[f"converged_refined_{kr}"][sel])),
                           float(np.mean(data[f"converged_refined_{qu}"][sel])))
                cells[key]["converged_share"] = conv
                if conv < MIN_CONVERGED:
                    excluded.append(key)
                else:
                    cells[key]["median_difference"] = median_difference(ek, eq, seed, f"beyond/B2/{key}")
                    decisions.append(cells[key]["median_difference"]["decision"])
                    total += 1
                    better = mk is not None and (mq is None or mk < mq)
                    kruppa_wins += int(better)
                    coords = "normalised" if kr.endswith("_n") else "pixels"
                    by_coords.setdefault(coords, [0, 0])
                    by_coords[coords][0] += int(better)
                    by_coords[coords][1] += 1
                ca = data["cond_paper_kruppa_effective"][sel]
                cb = data["cond_paper_quadric_effective"][sel]
                both = np.isfinite(ek) | np.isfinite(eq)
                agree = ((ca < cb) == (ek < eq)) & both
                for t, a, b in zip(data["trial"][sel], agree, both, strict=True):
                    hits[(cname, int(t))] = hits.get((cname, int(t)), 0) + int(a)
                    judged[(cname, int(t))] = judged.get((cname, int(t)), 0) + int(b)
    verdict = verdict_from_decisions(decisions)
    geometries = sorted(judged)
    agree_num = sum(hits.values())
    agree_den = sum(judged.values())
    record = None
    if agree_den:
        h = np.array([hits[g] for g in geometries], dtype=float)
        n = np.array([judged[g] for g in geometries], dtype=float)
        idx = bootstrap_indices(seed, "beyond/B2/paper-comparison", len(geometries), MEDIAN_RESAMPLES)
        share, low, high = clustered_share_interval(h, n, idx, INTERVAL_CONFIDENCE)
        record = {"count": agree_num, "trials": agree_den, "geometries": len(geometries),
                  "share": share, "interval": [low, high],
                  "side": side_of_interval(low - 0.5, high - 0.5)}
    return verdict, {
        "cells": cells,
        "kruppa_better_cells": kruppa_wins,
        "decisions": tally(decisions),
        "cells_compared": total,
        "cells_excluded_unconverged": excluded,
        "kruppa_better_by_coordinates": {k: {"kruppa_better": v[0], "of": v[1]} for k, v in by_coords.items()},
        "min_converged": MIN_CONVERGED,
        "median_resamples": MEDIAN_RESAMPLES,
        "paper_comparison_names_winner": agree_num / agree_den if agree_den else None,
        # its interval resamples geometries (cluster bootstrap), and its side of 1/2 (a tie:
        # no better than a coin)
        "paper_comparison_record": record,
        "trials_compared": agree_den,
    }


#: Share of trials whose refinement must have converged for a (rig, coordinates, level) cell to
#: enter the method comparison.
MIN_CONVERGED = 0.9


def normalisation_effect(runs: dict[str, dict[str, Any]], seed: int) -> tuple[str, dict[str, Any]]:
    """Pollefeys' normalisation: median refined error and failures, pixel vs normalised, per
    (config, method family, level > 0). Per cell the pixel route's median refined error minus
    the normalised route's, with its paired bootstrap interval (:func:`median_difference`: the
    same trials in both coordinates, a failure the largest error); the verdict follows the
    audit's one table (confirmed: normalised better in every cell)."""
    cells: dict[str, Any] = {}
    better = 0
    total = 0
    decisions: list[str] = []
    for cname, data in runs.items():
        summary = per_level_summary(data)
        for fam in ("kruppa", "quadric"):
            for level in data["meta"]["levels"]:
                if level == 0:
                    continue
                for stage in ("linear", "refined"):
                    p = summary[f"{fam}/{stage}/{level:g}"]
                    n = summary[f"{fam}_n/{stage}/{level:g}"]
                    key = f"{cname}/{fam}/{stage}/{level:g}"
                    cells[key] = {
                        "pixels_median": p["median"], "normalised_median": n["median"],
                        "pixels_failures": p["failures"], "normalised_failures": n["failures"],
                        "pixels_nonconvergence": p["nonconvergence_rate"],
                        "normalised_nonconvergence": n["nonconvergence_rate"],
                    }
                    if stage == "refined":
                        sel = data["level"] == level
                        diff = median_difference(
                            _error_or_inf(data, stage, f"{fam}_n")[sel],
                            _error_or_inf(data, stage, fam)[sel], seed, f"beyond/B5/{key}",
                        )
                        cells[key]["median_difference"] = diff
                        decisions.append(diff["decision"])
                        total += 1
                        better += int(n["median"] is not None
                                      and (p["median"] is None or n["median"] < p["median"]))
    verdict = verdict_from_decisions(decisions)
    return verdict, {"cells": cells, "normalised_better_cells": better, "cells_compared": total,
                     "decisions": tally(decisions), "median_resamples": MEDIAN_RESAMPLES}


def gauge_summary(table: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """B3, "the comparison is intrinsic", per (kind, scales) cell over every gauge (the "every"
    test of :mod:`selfcal.audit._decisions`): a gauge under which both methods' measures are
    invariant shows it for that gauge; a gauge that moves the share of trials with
    cond(B) > cond(A) (the Wilson intervals of its smallest and largest option disjoint, at
    the raw level, and at the Bonferroni level across the cell's gauges to refute) refutes it;
    anything else is a tie. The cells make the verdict by the audit's one table. Flips (two
    options on opposite sides of 1/2) are listed as the strongest moves."""
    flips = [f"{k}@{g}" for k, row in table["share"].items() for g, c in row.items() if c["flips"]]
    per_method = {
        method: {
            gauge: all(row[gauge]["invariant"] for m, row in table["cells"].items()
                       if m.startswith(method + "/"))
            for gauge in GAUGES
        }
        for method in ("kruppa", "quadric")
    }
    strict = 1 - FAMILY_LEVEL / len(GAUGES)
    cells: dict[str, Any] = {}
    for key, row in table["share"].items():
        raw, corrected, moves = [], [], []
        for gauge in GAUGES:
            c = row[gauge]
            counts = c["count_by_option"]
            low = min(counts, key=lambda o: (counts[o], o))
            high = max(counts, key=lambda o: (counts[o], o))
            a, b = (counts[low], c["trials"]), (counts[high], c["trials"])
            invariant = all(table["cells"][f"{m}/{key}"][gauge]["invariant"] for m in ("kruppa", "quadric"))
            side = "above" if invariant else ("below" if shares_differ(a, b) else "tie")
            raw.append(side)
            corrected.append("below" if side == "below" and shares_differ(a, b, strict) else
                             ("above" if side == "above" else "tie"))
            if side == "below":
                moves.append(gauge)
        cells[key] = {"sides": dict(zip(GAUGES, raw, strict=True)),
                      "corrected_sides": dict(zip(GAUGES, corrected, strict=True)),
                      "moved_by": moves,
                      "decision": decision_from_subtests(raw, corrected, "above")}
    decisions = [c["decision"] for c in cells.values()]
    verdict = verdict_from_decisions(decisions)
    return verdict, {"invariant_under": per_method, "flips": flips, "comparison_cells": cells,
                     "decisions": tally(decisions), "cells_judged": len(decisions),
                     "share": table["share"], "cells": table["cells"]}


def crosscheck_summary(cross: dict[str, Any], runs: dict[str, dict[str, Any]],
                       exact_run: dict[str, Any] | None) -> tuple[str, dict[str, Any]]:
    """OpenCV vs ours (F) and PoseLib vs ours (focal). confirmed: at zero noise PoseLib's and
    our focal lengths agree within AGREEMENT_TOL on every trial, and OpenCV's F equals ours on
    the same float32-rounded points to within 1e-9 (see the evidence for the measured
    distances) on every trial; refuted otherwise."""
    rows = cross["rows"]
    f_true = cross["f_true"]
    by_source: dict[str, Any] = {}
    for source in sorted({r["source"] for r in rows}, key=lambda s: (s != "exact", s)):
        rs = [r for r in rows if r["source"] == source]
        ours = np.array([r["f_selfcal"] if r["ok_selfcal"] else np.nan for r in rs])
        pl = np.sqrt(np.array([r["f_poselib_1"] * r["f_poselib_2"] for r in rs]))
        both = np.isfinite(ours) & np.isfinite(pl)
        diff = np.abs(ours - pl)[both] / pl[both]
        entry = {
            "trials": len(rs),
            "both_finite": int(both.sum()),
            "selfcal_failures": int(np.sum(~np.isfinite(ours))),
            "poselib_failures": int(np.sum(~np.isfinite(pl))),
            "max_rel_difference": float(diff.max()) if diff.size else None,
            "median_rel_difference": float(np.median(diff)) if diff.size else None,
            "median_rel_error_selfcal": _median(np.abs(ours - f_true) / f_true),
            "median_rel_error_poselib": _median(np.abs(pl - f_true) / f_true),
        }
        if source == "exact":
            kappa = np.array([r["kappa"] for r in rs], dtype=float)
            entry["kappa_median"] = _median(kappa)
            entry["kappa_max"] = float(np.nanmax(kappa)) if np.isfinite(kappa).any() else None
        by_source[source] = entry
    F_checks = {}
    for cname, data in runs.items():
        for level in data["meta"]["levels"]:
            sel = data["level"] == level
            F_checks[f"{cname}/{level:g}"] = {
                "max_opencv_vs_ours": float(np.max(data["F_opencv_vs_ours"][sel])),
                "median_opencv_vs_ours": float(np.median(data["F_opencv_vs_ours"][sel])),
                "max_opencv_vs_ours_float32_input": float(
                    np.max(data["F_opencv_vs_ours_float32"][sel])),
                "median_F_error": float(np.median(data["F_error"][sel])),
            }
    exact = by_source["exact"]
    f32_max = max(v["max_opencv_vs_ours_float32_input"] for v in F_checks.values())
    ok = (exact["both_finite"] == exact["trials"] and exact["max_rel_difference"] is not None
          and exact["max_rel_difference"] <= AGREEMENT_TOL and f32_max <= F32_AGREEMENT)
    zero = {}
    if exact_run is not None:
        for m in exact_run["meta"]["methods"]:
            e = exact_run[f"err_refined_{m}_relative"]
            zero[m] = {"max_rel_error": float(np.max(e)) if np.all(np.isfinite(e)) else None,
                       "failures": int(np.sum(~np.isfinite(e)))}
    decision = decision_exact(bool(ok))
    return verdict_from_decisions([decision]), {
        "decisions": tally([decision]),
        "poselib": by_source, "fundamental": F_checks, "agreement_tol": AGREEMENT_TOL,
        "float32_agreement_tol": F32_AGREEMENT, "zero_noise_with_our_eight_point": zero,
    }


#: OpenCV's eight-point rounds its input to float32 and solves the normal equations; on the
#: same float32-rounded points our SVD eight-point agrees with it to the normal equations'
#: accuracy, ~ eps * kappa^2 with kappa ~ 1e2..1e3 for Hartley-normalised data (measured
#: median 6e-17, max 6e-14); 1e-9 still flags any difference of algorithm or convention.
F32_AGREEMENT = 1e-9
