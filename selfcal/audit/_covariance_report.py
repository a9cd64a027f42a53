"""Finding B7, the re-judgement of C14 and their report section, from the data of
:mod:`selfcal.audit._covariance` (the first-order covariance of K against Monte Carlo).

Everything here reads the data and computes no calibration: the validation share over the cells
up to :data:`VALIDATION_MAX_SIGMA` (exact binomial interval), Spearman's rho of predicted against
observed error per (rig, method) with its bootstrap interval (beside B1's condition-number rho),
the share of geometries in which the method predicted to be better is the one observed to be
better (B7), the share in which Kruppa's predicted error is lower (C14, per rig and image
coordinates; an interval holding 1/2 is a tie), and where first order breaks down against the
spread of the camera aims (small: near a fixating capture, critical for Kruppa, B6).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal.audit._covariance import (
    COORDINATES,
    MAD_TO_SIGMA,
    METHODS,
    RATIO_BAND,
    SAME_MINIMUM_TOL,
    ZERO_NOISE_TOL,
    rms_comparison,
)
from selfcal.audit._intervals import clopper_pearson_interval
from selfcal.beyond._stats import BOOTSTRAP_RESAMPLES, CONFIDENCE, stratified_spearman

__all__ = [
    "VALIDATION_MAX_SIGMA",
    "VALIDATION_SHARE",
    "covariance_findings",
    "covariance_markdown",
    "covariance_stage",
    "plot_covariance",
]

#: The validation is claimed for sigma up to this level (px), in at least this share of cells.
VALIDATION_MAX_SIGMA = 0.5
VALIDATION_SHARE = 0.9

#: B7 is confirmed when the lower end of the interval of the agreement share reaches this value
#: (the prediction picks the better method in 4 of 5 geometries at least); conditional when it
#: only beats a coin (0.5).
AGREEMENT_TARGET = 0.8

#: Spearman's rho the predictor is asked to reach per (rig, method) across geometries.
RHO_TARGET = 0.8

FIGURE = "covariance_ratio.png"


def clopper_pearson(k: int, n: int) -> tuple[float | None, float | None]:
    """Exact binomial interval of a share k / n at :data:`CONFIDENCE`; None for no trials."""
    return (None, None) if n == 0 else clopper_pearson_interval(k, n, CONFIDENCE)


def _validation(cells: list[dict[str, Any]]) -> dict[str, Any]:
    judged = [c for c in cells if c["sigma"] <= VALIDATION_MAX_SIGMA and c["within_band"] is not None]
    k = sum(bool(c["within_band"]) for c in judged)
    low, high = clopper_pearson(k, len(judged))
    robust = [c for c in cells if c["sigma"] <= VALIDATION_MAX_SIGMA and c["robust_within"] is not None]
    k_robust = sum(bool(c["robust_within"]) for c in robust)
    r_low, r_high = clopper_pearson(k_robust, len(robust))
    return {
        "robust_judged": len(robust), "robust_within": k_robust,
        "robust_share": k_robust / len(robust) if robust else None,
        "robust_low": r_low, "robust_high": r_high,
        "cells_judged": len(judged), "cells_within": k, "share": k / len(judged) if judged else None,
        "share_low": low, "share_high": high,
        "holds": bool(judged) and k / len(judged) >= VALIDATION_SHARE,
        "undefined_cells": sum(1 for c in cells if c["within_band"] is None),
        "outside": [{key: c[key] for key in ("rig", "method", "sigma", "ratio")}
                    for c in cells if c["within_band"] is False],
    }


def _ranking(data: dict[str, Any], seed: int) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for rig in data["size"]["rigs"]:
        rows = [r for r in data["geometries"] if r["rig"] == rig]
        for method in METHODS:
            pairs = [(r[f"predicted_{method}_normalised"], r[f"observed_{method}"]) for r in rows]
            pairs = [(p, o) for p, o in pairs if p is not None and o is not None]
            if len(pairs) < 3:
                out[f"{rig}_{method}"] = {"rho": None, "low": None, "high": None, "n": len(pairs),
                                          "meets_target": None}
                continue
            p, o = np.array(pairs).T
            r = stratified_spearman(p, o, np.zeros(p.size), seed=seed, key=f"covariance/{rig}/{method}")
            r["meets_target"] = None if r["rho"] is None else bool(r["rho"] >= RHO_TARGET)
            out[f"{rig}_{method}"] = r
    return out


def _spread(data: dict[str, Any]) -> dict[str, Any]:
    """Per (rig, method), at the ranking noise level: the geometries whose ratio is consistent
    with the band, and the median aim spread of those inside and outside it."""
    out: dict[str, Any] = {}
    for rig in data["size"]["rigs"]:
        rows = [r for r in data["geometries"] if r["rig"] == rig]
        for method in METHODS:
            judged = [r for r in rows if r[f"within_band_{method}"] is not None]
            inside = [r["aim_spread"] for r in judged if r[f"within_band_{method}"]]
            outside = [r["aim_spread"] for r in judged if not r[f"within_band_{method}"]]
            low, high = clopper_pearson(len(inside), len(judged))
            out[f"{rig}_{method}"] = {
                "within": len(inside), "judged": len(judged), "low": low, "high": high,
                "median_spread_within": float(np.median(inside)) if inside else None,
                "median_spread_outside": float(np.median(outside)) if outside else None,
            }
    return out


def _zero_noise(data: dict[str, Any]) -> dict[str, Any]:
    """Per (rig, method), over the ranking geometries: whether the linear step is exact at zero
    noise (:func:`selfcal.audit._covariance.zero_noise_class`), the geometries without a K,
    and the largest miss of fx (px) of a wrong K."""
    out: dict[str, Any] = {}
    for rig in data["size"]["rigs"]:
        rows = [r for r in data["geometries"] if r["rig"] == rig]
        for method in METHODS:
            judged = [r for r in rows if r[f"zero_noise_{method}"] is not None]
            wrong = [abs(r[f"zero_noise_error_{method}"]) for r in judged if r[f"zero_noise_{method}"] == "wrong"]
            count = {c: sum(r[f"zero_noise_{method}"] == c for r in judged) for c in ("exact", "wrong")}
            low, high = clopper_pearson(count["wrong"], len(judged))
            out[f"{rig}_{method}"] = {**count, "judged": len(judged), "refused": len(rows) - len(judged),
                                      "wrong_low": low, "wrong_high": high,
                                      "largest_wrong_miss": max(wrong) if wrong else None}
    return out


def _ml(data: dict[str, Any]) -> dict[str, Any]:
    """Per rig: the bundle adjustments from either linear K (converged share, RMS error of fx
    against the ML prediction, robust spread), whether the two starts reach the same minimum,
    and how far the linear steps are from the ML std across the ranking geometries."""
    out: dict[str, Any] = {}
    for rig in data["size"]["rigs"]:
        records = {r["start"]: r for r in data.get("ml", []) if r["rig"] == rig}
        if not records:
            continue
        entry: dict[str, Any] = {"starts": {}}
        for start, r in records.items():
            fx = np.array([np.nan if v is None else v for v in r["fx"]], dtype=float)
            err = fx - r["fx_true"]
            cell = _ml_cell(r["predicted_ml_std_fx"], err)
            low, high = clopper_pearson(cell["valid_draws"], r["draws"])
            entry["starts"][start] = {**cell, "draws": r["draws"], "converged_low": low,
                                      "converged_high": high, "aim_spread": r["aim_spread"]}
        if set(records) == set(METHODS):
            a = np.array([np.nan if v is None else v for v in records["kruppa"]["fx"]], dtype=float)
            b = np.array([np.nan if v is None else v for v in records["quadric"]["fx"]], dtype=float)
            both = np.isfinite(a) & np.isfinite(b)
            same = int(np.sum(np.abs(a[both] - b[both]) <= SAME_MINIMUM_TOL * records["kruppa"]["fx_true"]))
            low, high = clopper_pearson(same, int(both.sum()))
            pk, pq = records["kruppa"]["predicted_ml_std_fx"], records["quadric"]["predicted_ml_std_fx"]
            entry["same_minimum"] = {"same": same, "both_converged": int(both.sum()), "low": low, "high": high}
            entry["prediction_rel_difference"] = (
                abs(pk - pq) / pq if pk is not None and pq is not None and pq else None
            )
        rows = [g for g in data["geometries"] if g["rig"] == rig and g.get("ml_std_fx") is not None]
        for method in METHODS:
            ratios = [g[f"observed_{method}"] / g["ml_std_fx"] for g in rows if g[f"observed_{method}"]]
            entry[f"excess_{method}"] = (
                {"median": float(np.median(ratios)), "q1": float(np.quantile(ratios, 0.25)),
                 "q3": float(np.quantile(ratios, 0.75)), "n": len(ratios)} if ratios else None
            )
        out[rig] = entry
    return out


def _ml_cell(predicted: float | None, err: NDArray[np.float64]) -> dict[str, Any]:
    return {"predicted_ml_std_fx": predicted, **rms_comparison(predicted, err)}


def _agreement(data: dict[str, Any]) -> dict[str, Any]:
    agree = total = 0
    for r in data["geometries"]:
        p = (r["predicted_kruppa_normalised"], r["predicted_quadric_normalised"])
        o = (r["observed_kruppa"], r["observed_quadric"])
        if None in p or None in o or p[0] == p[1] or o[0] == o[1]:
            continue
        total += 1
        agree += (p[0] < p[1]) == (o[0] < o[1])
    low, high = clopper_pearson(agree, total)
    return {"agree": agree, "trials": total, "share": agree / total if total else None,
            "low": low, "high": high}


def _c14(data: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for rig in data["size"]["rigs"]:
        rows = [r for r in data["geometries"] if r["rig"] == rig]
        for coords in COORDINATES:
            k = n = undefined = 0
            for r in rows:
                a, b = r[f"predicted_kruppa_{coords}"], r[f"predicted_quadric_{coords}"]
                if a is None and b is None:
                    undefined += 1
                    continue
                n += 1
                # a route without a K or a derivative (critical, no definite conic) is the worse
                k += (b is None) or (a is not None and a < b)
            low, high = clopper_pearson(k, n)
            out[f"{rig}_{coords}"] = {"kruppa_lower": k, "trials": n, "share": k / n if n else None,
                                      "low": low, "high": high, "undefined": undefined}
    return out


def _verdict_of_share(low: float | None, high: float | None) -> str:
    if low is None or high is None:
        return "inconclusive"
    if low >= AGREEMENT_TARGET:
        return "confirmed"
    if low > 0.5:
        return "conditional"
    return "inconclusive" if high > 0.5 else "refuted"


def _c14_verdict(c14: dict[str, Any]) -> str:
    shares = [v for v in c14.values() if v["share"] is not None]
    kruppa_better = [v for v in shares if v["low"] > 0.5]
    quadric_better = [v for v in shares if v["high"] < 0.5]
    if shares and len(kruppa_better) == len(shares):
        return "confirmed"
    if shares and len(quadric_better) == len(shares):
        return "refuted"
    if kruppa_better or quadric_better:
        return "conditional"
    return "inconclusive"


def covariance_findings(data: dict[str, Any]) -> dict[str, Any]:
    """The summaries, B7 and the C14 re-judgement from the merged data."""
    validation = _validation(data["cells"])
    ranking = _ranking(data, data["seed"])
    agreement = _agreement(data)
    spread = _spread(data)
    zero_noise = _zero_noise(data)
    ml = _ml(data)
    same = [e["same_minimum"] for e in ml.values() if e.get("same_minimum")]
    same_total = (
        {"same": sum(m["same"] for m in same), "both_converged": sum(m["both_converged"] for m in same)}
        if same else None
    )
    c14 = _c14(data)
    c14_verdict = _c14_verdict(c14)
    verdict = _verdict_of_share(agreement["low"], agreement["high"])
    b7 = {
        "id": "B7",
        "title": "The predicted error picks the better method",
        "statement": (
            "Per trial, the method with the lower predicted error (first-order covariance of fx,"
            " in pixels) is the one with the lower observed error."
        ),
        "verdict": verdict,
        "summary": (
            f"agreement in {agreement['agree']} of {agreement['trials']} geometries"
            + (f" (share {agreement['share']:.2f}, {CONFIDENCE:.0%} CI [{agreement['low']:.2f},"
               f" {agreement['high']:.2f}])" if agreement["share"] is not None else "")
            + f"; first order within {RATIO_BAND} in {validation['cells_within']} of"
            f" {validation['cells_judged']} cells up to {VALIDATION_MAX_SIGMA} px"
        ),
        "evidence": {"deciding": {"text": _deciding_text(agreement, validation)},
                     "agreement": agreement, "validation": validation, "ranking": ranking,
                     "spread": spread, "zero_noise": zero_noise, "ml": ml,
                     "same_minimum_total": same_total, "c14": c14, "c14_verdict": c14_verdict,
                     "size": data["size"], "bootstrap_resamples": BOOTSTRAP_RESAMPLES},
        "figures": [f"figures/{FIGURE}"],
    }
    return {"B7": b7, "c14": c14, "c14_verdict": c14_verdict, "validation": validation,
            "ranking": ranking, "agreement": agreement, "spread": spread,
            "zero_noise": zero_noise, "ml": ml, "same_minimum_total": same_total}


def _deciding_text(agreement: dict[str, Any], validation: dict[str, Any]) -> str:
    """B7's sentence for the report's bottom line (at most 30 words)."""
    share = (
        f" ({CONFIDENCE:.0%} CI {agreement['low']:.2f}-{agreement['high']:.2f})"
        if agreement["share"] is not None
        else ""
    )
    return (
        f"The lower predicted error picks the better method in {agreement['agree']} of"
        f" {agreement['trials']} geometries{share}; first order fits the RMS in"
        f" {validation['cells_within']}/{validation['cells_judged']} cells, the spread in"
        f" {validation['robust_within']}/{validation['robust_judged']}."
    )


def _fmt(v: float | None, digits: int = 2) -> str:
    return "n/a" if v is None else f"{v:.{digits}f}"


def _breakdown(data: dict[str, Any], spread: dict[str, Any], zero_noise: dict[str, Any]) -> str:
    """Where first order breaks down: the validation cells whose ratio interval misses the
    band, by method and noise level; then, across geometries, against the aim spread."""
    outside = [c for c in data["cells"] if c["within_band"] is False]
    parts = []
    for method in METHODS:
        hit = [c for c in outside if c["method"] == method]
        if hit:
            where = ", ".join(f"{c['rig']} at {c['sigma']} px (ratio {_fmt(c['ratio'])})" for c in hit)
            parts.append(f"{method}: {where}")
    first = (
        "In the validation every cell with a prediction is consistent with the band."
        if not outside else
        "In the validation the ratio misses the band for " + "; ".join(parts) + "."
    )
    rows = []
    for key, s in spread.items():
        rows.append(
            f"{key.replace('_', ', ')}: {s['within']} of {s['judged']} geometries in the band"
            f" (median aim spread {_fmt(s['median_spread_within'])} inside,"
            f" {_fmt(s['median_spread_outside'])} outside)"
        )
    zero = [
        f"{key.replace('_', ', ')}: {z['exact']} of {z['exact'] + z['wrong'] + z['refused']} exact,"
        f" {z['wrong']} wrong, {z['refused']} without a K"
        + (f" (largest miss {_fmt(z['largest_wrong_miss'], 1)} px)" if z["wrong"] else "")
        for key, z in zero_noise.items()
    ]
    return (
        first + f" Across geometries at {data['ranking_sigma']} px: " + "; ".join(rows)
        + ". A small aim spread is close to a fixating capture, critical for Kruppa (B6)."
        f" At zero noise the linear step gives fx within a relative {ZERO_NOISE_TOL:g} of the"
        " truth (exact), a wrong K, or no K (a capture it reports critical or near-critical): "
        + "; ".join(zero) + ". Whatever the first-order error misses here is a bias that grows"
        " with the noise, not an error of the zero-noise solution."
    )


def covariance_markdown(summary: dict[str, Any], data: dict[str, Any], b1_rho: str | None = None,
                        figure: str | None = None) -> str:
    """The report section (every number from ``summary`` and ``data``)."""
    v, a, c14 = summary["validation"], summary["agreement"], summary["c14"]
    size = data["size"]
    lines = [
        '<a id="b7"></a>',
        "",
        "## B7: the predicted error (first-order covariance of K) and C14 re-judged",
        "",
        f"**B7** ({summary['B7']['verdict']}): {summary['B7']['statement']} {summary['B7']['summary']}.",
        "",
        f"Validation: the rig's first geometry, {size['validation_draws']} noise draws per (rig,"
        f" method, sigma). Ranking: {size['geometries']} geometries per rig, {size['ranking_draws']}"
        f" draws each at {data['ranking_sigma']} px. Shares carry exact binomial (Clopper-Pearson)"
        f" {CONFIDENCE:.0%} intervals, ratios chi-square intervals, rho a bootstrap interval"
        f" ({BOOTSTRAP_RESAMPLES} resamples).",
        "",
        f"First order against Monte Carlo: the ratio predicted / observed RMS error of fx is"
        f" consistent with {RATIO_BAND} in {v['cells_within']} of {v['cells_judged']} cells up to"
        f" {VALIDATION_MAX_SIGMA} px (share {_fmt(v['share'])}, CI [{_fmt(v['share_low'])},"
        f" {_fmt(v['share_high'])}]; the target is {VALIDATION_SHARE:.0%}:"
        f" {'met' if v['holds'] else 'not met'}); {v['undefined_cells']} cells have no prediction"
        " (the chain has no derivative there).",
        "",
        f"The RMS error counts the bias as well as the spread. Against the robust spread of the"
        f" errors ({MAD_TO_SIGMA:.4f} times their median absolute deviation from the median, the Gaussian"
        f" standard deviation where the errors are Gaussian), the first-order prediction is"
        f" consistent with {RATIO_BAND} in {v['robust_within']} of {v['robust_judged']} cells up"
        f" to {VALIDATION_MAX_SIGMA} px (share {_fmt(v['robust_share'])}, CI"
        f" [{_fmt(v['robust_low'])}, {_fmt(v['robust_high'])}]).",
        "",
        _breakdown(data, summary["spread"], summary["zero_noise"]),
        "",
        "| rig | aim spread | method | sigma (px) | predicted | observed RMS | ratio | CI |"
        " median error | robust spread | ratio | CI | error at zero noise |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in data["cells"]:
        lines.append(
            f"| {c['rig']} | {c['aim_spread']:.2f} | {c['method']} | {c['sigma']} |"
            f" {_fmt(c['predicted_rms_fx'])} | {_fmt(c['observed_rms_fx'])} | {_fmt(c['ratio'])} |"
            f" [{_fmt(c['ratio_low'])}, {_fmt(c['ratio_high'])}] | {_fmt(c['median_error'])} |"
            f" {_fmt(c['robust_spread'])} | {_fmt(c['robust_ratio'])} |"
            f" [{_fmt(c['robust_low'])}, {_fmt(c['robust_high'])}] | {_fmt(c['zero_noise_error'])} |"
        )
    if figure:
        lines += ["", f"![predicted / observed RMS of fx against the aim spread]({figure})"]
    lines += ["", "Spearman's rho of predicted against observed error across geometries"
              f" (sigma {data['ranking_sigma']} px, target {RHO_TARGET})"
              + (f"; B1's condition-number rho: {b1_rho.rstrip('.')}" if b1_rho else "") + ":", "",
              "| rig, method | rho | CI | n | target met |", "|---|---|---|---|---|"]
    for key, r in summary["ranking"].items():
        met = "n/a" if r["meets_target"] is None else ("yes" if r["meets_target"] else "no")
        lines.append(f"| {key} | {_fmt(r['rho'])} | [{_fmt(r['low'])}, {_fmt(r['high'])}] | {r['n']} | {met} |")
    lines += [
        "",
        f"**B7 ({summary['B7']['verdict']}).** The method predicted to calibrate better is the one"
        f" observed to calibrate better in {a['agree']} of {a['trials']} geometries"
        f" (CI [{_fmt(a['low'])}, {_fmt(a['high'])}]).",
        "",
        "C14 by the predicted error: share of geometries in which Kruppa's predicted error of fx"
        " is lower than the dual quadric's (an interval holding 1/2 is a tie).",
        "",
        "| rig, coordinates | Kruppa lower | share | CI |",
        "|---|---|---|---|",
    ]
    for key, r in c14.items():
        lines.append(f"| {key} | {r['kruppa_lower']} of {r['trials']} | {_fmt(r['share'])} |"
                     f" [{_fmt(r['low'])}, {_fmt(r['high'])}] |")
    lines += _ml_markdown(summary["ml"], data)
    verdict = summary["c14_verdict"]
    sentence = {
        "confirmed": "by the predicted error in pixels, Kruppa calibrates better in every rig and coordinate system measured.",
        "refuted": "by the predicted error in pixels, the dual quadric calibrates better in every rig and coordinate system measured.",
        "conditional": "by the predicted error in pixels, which method calibrates better depends on the rig and the coordinates (table above).",
        "inconclusive": "by the predicted error in pixels, neither method is better by more than the sampling uncertainty.",
    }[verdict]
    total = summary["same_minimum_total"]
    if total:
        sentence += (
            " By the maximum-likelihood covariance, which no gauge moves, the two are one estimator"
            f" where the adjustment from either reaches the same minimum: {total['same']}"
            f" of {total['both_converged']} draws."
        )
    lines += ["", f"**C14 re-judged ({verdict}):** {sentence}", ""]
    return "\n".join(lines)


def _ml_markdown(ml: dict[str, Any], data: dict[str, Any]) -> list[str]:
    """The maximum-likelihood paragraph and table: the intrinsic covariance, validated, and the
    linear steps measured against it."""
    if not ml:
        return []
    lines = [
        "",
        "The intrinsic measure: the covariance of the maximum-likelihood estimate (a metric bundle"
        " adjustment of K, the motions and the points, minimising the reprojection error in pixels),"
        " which depends on the pixel data alone, not on the projective frame, the image"
        " normalisation or the linear step that starts it (tests/test_bundle.py). On the rig's"
        " first geometry at"
        f" {data['ranking_sigma']} px, every draw adjusted from either linear step's K:",
        "",
        "| rig | start | adjusted (a start, then convergence) | CI | predicted (ML) | observed RMS | ratio | CI | median error |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for rig, entry in ml.items():
        for start, c in entry["starts"].items():
            lines.append(
                f"| {rig} | {start} | {c['valid_draws']} of {c['draws']} |"
                f" [{_fmt(c['converged_low'])}, {_fmt(c['converged_high'])}] |"
                f" {_fmt(c['predicted_ml_std_fx'])} | {_fmt(c['observed_rms_fx'])} | {_fmt(c['ratio'])} |"
                f" [{_fmt(c['ratio_low'])}, {_fmt(c['ratio_high'])}] | {_fmt(c['median_error'])} |"
            )
    parts = []
    for rig, entry in ml.items():
        same = entry.get("same_minimum")
        if same is None:
            continue
        excess = ", ".join(
            f"{m} {_fmt(entry[f'excess_{m}']['median'])} (quartiles {_fmt(entry[f'excess_{m}']['q1'])}-"
            f"{_fmt(entry[f'excess_{m}']['q3'])})"
            for m in METHODS if entry.get(f"excess_{m}")
        )
        parts.append(
            f"{rig}: the two starts reach the same minimum (fx within a relative"
            f" {SAME_MINIMUM_TOL:g}) in {same['same']} of {same['both_converged']} draws (CI"
            f" [{_fmt(same['low'])}, {_fmt(same['high'])}]), their ML predictions differ by a relative"
            f" {_fmt(entry['prediction_rel_difference'], 1) if entry['prediction_rel_difference'] is None else format(entry['prediction_rel_difference'], '.1e')};"
            f" across the ranking geometries the linear step's RMS error is, in medians, {excess}"
            " times the ML std"
        )
    if parts:
        lines += ["", "By the intrinsic measure the formulation matters only as the start of the"
                  " adjustment (a start too far off ends in another minimum or fails) and by how far"
                  " its linear step stays from the bound: " + "; ".join(parts) + "."]
    return lines


def plot_covariance(data: dict[str, Any], path: Path) -> None:
    """Predicted / observed RMS of fx against the aim spread, per rig (ranking geometries)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from selfcal._figure_ticks import readable_log_ticks

    rigs = data["size"]["rigs"]
    fig, axes = plt.subplots(1, len(rigs), figsize=(5 * len(rigs), 4), squeeze=False, sharey=True)
    for ax, rig in zip(axes[0], rigs, strict=True):
        rows = [r for r in data["geometries"] if r["rig"] == rig]
        for method, marker in zip(METHODS, ("o", "s"), strict=True):
            pts = [(r["aim_spread"], r[f"ratio_{method}"], r[f"ratio_low_{method}"], r[f"ratio_high_{method}"])
                   for r in rows if r[f"ratio_{method}"] is not None]
            if not pts:
                continue
            s, q, lo, hi = (np.array(c) for c in zip(*pts, strict=True))
            ax.errorbar(s, q, yerr=[q - lo, hi - q], fmt=marker, markersize=4, capsize=2,
                        label={"kruppa": "Kruppa", "quadric": "dual quadric"}[method])
            wrong = [(r["aim_spread"], r[f"ratio_{method}"]) for r in rows
                     if r[f"ratio_{method}"] is not None and r[f"zero_noise_{method}"] == "wrong"]
            if wrong:
                ax.scatter(*zip(*wrong, strict=True), marker="o", s=90, facecolors="none",
                           edgecolors="k", zorder=3,
                           label="a wrong K at zero noise" if method == METHODS[0] else None)
        ax.axhspan(*RATIO_BAND, color="0.85", zorder=0, label=f"band {RATIO_BAND}")
        ax.set_yscale("log")
        ax.set_xlabel("aim spread (rad)")
        ax.set_title(f"{rig} rig, sigma {data['ranking_sigma']} px")
    axes[0][0].set_ylabel("predicted / observed RMS of fx")
    axes[0][0].legend(fontsize=8)
    readable_log_ticks(fig)
    fig.tight_layout()
    from selfcal._io import write_figure_atomic
    from selfcal.audit._render import FIGURE_DPI

    write_figure_atomic(fig, path, FIGURE_DPI)
    plt.close(fig)


def covariance_stage(
    seed: int, quick: bool, beyond_findings: list[dict[str, Any]], data_dir: Any,
    data: dict[str, Any] | None = None, figures_dir: Any = None,
) -> tuple[dict[str, Any], str, str]:
    """The audit stage: run (unless ``data``, the merged data, is given), write
    ``covariance.json`` into ``data_dir`` and the figure into ``figures_dir`` (default: beside
    ``data_dir``), return the finding B7, its report section and the one-sentence C14
    re-judgement."""
    from selfcal._io import write_json_atomic
    from selfcal.audit._covariance import covariance_data

    if data is None:
        data = covariance_data(seed, quick)
    summary = covariance_findings(data)
    folder = Path(data_dir)
    folder.mkdir(parents=True, exist_ok=True)
    write_json_atomic(folder / "covariance.json", {"data": data, "summary": summary})
    figures = Path(figures_dir) if figures_dir is not None else folder.parent / "figures"
    plot_covariance(data, figures / FIGURE)
    b1 = next((f for f in beyond_findings if f.get("id") == "B1"), None)
    section = covariance_markdown(summary, data, b1["summary"] if b1 else None, f"figures/{FIGURE}")
    finding = dict(summary["B7"])
    finding["claim"] = finding["statement"]
    c14_line = section.strip().splitlines()[-1].replace("**C14 re-judged", "**Re-judged by the predicted error")
    return finding, section, c14_line
