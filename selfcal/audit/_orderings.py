"""The orderings at exact scale factors: claims C1 (section 4 (1), figure 1) and C3 (section 5 (1)).

"cond(B) > cond(A) in every trial" for 3 images (C1) and for 4 and 5 images (C3), judged per
(setting, kind) cell over every open choice of the paper, at exact scale factors. A cell is
shown when cond(B) > cond(A) in every trial and refuted by a trial with cond(B) < cond(A) (the
"every" test of :mod:`selfcal.audit._decisions`); the cells make the verdict by the audit's one
table. Each cell's share also carries its Wilson interval, its majority (raw and after Holm's
correction across the claim's cells) and the upper bound on the failure rate its count supports.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from selfcal.audit._config import KINDS, AuditConfig
from selfcal.audit._decisions import decision_every_trial, tally, verdict_from_decisions
from selfcal.audit._finding import Finding, fmt_interval, fmt_pct, fmt_rate
from selfcal.audit._intervals import (
    CONFIDENCE,
    failure_upper_bound,
    holm_sides,
    share_record,
)
from selfcal.audit._sweeps import (
    ROUNDING_FLOOR_COND,
    ordering_cell,
    run_point,
    run_points,
    settings_grid,
)

__all__ = ["claim_C1", "claim_C3", "MAJORITY"]

#: The majority of a cell from the side of 1/2 its Wilson interval lies on.
MAJORITY = {"above": "B larger", "below": "A larger", "tie": "tie"}


# --------------------------------------------------------------------------------- orderings
def _ordering_sweep(cfg: AuditConfig, experiment: str, n_images: int) -> dict[str, Any]:
    """Per (setting, kind): does cond(B) > cond(A) hold in every trial, at exact scales?"""
    cells = []
    raw_default: dict[str, Any] = {}
    grid = settings_grid(cfg)
    results = run_points([run_point(cfg, experiment, s, n_images=n_images) for s in grid])
    for setting, result in zip(grid, results, strict=True):
        if setting.is_default:
            default_run = result
            raw_default = {
                "trial": np.arange(cfg.trials),
                **{f"{m}_{k}": result[f"{m}_{k}"] for m in ("kruppa", "quadric") for k in KINDS},
            }
        for kind in KINDS:
            cell = ordering_cell(result, kind)
            cell.update(
                setting=setting.to_json(),
                holds=cell["quadric_larger"] == cell["trials"],
                decision=every_trial_decision(cell),
            )
            cells.append(cell)
    return {"cells": cells, "raw_default": raw_default, "default_run": default_run}


def every_trial_decision(cell: dict[str, Any]) -> str:
    """A cell of "cond(B) > cond(A) in every trial": shown when it holds in every trial, refuted
    by a trial with cond(B) < cond(A) (exact orderings: the certified recomputation confirms
    them), a tie when the only exceptions are equal values."""
    return decision_every_trial(cell["quadric_larger"], cell["kruppa_larger"], cell["trials"])


def _add_intervals(cells: list[dict[str, Any]]) -> dict[str, Any]:
    """Wilson interval, majority (raw and Holm across the meaningful cells) and the bound on
    the failure rate that each cell's count supports; returns the tallies of the majorities."""
    meaningful = [c for c in cells if c["meaningful"]]
    sides = {}
    for c in cells:
        record = share_record(c["quadric_larger"], c["trials"])
        sides[id(c)] = record["side"]
        failures = c["trials"] - c["quadric_larger"]
        c.update(
            share_interval=record["interval"],
            p_value=record["p_value"],
            majority=MAJORITY[record["side"]],
            failures=failures,
            failure_upper_bound=failure_upper_bound(failures, c["trials"]),
            majority_holm=None,
        )
    adjusted = holm_sides([sides[id(c)] for c in meaningful], [c["p_value"] for c in meaningful])
    for c, side in zip(meaningful, adjusted, strict=True):
        c["majority_holm"] = MAJORITY[side]
    return {
        "raw": {m: sum(c["majority"] == m for c in meaningful) for m in MAJORITY.values()},
        "holm": {m: sum(c["majority_holm"] == m for c in meaningful) for m in MAJORITY.values()},
        "cells": len(meaningful),
    }


def _ordering_summary(
    cells: list[dict[str, Any]], n_text: str, tallies: dict[str, Any]
) -> tuple[str, str, dict[str, Any]]:
    meaningful = [c for c in cells if c["meaningful"]]
    verdict = verdict_from_decisions(c["decision"] for c in meaningful)
    held = [c for c in meaningful if c["holds"]]
    default = [c for c in cells if c["setting"]["factor"] == "default"]
    several = len({c["n_images"] for c in cells}) > 1
    parts = []
    for c in default:
        label = f"n={c['n_images']} {c['kind']}" if several else c["kind"]
        if not c["meaningful"]:
            parts.append(
                f"{label}: ill-posed (sigma_min at rounding level in"
                f" {fmt_pct(max(c['rounding_level_kruppa'], c['rounding_level_quadric']))} of trials)"
            )
        else:
            parts.append(
                f"{label}: cond(B) > cond(A) in {c['quadric_larger']}/{c['trials']}"
                f" ({fmt_interval(c['share_interval'])}, {c['majority']})"
            )
    bound = max((c["failure_upper_bound"] for c in held), default=None)
    summary = (
        f"{n_text}, exact scales: 'cond(B) > cond(A) in every trial' holds in {len(held)} of"
        f" {len(meaningful)} meaningful (setting, kind) cells"
        + (
            f" (each supports a failure rate below {fmt_rate(bound)} at {fmt_pct(CONFIDENCE)},"
            " no less)"
            if bound is not None
            else ""
        )
        + "; at the paper's setting "
        + "; ".join(parts)
        + f"; majority per cell (Wilson {fmt_pct(CONFIDENCE)}, Holm across the"
        f" {tallies['cells']} cells, raw in brackets): "
        + ", ".join(f"{m} {tallies['holm'][m]} ({tallies['raw'][m]})" for m in MAJORITY.values())
    )
    weakest = min((c for c in default if c["meaningful"]), key=lambda c: c["quadric_larger"])
    deciding = {
        "text": (
            f"At the paper's setting cond(B) > cond(A) in {weakest['quadric_larger']}/"
            f"{weakest['trials']} trials, {weakest['kind']} kind ({fmt_interval(weakest['share_interval'])}"
            f"{', a tie' if weakest['majority'] == 'tie' else ''}); every trial in {len(held)} of"
            f" {len(meaningful)} cells."
        ),
        "kind": weakest["kind"],
        "n_images": weakest["n_images"],
        "count": weakest["quadric_larger"],
        "trials": weakest["trials"],
        "interval": weakest["share_interval"],
    }
    return verdict, summary, deciding


def _claim_ordering(cfg: AuditConfig, cid: str, counts: tuple[int, ...]) -> Finding:
    evidence: dict[str, Any] = {"per_image_count": {}}
    raw: dict[str, dict[str, Any]] = {}
    confirm: dict[str, list[dict[str, Any]]] = {}
    all_cells = []
    for n in counts:
        sweep = _ordering_sweep(cfg, cid, n)
        for cell in sweep["cells"]:
            cell["n_images"] = n
        all_cells.extend(sweep["cells"])
        evidence["per_image_count"][str(n)] = sweep["cells"]
        raw[f"{cid}_per_trial_n{n}"] = sweep["raw_default"]
        confirm[f"{n} images, exact scales"] = [sweep["default_run"]]
    n_text = " and ".join(str(n) for n in counts) + " images"
    tallies = _add_intervals(all_cells)
    verdict, summary, deciding = _ordering_summary(all_cells, n_text, tallies)
    evidence["rounding_floor_cond"] = ROUNDING_FLOOR_COND
    evidence["majorities"] = tallies
    evidence["decisions"] = tally(c["decision"] for c in all_cells if c["meaningful"])
    evidence["deciding"] = deciding
    title = {
        "C1": "3 images, exact scales: cond(B) > cond(A) in every trial",
        "C3": "4 and 5 images, exact scales: cond(B) > cond(A) always",
    }[cid]
    return Finding(cid, title, "", verdict, summary, evidence, raw, confirm_runs=confirm)


def claim_C1(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    return _claim_ordering(cfg, "C1", (cfg.images,))


def claim_C3(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    return _claim_ordering(cfg, "C3", (4, 5))
