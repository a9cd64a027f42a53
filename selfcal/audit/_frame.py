"""The projective frame: claim C10 (section 3.3, footnote 2).

"a and d may be any numbers": the quadric's coefficient matrix B(s') is computed in the frame of
H = [[K^-1, 0], [a^T, d]] for several (a, d), on the same motions, and compared with the paper's.
A claim of no effect: each (frame, kind) cell of the quadric is decided by the equivalence test
of :mod:`selfcal.audit._decisions` on the median relative change of cond(B) against the margin
:data:`~selfcal.audit._remarks.MATERIAL_CHANGE` (shown when its interval lies below the margin,
refuted when above, a tie otherwise: failing to find a change shows nothing).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from selfcal.audit._config import KINDS, PLANES, AuditConfig
from selfcal.audit._decisions import decision_from_effect, tally, verdict_from_decisions
from selfcal.audit._finding import Finding, fmt_g, fmt_interval, fmt_pct
from selfcal.audit._intervals import (
    MEDIAN_RESAMPLES,
    bootstrap_indices,
    bootstrap_interval,
    shares_differ,
    wilson_interval,
)
from selfcal.audit._remarks import MATERIAL_CHANGE
from selfcal.audit._sweeps import (
    ordering_cell,
    run_point,
    run_points,
)

__all__ = ["claim_C10"]


# ------------------------------------------------------------------------ projective frame
def claim_C10(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    points = [run_point(cfg, "C10", None, **plane) for plane in PLANES.values()]
    results = dict(zip(PLANES, run_points(points), strict=True))
    base = results["paper"]
    idx = bootstrap_indices(cfg.seed, "C10-bootstrap", cfg.trials, MEDIAN_RESAMPLES)
    cells = []
    raw: dict[str, dict[str, Any]] = {"C10_quadric_per_trial": {"trial": np.arange(cfg.trials)}}
    for label, r in results.items():
        for kind in KINDS:
            raw["C10_quadric_per_trial"][f"{label}_{kind}"] = r[f"quadric_{kind}"]
            if label == "paper":
                continue
            for method in ("kruppa", "quadric"):
                change = np.abs(r[f"{method}_{kind}"] / base[f"{method}_{kind}"] - 1)
                order = ordering_cell(r, kind)
                paper_order = ordering_cell(base, kind)
                here = (order["quadric_larger"], order["trials"])
                there = (paper_order["quadric_larger"], paper_order["trials"])
                cells.append(
                    {
                        "plane": label,
                        "method": method,
                        "kind": kind,
                        "median_relative_change": float(np.median(change)),
                        "fraction_quadric_larger": order["fraction_quadric_larger"],
                        "fraction_quadric_larger_paper_plane": ordering_cell(base, kind)[
                            "fraction_quadric_larger"
                        ],
                        "median_relative_change_interval": list(
                            bootstrap_interval(change, lambda x: np.median(x, axis=-1), idx)[1:]
                        ),
                        "fraction_quadric_larger_interval": list(wilson_interval(*here)),
                        "fraction_quadric_larger_paper_plane_interval": list(
                            wilson_interval(*there)
                        ),
                        "share_moves": shares_differ(here, there),
                        "meaningful": order["meaningful"],
                    }
                )
    quadric = [c for c in cells if c["method"] == "quadric" and c["meaningful"]]
    for c in cells:
        low, high = c["median_relative_change_interval"]
        c["decision"] = (
            decision_from_effect(low, high, MATERIAL_CHANGE, "no effect")
            if c["method"] == "quadric" and c["meaningful"]
            else None
        )
    # a material change: the median change's bootstrap interval lies above MATERIAL_CHANGE
    affected = [c for c in quadric if c["decision"] == "refuted"]
    moved = [c for c in quadric if c["share_moves"]]
    counts = tally(c["decision"] for c in quadric)
    verdict = verdict_from_decisions(c["decision"] for c in quadric)
    summary = (
        "A does not involve a, d (Kruppa changes: "
        + fmt_g(max(c["median_relative_change"] for c in cells if c["method"] == "kruppa"))
        + "); the quadric condition number changes materially (> "
        + fmt_pct(MATERIAL_CHANGE)
        + f", lower 95 % bootstrap bound of the median) in {len(affected)} of {len(quadric)}"
        f" (frame, kind) cells and stays within it (upper bound; equivalence) in"
        f" {counts['shown']}, and the share of trials with cond(B) > cond(A) moves (disjoint"
        f" Wilson intervals) in {len(moved)}: "
        + "; ".join(
            f"{c['plane']} {c['kind']} {fmt_pct(c['fraction_quadric_larger_paper_plane'])}"
            f" ({fmt_interval(c['fraction_quadric_larger_paper_plane_interval'])}) ->"
            f" {fmt_pct(c['fraction_quadric_larger'])}"
            f" ({fmt_interval(c['fraction_quadric_larger_interval'])})"
            for c in quadric
        )
    )
    smallest = min((c["median_relative_change_interval"][0] for c in quadric), default=float("nan"))
    deciding = {
        "text": (
            f"cond(B) changes by over {fmt_pct(MATERIAL_CHANGE)} (lower 95 % bound of the median)"
            f" in {len(affected)} of {len(quadric)} frame cells, at least {fmt_pct(smallest)}; the"
            f" share moves in {len(moved)}."
        ),
        "smallest_lower_bound": smallest,
    }
    return Finding(
        "C10",
        "a and d may be any numbers: no effect on the results",
        "",
        verdict,
        summary,
        {
            "planes": PLANES,
            "cells": cells,
            "margin": MATERIAL_CHANGE,
            "decisions": counts,
            "deciding": deciding,
        },
        raw,
    )
