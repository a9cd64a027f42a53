"""From the experiments' data to the B findings (verdicts, summaries, evidence). No plotting."""

from __future__ import annotations

from typing import Any

import numpy as np

from selfcal._linalg import CONDITION_KINDS
from selfcal.audit._intervals import CONFIDENCE as INTERVAL_CONFIDENCE
from selfcal.audit._intervals import (
    MEDIAN_RESAMPLES,
    bootstrap_indices,
    share_record,
    side_of_interval,
    verdict_from_decisions,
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
    """Stratified Spearman rho (noise levels > 0 as strata) between each condition number and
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
                        res = stratified_spearman(data[col][noisy], err, strata, seed=seed, key=key)
                        out[key] = res
    return out


def b1_verdict(corr: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """confirmed: every (config, method, kind) of the paper's measure has a rank correlation
    with the linear-step error whose CI lies above 0; refuted: none has; conditional otherwise."""
    paper = {k: v for k, v in corr.items() if "/linear/paper/" in k and v["rho"] is not None}
    predicts = {k: v["low"] > 0 for k, v in paper.items()}
    opposite = sorted(k for k, v in paper.items() if v["high"] < 0)
    n_yes = int(sum(predicts.values()))
    if n_yes == len(predicts) and n_yes > 0:
        verdict = "confirmed"
    elif n_yes == 0:
        verdict = "refuted"
    else:
        verdict = "conditional"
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
        "paper_measure_predicting": n_yes,
        "paper_measure_opposite": len(opposite),
        "paper_measure_opposite_cells": opposite,
        "paper_measure_rho_max": max((v["rho"] for v in paper.values()), default=None),
        "paper_measure_cells": len(predicts),
        "by_kind": by_kind,
        "estimated_measure_predicting": est_yes,
        "estimated_measure_cells": len(est),
        "rule": "a cell predicts when the 95% bootstrap CI of the stratified Spearman rho between"
        " the condition number and the linear-step error lies above 0",
    }


def _median(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else None


def per_level_summary(data: dict[str, Any]) -> dict[str, Any]:
    """Median / quartiles of the relative error and the failure and convergence rates per
    (method, stage, level)."""
    out: dict[str, Any] = {}
    for m in data["meta"]["methods"]:
        for stage in ("linear", "refined"):
            if f"err_{stage}_{m}_relative" not in data:
                continue
            for level in data["meta"]["levels"]:
                sel = data["level"] == level
                err = data[f"err_{stage}_{m}_relative"][sel]
                valid = data[f"valid_{stage}_{m}"][sel]
                conv = data[f"converged_{stage}_{m}"][sel]
                fin = err[np.isfinite(err)]
                out[f"{m}/{stage}/{level:g}"] = {
                    "median": _median(err),
                    "q25": float(np.quantile(fin, 0.25)) if fin.size else None,
                    "q75": float(np.quantile(fin, 0.75)) if fin.size else None,
                    "q90": float(np.quantile(fin, 0.9)) if fin.size else None,
                    "failure_rate": float(1 - valid.mean()),
                    "nonconvergence_rate": float(1 - conv.mean()),
                    "median_abs_fx": _median(np.abs(data[f"err_{stage}_{m}_fx"][sel])),
                    "median_abs_u": _median(np.abs(data[f"err_{stage}_{m}_u"][sel])),
                    "median_abs_skew": _median(np.abs(data[f"err_{stage}_{m}_skew"][sel])),
                }
    return out


def _median_rows(x: np.ndarray) -> np.ndarray:
    """Median over the last axis; a failed trial (+inf) counts as the largest error."""
    return np.asarray(np.median(x, axis=-1), dtype=float)


def median_difference(
    better: np.ndarray, worse: np.ndarray, seed: int, key: str
) -> dict[str, Any]:
    """``median(worse) - median(better)`` over paired trials with its paired percentile
    bootstrap interval (:data:`MEDIAN_RESAMPLES` resamples keyed by (seed, key)) and its side of
    0: "shown" (interval above 0: ``better`` has the lower median), "refuted" (below) or "tie".

    A failed trial is +inf; a resample in which one route's median is +inf and the other's is
    not has an infinite difference of that sign (the percentiles are taken as sample values, so
    they may be infinite and are reported as None), one in which both are +inf has none.
    """
    better = np.asarray(better, dtype=float)
    worse = np.asarray(worse, dtype=float)
    if better.shape != worse.shape or better.ndim != 1:
        raise ValueError(
            f"better, worse: expected two 1-d arrays of one length but got {better.shape}, {worse.shape}"
        )
    idx = bootstrap_indices(seed, key, better.size, MEDIAN_RESAMPLES)
    with np.errstate(invalid="ignore"):
        estimate = float(_median_rows(worse[None])[0] - _median_rows(better[None])[0])
        d = _median_rows(worse[idx]) - _median_rows(better[idx])
    d = d[~np.isnan(d)]
    if d.size == 0:
        low, high = -np.inf, np.inf
    else:
        alpha = 1 - INTERVAL_CONFIDENCE
        low, high = (float(q) for q in np.quantile(d, [alpha / 2, 1 - alpha / 2], method="inverted_cdf"))
    decision = {"above": "shown", "below": "refuted", "tie": "tie"}[side_of_interval(low, high)]

    def finite(v: float) -> float | None:
        return v if np.isfinite(v) else None

    return {"difference": finite(estimate), "low": finite(low), "high": finite(high),
            "decision": decision}


def method_comparison(runs: dict[str, dict[str, Any]], seed: int) -> tuple[str, dict[str, Any]]:
    """Kruppa vs dual quadric end to end, refined errors, same coordinates (pixels / normalised).

    Per (config, coordinates, noise level > 0) cell, the quadric's median refined error minus
    Kruppa's, with its paired bootstrap interval (:func:`median_difference`): "shown" (Kruppa
    better), "refuted" (the quadric better) or a tie. The verdict follows
    :func:`selfcal.audit._intervals.verdict_from_decisions` (confirmed: Kruppa better in every
    cell; conditional: each better in some; inconclusive: ties and one side only). A cell counts only when both routes' refinements converged in at
    least :data:`MIN_CONVERGED` of its trials (else the evaluation cap, not the method, would
    decide it); excluded cells are listed. Also: how often the paper's per-trial comparison
    (cond(A) < cond(B), effective kind) names the method with the smaller error."""
    cells: dict[str, Any] = {}
    kruppa_wins = 0
    total = 0
    excluded: list[str] = []
    by_coords: dict[str, list[int]] = {}
    agree_num = 0
    agree_den = 0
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
                cells[f"{cname}/{kr}-vs-{qu}/{level:g}"] = {
                    "kruppa_median": mk, "quadric_median": mq, "kruppa_better_share": paired,
                }
                conv = min(float(np.mean(data[f"converged_refined_{kr}"][sel])),
                           float(np.mean(data[f"converged_refined_{qu}"][sel])))
                cells[f"{cname}/{kr}-vs-{qu}/{level:g}"]["converged_share"] = conv
                if conv < MIN_CONVERGED:
                    excluded.append(f"{cname}/{kr}-vs-{qu}/{level:g}")
                elif mk is not None and mq is not None:
                    key = f"{cname}/{kr}-vs-{qu}/{level:g}"
                    cells[key]["median_difference"] = median_difference(ek, eq, seed, f"beyond/B2/{key}")
                    decisions.append(cells[key]["median_difference"]["decision"])
                    total += 1
                    kruppa_wins += int(mk < mq)
                    coords = "normalised" if kr.endswith("_n") else "pixels"
                    by_coords.setdefault(coords, [0, 0])
                    by_coords[coords][0] += int(mk < mq)
                    by_coords[coords][1] += 1
                ca = data["cond_paper_kruppa_effective"][sel]
                cb = data["cond_paper_quadric_effective"][sel]
                both = np.isfinite(ek) | np.isfinite(eq)
                agree_num += int(np.sum(((ca < cb) == (ek < eq)) & both))
                agree_den += int(np.sum(both))
    verdict = verdict_from_decisions(decisions)
    return verdict, {
        "cells": cells,
        "kruppa_better_cells": kruppa_wins,
        "decisions": {d: decisions.count(d) for d in ("shown", "refuted", "tie")},
        "cells_compared": total,
        "cells_excluded_unconverged": excluded,
        "kruppa_better_by_coordinates": {k: {"kruppa_better": v[0], "of": v[1]} for k, v in by_coords.items()},
        "min_converged": MIN_CONVERGED,
        "median_resamples": MEDIAN_RESAMPLES,
        "paper_comparison_names_winner": agree_num / agree_den if agree_den else None,
        # Wilson interval of that share and its side of 1/2 (a tie: no better than a coin)
        "paper_comparison_record": share_record(agree_num, agree_den) if agree_den else None,
        "trials_compared": agree_den,
    }


#: Share of trials whose refinement must have converged for a (rig, coordinates, level) cell to
#: enter the method comparison.
MIN_CONVERGED = 0.9


def normalisation_effect(runs: dict[str, dict[str, Any]], seed: int) -> tuple[str, dict[str, Any]]:
    """Pollefeys' normalisation: median refined error and failure rate, pixel vs normalised,
    per (config, method family, level > 0). Per cell the pixel route's median refined error
    minus the normalised route's, with its paired bootstrap interval (:func:`median_difference`:
    the same trials in both coordinates); the verdict follows
    :func:`selfcal.audit._intervals.verdict_from_decisions` (confirmed: normalised better in
    every cell)."""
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
                    cells[f"{cname}/{fam}/{stage}/{level:g}"] = {
                        "pixels_median": p["median"], "normalised_median": n["median"],
                        "pixels_failure": p["failure_rate"], "normalised_failure": n["failure_rate"],
                        "pixels_nonconvergence": p["nonconvergence_rate"],
                        "normalised_nonconvergence": n["nonconvergence_rate"],
                    }
                    if stage == "refined" and p["median"] is not None and n["median"] is not None:
                        sel = data["level"] == level
                        key = f"{cname}/{fam}/{stage}/{level:g}"
                        diff = median_difference(
                            _error_or_inf(data, stage, f"{fam}_n")[sel],
                            _error_or_inf(data, stage, fam)[sel], seed, f"beyond/B5/{key}",
                        )
                        cells[key]["median_difference"] = diff
                        decisions.append(diff["decision"])
                        total += 1
                        better += int(n["median"] < p["median"])
    verdict = verdict_from_decisions(decisions)
    return verdict, {"cells": cells, "normalised_better_cells": better, "cells_compared": total,
                     "decisions": {d: decisions.count(d) for d in ("shown", "refuted", "tie")},
                     "median_resamples": MEDIAN_RESAMPLES}


def gauge_summary(table: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """refuted (the comparison is not intrinsic): some gauge moves the share of trials with
    cond(B) > cond(A) from one side of 1/2 to the other for some kind (Wilson intervals of two
    options on opposite sides); conditional: measures change but the
    majority never flips; confirmed: every measure invariant under every gauge."""
    invariant: dict[str, list[str]] = {"kruppa": [], "quadric": []}
    changing: dict[str, list[str]] = {"kruppa": [], "quadric": []}
    for measure, row in table["cells"].items():
        method = measure.split("/")[0]
        for gauge in GAUGES:
            (invariant if row[gauge]["invariant"] else changing)[method].append(f"{measure}@{gauge}")
    flips = [f"{k}@{g}" for k, row in table["share"].items() for g, c in row.items() if c["flips"]]
    per_method = {
        method: {
            gauge: all(row[gauge]["invariant"] for m, row in table["cells"].items()
                       if m.startswith(method + "/"))
            for gauge in GAUGES
        }
        for method in ("kruppa", "quadric")
    }
    if not changing["kruppa"] and not changing["quadric"]:
        verdict = "confirmed"
    elif flips:
        verdict = "refuted"
    else:
        verdict = "conditional"
    return verdict, {"invariant_under": per_method, "flips": flips,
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
    return ("confirmed" if ok else "refuted"), {
        "poselib": by_source, "fundamental": F_checks, "agreement_tol": AGREEMENT_TOL,
        "float32_agreement_tol": F32_AGREEMENT, "zero_noise_with_our_eight_point": zero,
    }


#: OpenCV's eight-point rounds its input to float32 and solves the normal equations; on the
#: same float32-rounded points our SVD eight-point agrees with it to the normal equations'
#: accuracy, ~ eps * kappa^2 with kappa ~ 1e2..1e3 for Hartley-normalised data (measured
#: median 6e-17, max 6e-14); 1e-9 still flags any difference of algorithm or convention.
F32_AGREEMENT = 1e-9
