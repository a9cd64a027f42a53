"""Linear calibration from the null vector: claim C9 (remark 4).

With scale-factor noise of 2 % and 4 % the SVD null vector gives K close to the truth, with 10 %
far off. Measured as the median worst parameter error relative to the focal length, a trial
without a K (C not positive definite) counted as the largest error, so that the medians keep
every trial and the two methods stay paired.

"Close" and "far" are the paper's words, not numbers: the claim holds for a closeness threshold
tau (relative to the focal length) when the error at 2 % and 4 % is below tau and the error at
10 % above it, for both methods. The thresholds are the cells of the verdict: each is decided by
the "every" test of :mod:`selfcal.audit._decisions` over its six (method, level) medians (raw
intervals to show it, Bonferroni intervals to refute it), and the cells make the verdict by the
audit's one table. Some tau always refute the claim (a tau below the error at 2 %), so the
verdict is conditional where some tau shows it (the report names that window), refuted where
every tau refutes it, inconclusive otherwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import selfcal as sc
from selfcal.audit._config import AuditConfig
from selfcal.audit._decisions import decision_from_subtests, tally, verdict_from_decisions
from selfcal.audit._finding import Finding, fmt_pct
from selfcal.audit._intervals import (
    CONFIDENCE,
    FAMILY_LEVEL,
    MEDIAN_RESAMPLES,
    bootstrap_indices,
    bootstrap_interval,
    errors_with_failures,
    failure_record,
    median_rows,
    paired_median_difference,
    side_of_interval,
)

__all__ = ["claim_C9", "PARAMETERS", "threshold_cells"]


# ---------------------------------------------------------------------- linear calibration
PARAMETERS = ("fx", "skew", "u", "fy", "v")
_PARAM_INDEX = {"fx": (0, 0), "skew": (0, 1), "u": (0, 2), "fy": (1, 1), "v": (1, 2)}
_METHODS = ("kruppa", "quadric")


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


_median = median_rows


def _calibration_errors(cfg: AuditConfig, level: float, law: str) -> dict[str, Any]:
    sim = sc.simulate(3, cfg.trials, cfg.seed, experiment="C9")
    kw = {"seed": cfg.seed, "experiment": "C9", "law": law}
    s = sc.perturb_scales(sim.s, level, **kw)  # type: ignore[arg-type]
    s_q = sc.perturb_scales(sim.s_quadric, level, **kw)  # type: ignore[arg-type]
    A = sc.row_normalize(sc.kruppa_matrix(sim.F, sim.e, s))
    B = sc.row_normalize(sc.quadric_matrix(sim.P, s_q))
    focal = float(sim.K[0, 0])
    out: dict[str, Any] = {}
    for method, M, calibrate in (
        ("kruppa", A, sc.calibrate_kruppa),
        ("quadric", B, sc.calibrate_quadric),
    ):
        K, ok = calibrate(M, return_valid=True)
        errors = {
            p: errors_with_failures(np.where(ok, np.abs(K[:, i, j] - sim.K[i, j]), np.nan))
            for p, (i, j) in _PARAM_INDEX.items()
        }
        worst = np.max([errors[p] for p in PARAMETERS], axis=0) / focal
        out[method] = {
            "failures": failure_record(int(np.sum(~ok)), int(ok.size)),
            # a failure is the largest error: medians over every trial
            "median_error": {p: _finite(np.median(errors[p])) for p in PARAMETERS},
            "median_worst_relative": _finite(np.median(worst)),
            "per_trial": {p: np.where(ok, errors[p], np.nan) for p in PARAMETERS},
            "valid": ok,
            "worst": worst,
        }
    return out


def threshold_cells(
    intervals: dict[tuple[str, float], tuple[tuple[float, float], tuple[float, float]]],
    close: tuple[float, ...],
    far: float,
) -> list[dict[str, Any]]:
    """The closeness thresholds tau as cells, each decided by the "every" test.

    Parameters
    ----------
    intervals : {(method, level): ((low, high), (strict_low, strict_high))}
        Per method and level, the interval of the median worst error at the raw level and at
        the Bonferroni level across the six sub-tests of a cell.
    close : levels where the claim says "close" (error below tau)
    far : the level where it says "far" (error above tau)

    Returns
    -------
    list of dict
        The tau axis cut at the finite interval ends into the stretches of one decision (each
        sub-test's side is constant between two ends; the decision is taken at a piece's
        middle): ``tau_low``, ``tau_high`` (None: unbounded) and ``decision``, in increasing tau.
    """
    ends = sorted({v for pair in intervals.values() for bound in pair for v in bound if np.isfinite(v)})
    if not ends:
        ends = [0.0]
    cuts: list[float | None] = [None, *ends, None]
    cells: list[dict[str, Any]] = []
    for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
        if lo is None and hi is None:
            tau = 0.0
        elif lo is None:
            tau = hi / 2 if hi is not None and hi > 0 else (hi or 0.0) - 1.0
        elif hi is None:
            tau = 2 * lo if lo > 0 else lo + 1.0
        else:
            tau = (lo + hi) / 2
        raw, strict = [], []
        for (_, level), ((low, high), (s_low, s_high)) in sorted(intervals.items()):
            # each sub-test reads "above" where the claim holds: tau - err for the close levels,
            # err - tau for the far one
            if level in close:
                raw.append(side_of_interval(tau - high, tau - low))
                strict.append(side_of_interval(tau - s_high, tau - s_low))
            elif level == far:
                raw.append(side_of_interval(low - tau, high - tau))
                strict.append(side_of_interval(s_low - tau, s_high - tau))
        # the Bonferroni interval contains the raw one, so its side is the raw one or a tie
        strict = [s if s == r else "tie" for s, r in zip(strict, raw, strict=True)]
        decision = decision_from_subtests(raw, strict, "above")
        if cells and cells[-1]["decision"] == decision:
            cells[-1]["tau_high"] = hi  # one cell per stretch of tau with one decision
        else:
            cells.append({"tau_low": lo, "tau_high": hi, "decision": decision})
    return cells


def _window(cells: list[dict[str, Any]], decision: str) -> list[float | None] | None:
    """The tau range of the cells with ``decision`` (they are one interval for "shown")."""
    picked = [c for c in cells if c["decision"] == decision]
    if not picked:
        return None
    return [picked[0]["tau_low"], picked[-1]["tau_high"]]


def claim_C9(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    levels = sorted(set(cfg.calibration_levels) | set(np.round(np.linspace(0.01, 0.2, 20), 4)))
    curve: dict[str, Any] = {}
    raw: dict[str, dict[str, Any]] = {}
    table = []
    idx = bootstrap_indices(cfg.seed, "C9-bootstrap", cfg.trials, MEDIAN_RESAMPLES)
    close, far = tuple(cfg.calibration_levels[:-1]), cfg.calibration_levels[-1]
    subtests = len(_METHODS) * len(cfg.calibration_levels)
    strict_level = 1 - FAMILY_LEVEL / subtests
    differences: list[dict[str, Any]] = []
    thresholds: dict[str, Any] = {}
    for law in cfg.noise_laws:
        intervals: dict[tuple[str, float], Any] = {}
        for level in levels:
            res = _calibration_errors(cfg, level, law)
            if level in cfg.calibration_levels:
                # paired: both methods see the same motions and the same scale errors, and a
                # failure is the largest error of either
                est, d_low, d_high = paired_median_difference(
                    res["quadric"]["worst"], res["kruppa"]["worst"], idx
                )
                side = side_of_interval(d_low, d_high)
                differences.append(
                    {
                        "noise_law": law,
                        "level": level,
                        "kruppa_minus_quadric": _finite(est),
                        "interval": [_finite(d_low), _finite(d_high)],
                        "lower": {"above": "quadric", "below": "kruppa", "tie": "tie"}[side],
                    }
                )
            for method in _METHODS:
                key = f"{law}_{method}"
                curve.setdefault(
                    key, {"level": [], "median_worst_relative": [], "failure_rate": []}
                )
                curve[key]["level"].append(level)
                curve[key]["median_worst_relative"].append(res[method]["median_worst_relative"])
                curve[key]["failure_rate"].append(res[method]["failures"]["rate"])
                if level in cfg.calibration_levels:
                    worst = res[method]["worst"]
                    _, low, high = bootstrap_interval(worst, _median, idx, CONFIDENCE)
                    _, s_low, s_high = bootstrap_interval(worst, _median, idx, strict_level)
                    intervals[(method, level)] = ((low, high), (s_low, s_high))
                    table.append(
                        {
                            "noise_law": law,
                            "level": level,
                            "method": method,
                            "failure_rate": res[method]["failures"]["rate"],
                            "failures": res[method]["failures"],
                            "median_error_px": res[method]["median_error"],
                            "median_worst_relative": res[method]["median_worst_relative"],
                            "median_worst_relative_interval": [_finite(low), _finite(high)],
                        }
                    )
                    if law == "std":
                        raw[f"C9_errors_{method}_{level:g}"] = {
                            "trial": np.arange(cfg.trials),
                            "valid": res[method]["valid"].astype(int),
                            **res[method]["per_trial"],
                        }
        cells = threshold_cells(intervals, close, far)
        thresholds[law] = {
            "cells": cells,
            "shown_window": _window(cells, "shown"),
            "decisions": tally(c["decision"] for c in cells),
        }
    for key, c in curve.items():
        raw[f"C9_curve_{key}"] = c
    every_cell = [c for law in cfg.noise_laws for c in thresholds[law]["cells"]]
    verdict = verdict_from_decisions(c["decision"] for c in every_cell)
    counts = tally(c["decision"] for c in every_cell)

    def pct(v: float | None) -> str:
        return "no bound" if v is None else f"{100 * v:.1f} %"

    def window(law: str) -> str:
        w = thresholds[law]["shown_window"]
        return "no tau" if w is None else f"tau in [{pct(w[0])}, {pct(w[1])})"

    std_rows = {(r["method"], r["level"]): r for r in table if r["noise_law"] == "std"}

    def median_text(r: dict[str, Any]) -> str:
        v, (lo, hi) = r["median_worst_relative"], r["median_worst_relative_interval"]
        return f"{pct(v) if v is not None else 'no K'} [{pct(lo)}, {pct(hi)}]"

    summary = (
        "median worst parameter error / f [95 % bootstrap interval] (a trial without a K, C not"
        " positive definite, counts as the largest error; failures with Wilson 95 % intervals) at "
        + ", ".join(f"{fmt_pct(lv)}" for lv in cfg.calibration_levels)
        + ": "
        + "; ".join(
            f"{m} "
            + " / ".join(median_text(std_rows[(m, lv)]) for lv in cfg.calibration_levels)
            + " (failures "
            + " / ".join(
                f"{std_rows[(m, lv)]['failures']['failures']}/{std_rows[(m, lv)]['failures']['trials']}"
                f" [{fmt_pct(std_rows[(m, lv)]['failures']['interval'][0])},"
                f" {fmt_pct(std_rows[(m, lv)]['failures']['interval'][1])}]"
                for lv in cfg.calibration_levels
            )
            + ")"
            for m in _METHODS
        )
        + "; 'close' vs 'far' is shown (every interval on the claim's side of tau) for "
        + "; ".join(f"{window(law)} of f ({law} law)" for law in cfg.noise_laws)
        + f"; over the thresholds tau: shown in {counts['shown']}, refuted in {counts['refuted']},"
        f" a tie in {counts['tie']} stretches of the tau axis"
        + "; Kruppa minus quadric median at "
        + ", ".join(
            f"{fmt_pct(d['level'])} {'undefined' if d['kruppa_minus_quadric'] is None else format(d['kruppa_minus_quadric'], '+.3f')} f"
            f" ({_difference_interval(d['interval'])}, {d['lower'] + ' lower' if d['lower'] != 'tie' else 'a tie'})"
            for d in differences
            if d["noise_law"] == "std"
        )
    )
    top = next(d for d in differences if d["noise_law"] == "std" and d["level"] == far)
    std_window = thresholds["std"]["shown_window"] if "std" in thresholds else None
    deciding = {
        "text": (
            (
                f"A threshold tau separates close from far only for tau in [{pct(std_window[0])},"
                f" {pct(std_window[1])}) of f (std law, 95 % bounds; a failure counts as the largest"
                " error)."
            )
            if std_window is not None
            else (
                "No threshold separates close from far with 95 % bounds (std law; a failure counts"
                " as the largest error)."
            )
        ),
        "shown_window": std_window,
        "kruppa_minus_quadric_at_max_level": top,
    }
    return Finding(
        "C9",
        "Linear calibration: close to the truth at 2 % and 4 % scale noise, far off at 10 %",
        "",
        verdict,
        summary,
        {
            "table": table,
            "thresholds": thresholds,
            "decisions": counts,
            "method_difference": differences,
            "curves": curve,
            "deciding": deciding,
        },
        raw,
    )


def _difference_interval(interval: list[float | None]) -> str:
    low, high = ("-inf" if interval[0] is None else f"{interval[0]:.4g}",
                 "inf" if interval[1] is None else f"{interval[1]:.4g}")
    return f"95 % CI {low} to {high}"

