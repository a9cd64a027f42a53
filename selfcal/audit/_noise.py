"""The noise curves: claims C2 (section 4 (2), figure 2) and C4 (section 5 (2)).

Zero-mean Gaussian noise on the scale factors, 10 % to 150 % of the true value: do the mean and
the spread of cond(B) exceed those of cond(A) at every level, for 3 images (C2) and for 4 and 5
images (C4)? Each difference carries a paired bootstrap interval over the trials; a cell shows
the claim when every level's intervals lie above 0, and refutes it when some level has A larger
after Holm's correction across the cell's levels (selfcal.audit._intervals).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._random import trial_draws
from selfcal.audit._config import KINDS, AuditConfig
from selfcal.audit._decisions import decision_from_subtests, tally, verdict_from_decisions
from selfcal.audit._finding import Finding, fmt_pct
from selfcal.audit._intervals import (
    FAMILY_LEVEL,
    bootstrap_z_p_value,
    holm_adjusted,
    percentile_bounds,
)
from selfcal.audit._resampling import resample_counts, resampled_means_and_spreads
from selfcal.audit._sweeps import (
    at_rounding_level,
    run_noise_levels_point,
    run_points,
    settings_grid,
)

__all__ = ["claim_C2", "claim_C4", "BOOTSTRAP_RESAMPLES", "BOOTSTRAP_LEVEL"]


# ------------------------------------------------------------------------------ noisy scales
#: Bootstrap resamples for the sampling uncertainty of means and spreads over 100 trials.
BOOTSTRAP_RESAMPLES = 400
#: Two-sided level of the bootstrap intervals.
BOOTSTRAP_LEVEL = 0.95


def _resolved(
    pairs: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
    idx: NDArray[np.intp],
    counts: NDArray[np.float64],
) -> list[dict[str, Any]]:
    """For every pair (a, b) of runs: the signs (+1 B larger, -1 A larger, 0 unresolved) of
    the mean and std differences whose paired bootstrap interval excludes 0 (both methods see
    the same motions and scale errors), and the p-values of the differences from their
    bootstrap standard errors (for Holm's correction). The resamples' means and spreads of
    every run at once (:mod:`selfcal.audit._resampling`)."""
    values = np.stack([v for pair in pairs for v in pair], axis=1)
    means, spreads = resampled_means_and_spreads(values, idx, counts)
    out = []
    for j, (a, b) in enumerate(pairs):
        res: dict[str, Any] = {}
        for name, resampled, stat in (
            ("mean", means, lambda x: x.mean(axis=-1)),
            ("std", spreads, lambda x: x.std(axis=-1, ddof=1)),
        ):
            d = resampled[:, 2 * j + 1] - resampled[:, 2 * j]
            low, high = percentile_bounds(d, BOOTSTRAP_LEVEL)
            res[name] = 1 if low > 0 else (-1 if high < 0 else 0)
            res[f"p_{name}"] = bootstrap_z_p_value(float(stat(b) - stat(a)), d)
        out.append(res)
    return out


_SIDE_OF_SIGN = {1: "above", -1: "below", 0: "tie"}


def _decide(s: dict[str, list[Any]]) -> dict[str, Any]:
    """A cell's decision by the "every" test (selfcal.audit._decisions): "shown" if every
    level's mean and spread intervals lie above 0 (an intersection of tests: no correction
    needed), "refuted" if some level has A significantly larger after Holm's correction across
    the cell's levels and both statistics, else "tie"."""
    signs = list(s["mean_resolved"]) + list(s["std_resolved"])
    adjusted = holm_adjusted(list(s["p_mean"]) + list(s["p_std"]))
    holm = [g if q < FAMILY_LEVEL else 0 for g, q in zip(signs, adjusted, strict=True)]
    levels = len(s["mean_resolved"])
    mean_h, std_h = np.array(holm[:levels]), np.array(holm[levels:])
    decision = decision_from_subtests(
        [_SIDE_OF_SIGN[g] for g in signs], [_SIDE_OF_SIGN[g] for g in holm], "above"
    )
    return {
        "levels_mean_holm_quadric_larger": int(np.sum(mean_h > 0)),
        "levels_mean_holm_kruppa_larger": int(np.sum(mean_h < 0)),
        "levels_spread_holm_quadric_larger": int(np.sum(std_h > 0)),
        "levels_spread_holm_kruppa_larger": int(np.sum(std_h < 0)),
        "decision": decision,
    }


def _noise_sweep(cfg: AuditConfig, experiment: str, n_images: int) -> dict[str, Any]:
    grid = settings_grid(cfg, angles=False, translations=(1e-2, 1e2), planes=True)
    draws = trial_draws(
        cfg.seed,
        f"{experiment}-bootstrap",
        "indices",
        0,
        (cfg.trials,),
        0,
        BOOTSTRAP_RESAMPLES,
        "uniform",
    )
    idx = np.minimum((draws * cfg.trials).astype(np.intp), cfg.trials - 1)
    counts = resample_counts(idx, cfg.trials)
    cells = []
    curves: dict[str, Any] = {}
    default_runs: dict[str, list[dict[str, Any]]] = {}
    levels = [(level, law) for law in cfg.noise_laws for level in cfg.noise_levels]
    points = [(g, law, level) for g in range(len(grid)) for level, law in levels]
    every = [
        result
        for results in run_points(
            [run_noise_levels_point(cfg, experiment, setting, levels, n_images=n_images) for setting in grid]
        )
        for result in results
    ]
    by_point = dict(zip(points, every, strict=True))
    for g, setting in enumerate(grid):
        keys = [
            (law, level, kind)
            for law in cfg.noise_laws
            for level in cfg.noise_levels
            for kind in KINDS
        ]
        runs = [by_point[(g, law, level)] for law, level, _ in keys]
        pairs = [(r[f"kruppa_{k}"], r[f"quadric_{k}"]) for r, (_, _, k) in zip(runs, keys, strict=True)]
        resolved = dict(zip(keys, _resolved(pairs, idx, counts), strict=True))
        for law in cfg.noise_laws:
            level_runs = []
            stats_by_kind: dict[str, dict[str, list[float]]] = {
                k: {
                    "mean_kruppa": [],
                    "mean_quadric": [],
                    "std_kruppa": [],
                    "std_quadric": [],
                    "rounding_kruppa": [],
                    "rounding_quadric": [],
                    "mean_resolved": [],
                    "std_resolved": [],
                    "p_mean": [],
                    "p_std": [],
                }
                for k in KINDS
            }
            for level in cfg.noise_levels:
                r = by_point[(g, law, level)]
                level_runs.append(r)
                for kind in KINDS:
                    s = stats_by_kind[kind]
                    for m in ("kruppa", "quadric"):
                        v = r[f"{m}_{kind}"]
                        s[f"mean_{m}"].append(float(np.mean(v)))
                        s[f"std_{m}"].append(float(np.std(v, ddof=1)))
                        s[f"rounding_{m}"].append(at_rounding_level(v))
                    res = resolved[(law, level, kind)]
                    s["mean_resolved"].append(res["mean"])
                    s["std_resolved"].append(res["std"])
                    s["p_mean"].append(res["p_mean"])
                    s["p_std"].append(res["p_std"])
            for kind in KINDS:
                s = stats_by_kind[kind]
                mean_b = np.array(s["mean_quadric"]) > np.array(s["mean_kruppa"])
                std_b = np.array(s["std_quadric"]) > np.array(s["std_kruppa"])
                both = mean_b & std_b
                rounding = max(max(s["rounding_kruppa"]), max(s["rounding_quadric"]))
                cells.append(
                    {
                        "setting": setting.to_json(),
                        "noise_law": law,
                        "kind": kind,
                        "n_images": n_images,
                        "levels": len(cfg.noise_levels),
                        "levels_mean_quadric_larger": int(mean_b.sum()),
                        "levels_spread_quadric_larger": int(std_b.sum()),
                        "levels_both_larger": int(both.sum()),
                        "levels_mean_resolved_quadric_larger": int(
                            np.sum(np.array(s["mean_resolved"]) > 0)
                        ),
                        "levels_mean_resolved_kruppa_larger": int(
                            np.sum(np.array(s["mean_resolved"]) < 0)
                        ),
                        "levels_spread_resolved_quadric_larger": int(
                            np.sum(np.array(s["std_resolved"]) > 0)
                        ),
                        "levels_spread_resolved_kruppa_larger": int(
                            np.sum(np.array(s["std_resolved"]) < 0)
                        ),
                        "holds": bool(both.all()),
                        **_decide(s),
                        "meaningful": rounding < 0.5,
                    }
                )
                if setting.is_default:
                    default_runs[law] = level_runs
                    curves[f"{law}_{kind}"] = {
                        "level": list(cfg.noise_levels),
                        **{
                            k: v
                            for k, v in s.items()
                            if not k.startswith(("rounding", "mean_res", "std_res", "p_"))
                        },
                    }
    return {"cells": cells, "curves": curves, "default_runs": default_runs}


def _claim_noise(cfg: AuditConfig, cid: str, counts: tuple[int, ...]) -> Finding:
    evidence: dict[str, Any] = {"per_image_count": {}, "curves": {}}
    raw: dict[str, dict[str, Any]] = {}
    confirm: dict[str, list[dict[str, Any]]] = {}
    cells = []
    for n in counts:
        sweep = _noise_sweep(cfg, cid, n)
        cells.extend(sweep["cells"])
        evidence["per_image_count"][str(n)] = sweep["cells"]
        evidence["curves"][str(n)] = sweep["curves"]
        for name, curve in sweep["curves"].items():
            raw[f"{cid}_noise_curve_n{n}_{name}"] = curve
        for law, runs in sweep["default_runs"].items():
            confirm[f"{n} images, {law} law"] = runs
    meaningful = [c for c in cells if c["meaningful"]]
    verdict = verdict_from_decisions(c["decision"] for c in meaningful)
    decided = tally(c["decision"] for c in meaningful)
    default = [c for c in cells if c["setting"]["factor"] == "default" and c["noise_law"] == "std"]
    parts = [
        f"n={c['n_images']} {c['kind']}: mean {c['levels_mean_quadric_larger']}/{c['levels']},"
        f" spread {c['levels_spread_quadric_larger']}/{c['levels']} levels (resolved by a"
        f" {fmt_pct(BOOTSTRAP_LEVEL)} bootstrap: B larger {c['levels_mean_resolved_quadric_larger']}"
        f"/{c['levels_spread_resolved_quadric_larger']}, A larger"
        f" {c['levels_mean_resolved_kruppa_larger']}/{c['levels_spread_resolved_kruppa_larger']};"
        f" after Holm A larger {c['levels_mean_holm_kruppa_larger']}"
        f"/{c['levels_spread_holm_kruppa_larger']}: {c['decision']})"
        for c in default
    ]
    summary = (
        f"{' and '.join(map(str, counts))} images, noisy scales: 'mean and spread of cond(B) exceed"
        f" those of cond(A) at every level' is shown (every level's paired {fmt_pct(BOOTSTRAP_LEVEL)}"
        f" bootstrap interval above 0) in {decided['shown']}, refuted (A larger at some level after"
        f" Holm across the cell's levels) in {decided['refuted']} and a tie in {decided['tie']} of"
        f" {len(meaningful)} meaningful (setting, noise law, kind) cells (point estimates: holds in"
        f" {sum(c['holds'] for c in meaningful)}); at the paper's setting (std law) B larger in "
        + "; ".join(parts)
    )
    evidence["decisions"] = decided

    def names(decision: str) -> str:
        picked = [c for c in default if c["meaningful"] and c["decision"] == decision]
        return ", ".join(f"n={c['n_images']} {c['kind']}" for c in picked) or "no kind"

    evidence["deciding"] = {
        "text": (
            f"At the paper's setting (std law) the claim is shown for {names('shown')}, refuted"
            f" for {names('refuted')} (paired {fmt_pct(BOOTSTRAP_LEVEL)} bootstrap; Holm across"
            " levels)."
        ),
        "decisions": decided,
    }
    title = {
        "C2": "3 images, noisy scales: mean and variance of cond(B) exceed those of cond(A)",
        "C4": "4 and 5 images, noisy scales: as C2",
    }[cid]
    return Finding(cid, title, "", verdict, summary, evidence, raw, confirm_runs=confirm)


def claim_C2(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    return _claim_noise(cfg, "C2", (cfg.images,))


def claim_C4(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    return _claim_noise(cfg, "C4", (4, 5))
