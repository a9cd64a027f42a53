"""The paper's conclusion: claim C14 (abstract, section 6).

"The absolute-conic (Kruppa) method is more robust than the absolute-quadric one": judged from
the findings C1 and C9 already measured by the audit's one table (:mod:`selfcal.audit._decisions`),
and from whether the lower condition number survives changes of gauge that leave the geometry
fixed (if it does not, the question is ill-posed).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from selfcal.audit._config import KINDS, AuditConfig
from selfcal.audit._decisions import decision_from_side, tally, verdict_from_decisions
from selfcal.audit._finding import Finding, fmt_interval, fmt_pct
from selfcal.audit._intervals import (
    CONFIDENCE,
    changes_hands,
    share_record,
    shares_differ,
    wilson_interval,
)

__all__ = ["claim_C14", "gauge_comparison", "GAUGE_FACTORS"]

#: Settings that change the gauge (the unit of translation, the projective frame a, d) but not
#: the geometry: an intrinsic comparison of the two methods cannot depend on them.
GAUGE_FACTORS = ("default", "translation scale", "frame (a, d)")

_LOWER = {"above": "kruppa", "below": "quadric"}


def gauge_comparison(cells: Sequence[tuple[int, int]]) -> dict[str, Any]:
    """Which method has the lower condition number across gauge-equivalent cells.

    Parameters
    ----------
    cells : sequence of (count, trials)
        Per cell, the trials with cond(B) > cond(A) (the Kruppa matrix better conditioned).

    Returns
    -------
    dict
        ``sides`` (Wilson side of 1/2 per cell: "above" = Kruppa lower in most trials),
        ``changes_hands`` (a cell above 1/2 and another below), ``lower`` ("kruppa",
        "quadric", "tie" if no cell is decided, or "changes hands"), ``share_moves`` (two
        cells with disjoint intervals: the share itself depends on the gauge), and the
        indices of the cells with the smallest and largest share.
    """
    if not cells:
        raise ValueError("cells: expected at least one (count, trials) cell but got none")
    sides = [share_record(k, n)["side"] for k, n in cells]
    hands = changes_hands(sides)
    decided = {_LOWER[s] for s in sides if s != "tie"}
    lower = "changes hands" if hands else (decided.pop() if decided else "tie")
    shares = [k / n for k, n in cells]
    low = min(range(len(cells)), key=lambda i: (shares[i], i))
    high = max(range(len(cells)), key=lambda i: (shares[i], -i))
    return {
        "sides": sides,
        "changes_hands": hands,
        "lower": lower,
        "share_moves": shares_differ(cells[low], cells[high]),
        "smallest": low,
        "largest": high,
    }


def _cell_text(c: dict[str, Any]) -> str:
    lo, hi = wilson_interval(c["quadric_larger"], c["trials"])
    label = (
        "the paper's setting"
        if c["setting"]["factor"] == "default"
        else (f"{c['setting']['factor']} {c['setting']['label']}")
    )
    return f"{c['quadric_larger']}/{c['trials']} ({fmt_interval((lo, hi))}) at {label}"


# ------------------------------------------------------------------------------ conclusion
_NAME = {"kruppa": "Kruppa", "quadric": "the quadric"}
_CALIBRATION_DECISION = {"kruppa": "shown", "quadric": "refuted", "tie": "tie"}


def _difference_text(d: dict[str, Any]) -> str:
    low, high = d["interval"]
    value = "undefined" if d["kruppa_minus_quadric"] is None else format(d["kruppa_minus_quadric"], "+.3f")
    bounds = f"{'-inf' if low is None else format(low, '.4g')} to {'inf' if high is None else format(high, '.4g')}"
    return f"{value} f (95 % CI {bounds})"


def claim_C14(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    """The conclusion by the audit's one table: per kind, every gauge-equivalent exact-scale cell
    of C1 (Kruppa's cond lower in most trials: shown; the quadric's: refuted; Wilson), and the
    linear calibration at the top noise level of C9 (the paired median error difference). Cells
    that differ by the gauge alone and decide a kind both ways make the question ill-posed."""
    findings: dict[str, Finding] = context["findings"]
    # Per kind, who has the lower condition number at exact scales, 3 images, across the
    # gauge-equivalent settings (translation unit, frame): same geometry, so an intrinsic
    # comparison can neither change hands nor move its share.
    cells = findings["C1"].evidence["per_image_count"][str(cfg.images)] if "C1" in findings else []
    gauge = [c for c in cells if c["meaningful"] and c["setting"]["factor"] in GAUGE_FACTORS]
    by_kind: dict[str, dict[str, Any]] = {}
    decisions: list[str] = []
    for kind in KINDS:
        kc = [c for c in gauge if c["kind"] == kind]
        if not kc:
            continue
        comparison = gauge_comparison([(c["quadric_larger"], c["trials"]) for c in kc])
        kind_decisions = [decision_from_side(side, "above") for side in comparison["sides"]]
        decisions += kind_decisions
        paper = next(c for c in kc if c["setting"]["factor"] == "default")
        by_kind[kind] = {
            **comparison,
            "cells": len(kc),
            "decisions": tally(kind_decisions),
            "paper": share_record(paper["quadric_larger"], paper["trials"]),
            "smallest_cell": _cell_text(kc[comparison["smallest"]]),
            "largest_cell": _cell_text(kc[comparison["largest"]]),
            "paper_cell": _cell_text(paper),
        }
    gauge_counts = tally(decisions)
    calib = findings["C9"].evidence if "C9" in findings else {}
    top = max(cfg.calibration_levels)
    at10 = {
        r["method"]: r
        for r in calib.get("table", [])
        if r["noise_law"] == "std" and r["level"] == top
    }
    calibration = [d for d in calib.get("method_difference", []) if d["level"] == top]
    decisions += [_CALIBRATION_DECISION[d["lower"]] for d in calibration]
    difference = next((d for d in calibration if d["noise_law"] == "std"), None)
    verdicts = {cid: findings[cid].verdict for cid in ("C1", "C2", "C3", "C4") if cid in findings}
    hands = sorted(k for k, v in by_kind.items() if v["changes_hands"])
    moves = sorted(k for k, v in by_kind.items() if v["share_moves"])
    counts = tally(decisions)
    verdict = verdict_from_decisions(decisions, split_by_gauge=bool(hands)) if by_kind else "inconclusive"
    if hands:
        k = hands[0]
        reason = (
            f"the lower condition number changes hands under a change of gauge alone for the {k}"
            f" kind: {by_kind[k]['smallest_cell']} against {by_kind[k]['largest_cell']}"
        )
    elif by_kind:
        reason = (
            f"over the gauge-equivalent exact-scale cells Kruppa's condition number is lower in"
            f" {gauge_counts['shown']}, the quadric's in {gauge_counts['refuted']} and neither in"
            f" {gauge_counts['tie']} of {sum(gauge_counts.values())} (per kind, lower for Kruppa /"
            " the quadric / neither: "
            + "; ".join(
                f"{k} {v['decisions']['shown']}/{v['decisions']['refuted']}/{v['decisions']['tie']},"
                f" {v['paper_cell']}"
                + (
                    f", the share moving between {v['smallest_cell']} and {v['largest_cell']}"
                    if v["share_moves"]
                    else ""
                )
                for k, v in by_kind.items()
            )
            + ")"
        )
    else:
        reason = "no meaningful exact-scale cell to compare"
    if difference:
        reason += (
            f"; the linear calibration at {fmt_pct(top)} scale noise"
            + (
                f" favours {_NAME[difference['lower']]}"
                if difference["lower"] != "tie"
                else " is a tie"
            )
            + ": median worst error "
            + " against ".join(
                f"{'no K' if at10[m]['median_worst_relative'] is None else fmt_pct(at10[m]['median_worst_relative'])}"
                f" ({_NAME[m]})"
                for m in ("kruppa", "quadric")
                if m in at10
            )
            + f", difference {_difference_text(difference)} (a failure counts as the largest error)"
        )
    summary = (
        f"C1-C4: {', '.join(f'{k} {v}' for k, v in verdicts.items())}; "
        + reason
        + f"; cells shown (Kruppa better) {counts['shown']}, refuted {counts['refuted']}, tie"
        f" {counts['tie']} (Wilson {fmt_pct(CONFIDENCE)} intervals for shares, a paired bootstrap"
        " for the median difference; ties are ties)"
    )
    if hands:
        k = hands[0]
        text = (
            f"{k.capitalize()} kind: the lower condition number changes hands under the gauge,"
            f" {by_kind[k]['smallest_cell']} against {by_kind[k]['largest_cell']}."
        )
    else:
        calib_text = (
            f"; linear calibration at {fmt_pct(top)}: "
            + ("a tie" if difference["lower"] == "tie" else f"{_NAME[difference['lower']]} errs less")
            if difference
            else ""
        )
        text = (
            f"Kruppa's cond lower in {gauge_counts['shown']} gauge cells, the quadric's in"
            f" {gauge_counts['refuted']}, neither in {gauge_counts['tie']}{calib_text}."
        )
    deciding: dict[str, Any] = {
        "text": text,
        "kind": hands[0] if hands else None,
        "decisions": counts,
        "changes_hands": bool(hands),
    }
    return Finding(
        "C14",
        "Kruppa is more robust than the absolute dual quadric",
        "",
        verdict,
        summary,
        {
            "gauge_comparison_by_kind": by_kind,
            "changing_hands_kinds": hands,
            "gauge_dependent_kinds": moves,
            "split_by_gauge": bool(hands),
            "decisions": counts,
            "claim_verdicts": verdicts,
            "calibration_at_max_level": at10,
            "calibration_difference_at_max_level": difference,
            "deciding": deciding,
        },
    )
