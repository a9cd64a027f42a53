"""Finding B7 and the re-judgement of C14, from the data of :mod:`selfcal.audit._covariance`
(the first-order covariance of K against Monte Carlo): the verdicts and the statistics they
compare; :mod:`selfcal.audit._covariance_report` renders them.


Everything here reads the data and computes no calibration. A draw without an estimate (a
failure) is the largest error (+inf) in every statistic that decides something, as everywhere
in the audit, and each cell reports its failures with a Wilson interval beside its error
statistic. Intervals over the noise draws are percentile bootstrap intervals (no Gaussian
assumption on the errors), resampled with index draws keyed by (seed, cell).

- Validation (does first order predict the error?): each (rig, method, sigma) cell is decided by
  the equivalence test of :mod:`selfcal.audit._decisions` on the bootstrap interval of the ratio
  predicted / observed against :data:`~selfcal.audit._covariance.RATIO_BAND`, for the RMS error
  and for the robust spread. The cells of one rig share its one geometry and one set of
  standard-normal draws rescaled across sigma: they are not independent samples, so their counts
  carry no interval; they combine by the decision table, which assumes no independence.
- B7 (per geometry, the method predicted to be better is the one observed to be better): a cell
  per rig, decided by the "every" test over the rig's geometries (each a paired bootstrap interval
  of the observed RMS difference; the Bonferroni level across the rig's geometries to refute).
- C14 re-judged: per (rig, coordinates), the share of geometries in which Kruppa's predicted error
  is lower (geometries are independent draws: a Wilson interval), decided by its side of 1/2.
- Spearman's rho of predicted against observed error per (rig, method) with its bootstrap
  interval (beside B1's condition-number rho), and where first order breaks down against the
  spread of the camera aims (small: near a fixating capture, critical for Kruppa, B6).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal.audit._covariance import (
    COORDINATES,
    MAD_TO_SIGMA,
    METHODS,
    RATIO_BAND,
    SAME_MINIMUM_TOL,
)
from selfcal.audit._decisions import (
    decision_from_effect,
    decision_from_side,
    decision_from_subtests,
    tally,
    verdict_from_decisions,
    verdict_from_tally,
)
from selfcal.audit._finding import fmt_count
from selfcal.audit._intervals import (
    FAMILY_LEVEL,
    MEDIAN_RESAMPLES,
    bootstrap_indices,
    errors_with_failures,
    failure_record,
    percentile_bounds,
    share_record,
    side_of_interval,
)
from selfcal.beyond._stats import CONFIDENCE, stratified_spearman

__all__ = [
    "FIGURE",
    "RHO_TARGET",
    "VALIDATION_MAX_SIGMA",
    "covariance_findings",
    "ratio_record",
]

#: The validation is judged for sigma up to this level (px).
VALIDATION_MAX_SIGMA = 0.5

#: Spearman's rho the predictor is asked to reach per (rig, method) across geometries.
RHO_TARGET = 0.8

#: The band of the ratio predicted / observed on the log scale, as a centre and an equivalence
#: margin: the equivalence test asks whether log(ratio) - LOG_CENTRE lies within +-LOG_BAND
#: (for (0.8, 1.25) the centre is 0: the band is symmetric in the log).
LOG_CENTRE = float((np.log(RATIO_BAND[0]) + np.log(RATIO_BAND[1])) / 2)
LOG_BAND = float((np.log(RATIO_BAND[1]) - np.log(RATIO_BAND[0])) / 2)

FIGURE = "covariance_ratio.png"


def _draws(values: list[float | None]) -> NDArray[np.float64]:
    """Per-draw errors with a failure (None) as +inf, the largest error."""
    return errors_with_failures(np.array([np.nan if v is None else v for v in values], dtype=float))


def _rms(e: NDArray[np.float64]) -> NDArray[np.float64]:
    with np.errstate(over="ignore"):
        return np.asarray(np.sqrt(np.mean(e**2, axis=-1)), dtype=float)


def _robust_spread(e: NDArray[np.float64]) -> NDArray[np.float64]:
    """MAD_TO_SIGMA x the median absolute deviation from the median over the last axis; +inf
    (a failure) deviates the most, and a median that is a failure makes the spread +inf."""
    with np.errstate(invalid="ignore"):
        med = np.median(e, axis=-1, keepdims=True)
        mad = MAD_TO_SIGMA * np.median(np.abs(e - med), axis=-1)
    return np.asarray(np.where(np.isnan(mad), np.inf, mad), dtype=float)


_SPREADS = {"rms": _rms, "robust": _robust_spread}


def _opt(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def ratio_record(
    predicted: float | None, errors: list[float | None], seed: int, key: str, spread: str = "rms"
) -> dict[str, Any]:
    """predicted / observed spread (``"rms"`` or ``"robust"``) of a cell's draws, a failure the
    largest error, with its percentile bootstrap interval over the draws and the equivalence
    decision against :data:`RATIO_BAND` ("shown": first order fits). None where undefined (no
    prediction: the chain has no derivative)."""
    if predicted is None or not errors:
        return {"ratio": None, "low": None, "high": None, "decision": None}
    e = _draws(errors)
    idx = bootstrap_indices(seed, f"covariance/{key}/{spread}", e.size, MEDIAN_RESAMPLES)
    stat = _SPREADS[spread]
    with np.errstate(divide="ignore"):
        estimate = predicted / float(stat(e[None])[0])
        ratios = predicted / stat(e[idx])
        low, high = percentile_bounds(ratios, CONFIDENCE)
        decision = decision_from_effect(
            np.log(low) - LOG_CENTRE, np.log(high) - LOG_CENTRE, LOG_BAND, "no effect"
        )
    return {"ratio": _opt(estimate), "low": _opt(low), "high": _opt(high), "decision": decision}


def _validation(cells: list[dict[str, Any]], seed: int) -> dict[str, Any]:
    out_cells = []
    for c in cells:
        key = f"validation/{c['rig']}/{c['method']}/{c['sigma']:g}"
        out_cells.append(
            {
                "rig": c["rig"], "method": c["method"], "sigma": c["sigma"],
                "failures": failure_record(c["failed_draws"], c["draws"]),
                "rms": ratio_record(c["predicted_rms_fx"], c["errors_fx"], seed, key, "rms"),
                "robust": ratio_record(c["predicted_rms_fx"], c["errors_fx"], seed, key, "robust"),
            }
        )
    judged = [c for c in out_cells if c["sigma"] <= VALIDATION_MAX_SIGMA and c["rms"]["decision"]]
    rms = tally(c["rms"]["decision"] for c in judged)
    robust = tally(c["robust"]["decision"] for c in judged)
    return {
        "cells": out_cells,
        "cells_judged": len(judged),
        "geometries": len({c["rig"] for c in judged}),
        "rms": rms,
        "robust": robust,
        "rms_verdict": verdict_from_tally(rms),
        "robust_verdict": verdict_from_tally(robust),
        "undefined_cells": sum(1 for c in out_cells if c["rms"]["decision"] is None),
        "outside": [
            {"rig": c["rig"], "method": c["method"], "sigma": c["sigma"], "ratio": c["rms"]["ratio"]}
            for c in out_cells
            if c["rms"]["decision"] == "refuted"
        ],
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


def _geometry_ratios(data: dict[str, Any], seed: int) -> dict[str, dict[str, Any]]:
    """Per ranking geometry and method: the RMS ratio record and the failures."""
    out: dict[str, dict[str, Any]] = {}
    for r in data["geometries"]:
        for method in METHODS:
            key = f"ranking/{r['rig']}/{r['geometry']}/{method}"
            predicted = r[f"predicted_{method}_normalised"]
            out[key] = {
                **ratio_record(predicted, r[f"errors_fx_{method}"], seed, key),
                "failures": failure_record(r[f"failed_draws_{method}"], r[f"draws_{method}"]),
            }
    return out


def _spread(data: dict[str, Any], ratios: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Per (rig, method), at the ranking noise level: the geometries in which first order fits
    the RMS (equivalence), misses it, or neither, and the median aim spread of those that fit
    and of those that miss."""
    out: dict[str, Any] = {}
    for rig in data["size"]["rigs"]:
        rows = [r for r in data["geometries"] if r["rig"] == rig]
        for method in METHODS:
            decided = [(r["aim_spread"], ratios[f"ranking/{rig}/{r['geometry']}/{method}"]["decision"])
                       for r in rows]
            decided = [(a, d) for a, d in decided if d is not None]
            inside = [a for a, d in decided if d == "shown"]
            outside = [a for a, d in decided if d == "refuted"]
            out[f"{rig}_{method}"] = {
                **tally(d for _, d in decided), "judged": len(decided),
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
            low, high = share_record(count["wrong"], len(judged))["interval"] if judged else (None, None)
            out[f"{rig}_{method}"] = {**count, "judged": len(judged), "refused": len(rows) - len(judged),
                                      "wrong_low": low, "wrong_high": high,
                                      "largest_wrong_miss": max(wrong) if wrong else None}
    return out


def _ml(data: dict[str, Any]) -> dict[str, Any]:
    """Per rig: the bundle adjustments from either linear K (converged draws with their Wilson
    interval, the RMS error of fx against the ML prediction, a draw without a converged
    adjustment the largest error), whether the two starts reach the same minimum (of the draws
    where both converged, of all draws), and how far the linear steps are from the ML std
    across the ranking geometries."""
    out: dict[str, Any] = {}
    for rig in data["size"]["rigs"]:
        records = {r["start"]: r for r in data.get("ml", []) if r["rig"] == rig}
        if not records:
            continue
        entry: dict[str, Any] = {"starts": {}}
        for start, r in records.items():
            fx = np.array([np.nan if v is None else v for v in r["fx"]], dtype=float)
            err = fx - r["fx_true"]
            errors = [None if not np.isfinite(v) else float(v) for v in err]
            e = err[np.isfinite(err)]
            converged = int(e.size)
            entry["starts"][start] = {
                "predicted_ml_std_fx": r["predicted_ml_std_fx"],
                "draws": r["draws"],
                "converged": converged,
                "failures": failure_record(r["draws"] - converged, r["draws"]),
                "observed_rms_fx": float(np.sqrt(np.mean(e**2))) if converged else None,
                "median_error": float(np.median(e)) if converged else None,
                "rms": ratio_record(r["predicted_ml_std_fx"], errors, data["seed"], f"ml/{rig}/{start}"),
                "aim_spread": r["aim_spread"],
            }
        if set(records) == set(METHODS):
            a = np.array([np.nan if v is None else v for v in records["kruppa"]["fx"]], dtype=float)
            b = np.array([np.nan if v is None else v for v in records["quadric"]["fx"]], dtype=float)
            both = np.isfinite(a) & np.isfinite(b)
            same = int(np.sum(np.abs(a[both] - b[both]) <= SAME_MINIMUM_TOL * records["kruppa"]["fx_true"]))
            interval = share_record(same, int(both.sum()))["interval"] if both.any() else [None, None]
            pk, pq = records["kruppa"]["predicted_ml_std_fx"], records["quadric"]["predicted_ml_std_fx"]
            entry["same_minimum"] = {"same": same, "both_converged": int(both.sum()), "draws": int(a.size),
                                     "low": interval[0], "high": interval[1]}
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


def _predicted(value: float | None) -> float:
    """A predicted error, a route without one (no derivative) the largest."""
    return np.inf if value is None else float(value)


def _agreement(data: dict[str, Any]) -> dict[str, Any]:
    """B7 per rig by the "every" test over its geometries: the observed RMS difference
    quadric - Kruppa (paired over the draws, a failure the largest error; a percentile bootstrap
    interval at the raw level and at the Bonferroni level across the rig's geometries) on the
    side the predicted errors name. A geometry where neither route has a prediction names no
    method and is counted apart."""
    seed = data["seed"]
    by_rig: dict[str, Any] = {}
    agree = judged_total = 0
    for rig in data["size"]["rigs"]:
        rows = [r for r in data["geometries"] if r["rig"] == rig]
        named = [r for r in rows
                 if _predicted(r["predicted_kruppa_normalised"]) != _predicted(r["predicted_quadric_normalised"])]
        strict = 1 - FAMILY_LEVEL / max(len(named), 1)
        raw, corrected, geometries = [], [], []
        for r in named:
            claim = "above" if _predicted(r["predicted_quadric_normalised"]) > _predicted(
                r["predicted_kruppa_normalised"]) else "below"
            ek, eq = _draws(r["errors_fx_kruppa"]), _draws(r["errors_fx_quadric"])
            idx = bootstrap_indices(seed, f"covariance/agreement/{rig}/{r['geometry']}", ek.size,
                                    MEDIAN_RESAMPLES)
            with np.errstate(invalid="ignore"):
                estimate = float(_rms(eq[None])[0] - _rms(ek[None])[0])
                d = _rms(eq[idx]) - _rms(ek[idx])
            low, high = percentile_bounds(d, CONFIDENCE)
            s_low, s_high = percentile_bounds(d, strict)

            def relative(side: str, claim: str = claim) -> str:
                return "tie" if side == "tie" else ("above" if side == claim else "below")

            side = relative(side_of_interval(low, high))
            s_side = relative(side_of_interval(s_low, s_high))
            raw.append(side)
            corrected.append(s_side if s_side == side else "tie")
            point = "above" if estimate > 0 else ("below" if estimate < 0 else "tie")
            agree += point == claim
            judged_total += 1
            geometries.append({"geometry": r["geometry"], "named": "kruppa" if claim == "above" else "quadric",
                               "difference": _opt(estimate), "low": _opt(low), "high": _opt(high),
                               "side": side})
        by_rig[rig] = {
            "geometries": len(rows),
            "named": len(named),
            "no_prediction": len(rows) - len(named),
            "better_named": raw.count("above"),
            "worse_named": corrected.count("below"),
            "worse_named_raw": raw.count("below"),
            "unresolved": len(named) - raw.count("above") - corrected.count("below"),
            "decision": decision_from_subtests(raw, corrected, "above") if named else None,
            "per_geometry": geometries,
        }
    decisions = [v["decision"] for v in by_rig.values() if v["decision"] is not None]
    record = share_record(agree, judged_total) if judged_total else None
    return {
        "by_rig": by_rig,
        "decisions": tally(decisions),
        "better_named": sum(v["better_named"] for v in by_rig.values()),
        "worse_named": sum(v["worse_named"] for v in by_rig.values()),
        "unresolved": sum(v["unresolved"] for v in by_rig.values()),
        "named": sum(v["named"] for v in by_rig.values()),
        "agree": agree,
        "trials": judged_total,
        "share": record["share"] if record else None,
        "low": record["interval"][0] if record else None,
        "high": record["interval"][1] if record else None,
    }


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
                k += _predicted(a) < _predicted(b)
            record = share_record(k, n) if n else None
            out[f"{rig}_{coords}"] = {
                "kruppa_lower": k, "trials": n, "share": record["share"] if record else None,
                "low": record["interval"][0] if record else None,
                "high": record["interval"][1] if record else None,
                "decision": decision_from_side(record["side"], "above") if record else None,
                "undefined": undefined,
            }
    return out


def _c14_verdict(c14: dict[str, Any]) -> str:
    return verdict_from_decisions(v["decision"] for v in c14.values() if v["decision"] is not None)


STATEMENT = (
    "Per geometry, the method with the lower predicted error (first-order covariance of fx, in"
    " pixels) is the one with the lower observed error (RMS of fx over the noise draws, a failure"
    " the largest error)."
)


def covariance_findings(data: dict[str, Any]) -> dict[str, Any]:
    """The summaries, B7 and the C14 re-judgement from the merged data."""
    seed = data["seed"]
    validation = _validation(data["cells"], seed)
    ranking = _ranking(data, seed)
    agreement = _agreement(data)
    ratios = _geometry_ratios(data, seed)
    spread = _spread(data, ratios)
    zero_noise = _zero_noise(data)
    ml = _ml(data)
    same = [e["same_minimum"] for e in ml.values() if e.get("same_minimum")]
    same_total = None
    if same:
        starts = [(rig, start, s) for rig, e in ml.items() for start, s in e["starts"].items()]
        fewest = min(starts, key=lambda t: (t[2]["converged"] / t[2]["draws"], t[0], t[1]))
        same_total = {
            "same": sum(m["same"] for m in same),
            "both_converged": sum(m["both_converged"] for m in same),
            "draws": sum(m["draws"] for m in same),
            "fewest_converged": {"rig": fewest[0], "start": fewest[1],
                                 "converged": fewest[2]["converged"], "draws": fewest[2]["draws"]},
        }
    c14 = _c14(data)
    c14_verdict = _c14_verdict(c14)
    verdict = verdict_from_tally(agreement["decisions"])
    per_rig = "; ".join(
        f"{rig}: better named in {v['better_named']}, worse in {v['worse_named']} (Bonferroni),"
        f" unresolved in {v['unresolved']} of {v['named']} geometries"
        + (f" ({v['no_prediction']} without a prediction)" if v["no_prediction"] else "")
        + f": {v['decision']}"
        for rig, v in agreement["by_rig"].items()
    )
    b7 = {
        "id": "B7",
        "title": "The predicted error picks the better method",
        "statement": STATEMENT,
        "verdict": verdict,
        "summary": (
            f"per rig, by each geometry's paired bootstrap interval of the observed RMS difference: {per_rig}"
            + (f"; point estimates agree in {agreement['agree']} of {agreement['trials']} geometries"
               f" (share {agreement['share']:.2f}, Wilson {CONFIDENCE:.0%} CI [{agreement['low']:.2f},"
               f" {agreement['high']:.2f}])" if agreement["share"] is not None else "")
            + f"; first order fits the RMS (ratio within {RATIO_BAND}, equivalence) in"
            f" {validation['rms']['shown']}, misses it in {validation['rms']['refuted']}, undecided in"
            f" {validation['rms']['tie']} of {validation['cells_judged']} validation cells up to"
            f" {VALIDATION_MAX_SIGMA} px ({fmt_count(validation['geometries'], 'geometry', 'geometries')},"
            " one set of draws per rig rescaled across sigma: counts without an interval)"
        ),
        "evidence": {"deciding": {"text": _deciding_text(agreement, validation)},
                     "decisions": agreement["decisions"],
                     "agreement": agreement, "validation": validation, "ranking": ranking,
                     "geometry_ratios": ratios, "spread": spread, "zero_noise": zero_noise, "ml": ml,
                     "same_minimum_total": same_total, "c14": c14, "c14_verdict": c14_verdict,
                     "size": data["size"], "bootstrap_resamples": MEDIAN_RESAMPLES},
        "figures": [f"figures/{FIGURE}"],
    }
    return {"B7": b7, "c14": c14, "c14_verdict": c14_verdict, "validation": validation,
            "ranking": ranking, "agreement": agreement, "geometry_ratios": ratios, "spread": spread,
            "zero_noise": zero_noise, "ml": ml, "same_minimum_total": same_total}


def _deciding_text(agreement: dict[str, Any], validation: dict[str, Any]) -> str:
    """B7's sentence for the report's bottom line (at most 30 words)."""
    n = validation["cells_judged"]
    return (
        f"Prediction names the better method in {agreement['better_named']} of"
        f" {agreement['named']} geometries, the worse in {agreement['worse_named']}; first order"
        f" fits the RMS in {validation['rms']['shown']}/{n} cells, the spread in"
        f" {validation['robust']['shown']}/{n}."
    )
