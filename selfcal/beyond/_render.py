"""Figures and the Markdown section of the beyond-the-paper study (read data only)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from selfcal.audit._intervals import CONFIDENCE as INTERVAL_CONFIDENCE
from selfcal.beyond._gauge import GAUGES
from selfcal.beyond._report import fmt, save_figure
from selfcal.images._refine import REFINE_METHOD

__all__ = ["figure_error_vs_noise", "figure_condition_vs_error", "gauge_table_markdown", "markdown"]

_LABEL = {
    "kruppa": "Kruppa (pixels)",
    "kruppa_n": "Kruppa (normalised)",
    "quadric": "dual quadric (pixels)",
    "quadric_n": "dual quadric (normalised)",
}
_COLOR = {"kruppa": "tab:blue", "kruppa_n": "tab:cyan", "quadric": "tab:red", "quadric_n": "tab:orange"}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_error_vs_noise(path: Path, summaries: dict[str, dict[str, Any]], runs: dict[str, Any]) -> None:
    """Median (band: quartiles) relative calibration error and failure rate against pixel noise."""
    plt = _plt()
    configs = list(runs)
    fig, axes = plt.subplots(len(configs), 3, figsize=(15, 4.6 * len(configs)), squeeze=False,
                             layout="constrained")
    for r, cname in enumerate(configs):
        levels = runs[cname]["meta"]["levels"]
        for c, stage in enumerate(("linear", "refined")):
            ax = axes[r, c]
            for m in runs[cname]["meta"]["methods"]:
                cells = [summaries[cname][f"{m}/{stage}/{lv:g}"] for lv in levels]
                med = np.array([np.nan if x["median"] is None else x["median"] for x in cells])
                lo = np.array([np.nan if x["q25"] is None else x["q25"] for x in cells])
                hi = np.array([np.nan if x["q75"] is None else x["q75"] for x in cells])
                ax.plot(levels, med, "o-", color=_COLOR[m], label=_LABEL[m])
                ax.fill_between(levels, lo, hi, color=_COLOR[m], alpha=0.15)
            ax.set_yscale("log")
            ax.set_xlabel("pixel noise sigma (px)")
            ax.set_ylabel("relative calibration error (RMS of 5 params / f)")
            ax.set_title(f"{cname} rig: {stage} step (median, quartile band)")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
        ax = axes[r, 2]
        for m in runs[cname]["meta"]["methods"]:
            for stage, style in (("linear", "o-"), ("refined", "s--")):
                rate = [summaries[cname][f"{m}/{stage}/{lv:g}"]["failure_rate"] for lv in levels]
                ax.plot(levels, rate, style, color=_COLOR[m], label=f"{_LABEL[m]}, {stage}")
        ax.set_xlabel("pixel noise sigma (px)")
        ax.set_ylabel("failure rate (C or Omega* not PSD / not finite)")
        ax.set_title(f"{cname} rig: failures")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    save_figure(fig, path)
    plt.close(fig)


def figure_condition_vs_error(path: Path, runs: dict[str, Any], corr: dict[str, Any], level: float) -> None:
    """Per-trial condition number (effective kind) against the linear-step error at one level."""
    plt = _plt()
    methods = next(iter(runs.values()))["meta"]["methods"]
    fig, axes = plt.subplots(2, len(methods), figsize=(4.4 * len(methods), 8), squeeze=False,
                             layout="constrained")
    markers = ["o", "^", "s"]
    for r, source in enumerate(("paper", "estimated")):
        for c, m in enumerate(methods):
            ax = axes[r, c]
            shown = 0
            for k, (cname, data) in enumerate(runs.items()):
                sel = data["level"] == level
                side = "kruppa" if m.startswith("kruppa") else "quadric"
                col = (f"cond_paper_{side}_effective" if source == "paper"
                       else f"cond_est_{m}_effective")
                x = data[col][sel]
                y = data[f"err_linear_{m}_relative"][sel]
                ok = np.isfinite(y) & np.isfinite(x) & (y > 0) & (x > 0)
                shown += int(np.sum(ok))
                res = corr.get(f"{cname}/{m}/linear/{source}/effective", {})
                ax.scatter(x[ok], y[ok], s=12, marker=markers[k % 3], alpha=0.6,
                           label=f"{cname}: rho = {fmt(res.get('rho'), 2)} [{fmt(res.get('low'), 2)}, {fmt(res.get('high'), 2)}]")
            if shown:
                ax.set_xscale("log")
                ax.set_yscale("log")
            else:
                ax.text(0.5, 0.5, "no trial with a K", ha="center", va="center", transform=ax.transAxes)
            ax.set_xlabel(f"effective condition number ({source} matrix)")
            ax.set_ylabel("linear-step relative error")
            ax.set_title(f"{_LABEL[m]}, sigma = {level:g} px", fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7, title="stratified rho, all sigma > 0", title_fontsize=7)
    save_figure(fig, path)
    plt.close(fig)


def _gauge_cell(cell: dict[str, Any]) -> str:
    if cell["invariant"]:
        return "invariant"
    return f"x{fmt(cell['median_fold_min'], 3)} .. x{fmt(cell['median_fold_max'], 3)}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def _status_lines(runs: dict[str, Any]) -> list[str]:
    """Why a linear step gave no K, per rig, route and noise level (the trials' statuses)."""
    lines = [
        "The linear steps estimate their scales by solving the scale-free equations (the conic or"
        " dual quadric that minimises the squared sines between the two sides of every equation,"
        " from several starts; `selfcal.images`), then take the paper's linear step at those"
        " scales. A trial has no K when the capture is critical (the solutions form a family),"
        " near-critical (the data's inconsistency reaches the gap that separates the solution from"
        " a family), ambiguous (another camera's conic fits as well), inconsistent (no conic fits"
        " within the noise), not converged, or not definite. Trials of each rig, route and noise"
        " level by status:",
        "",
    ]
    header = ["rig", "route"]
    rows = []
    for cname, data in runs.items():
        levels = data["meta"]["levels"]
        header = ["rig", "route"] + [f"{lv:g} px" for lv in levels]
        for m in data["meta"]["methods"]:
            row = [cname, m]
            for lv in levels:
                status = np.asarray(data[f"status_linear_{m}"])[np.asarray(data["level"]) == lv]
                names, counts = np.unique(status.astype(str), return_counts=True)
                row.append(", ".join(f"{c} {n}" for n, c in sorted(zip(names, counts, strict=True),
                                                                     key=lambda p: (p[0] != "ok", p[0]))))
            rows.append(row)
    return lines + _table(header, rows) + [""]


def gauge_table_markdown(table: dict[str, Any]) -> str:
    """The gauge table (B3) as Markdown.

    Parameters
    ----------
    table : dict
        ``selfcal.beyond._gauge.invariance_table`` output: ``cells[measure][gauge]`` with
        ``invariant`` and the range of the median fold change, and ``share[kind/scales][gauge]``
        with the range of the share of trials with cond(B) > cond(A) and ``flips``.

    Returns
    -------
    str
        One row per measure (method/kind/scales), then one row per share; one column per gauge.
    """
    rows = [[m] + [_gauge_cell(table["cells"][m][g]) for g in GAUGES] for m in table["cells"]]
    for key, row in table["share"].items():
        rows.append([f"share cond(B) > cond(A), {key}"] + [
            f"{fmt(row[g]['min'], 2)} .. {fmt(row[g]['max'], 2)}" + (" **FLIPS**" if row[g]["flips"] else "")
            for g in GAUGES])
    return "\n".join(_table(["measure (method/kind/scales)"] + list(GAUGES), rows))


def _verdict_lines(finding: dict[str, Any]) -> list[str]:
    return [f'<a id="{finding["id"].lower()}"></a>', "",
            f"*{finding['id']}*: {finding['statement']} **Verdict: {finding['verdict']}.** {finding['summary']}", ""]


def markdown(ctx: dict[str, Any]) -> str:
    """The "Beyond the paper" section; every number comes from ``ctx`` (the computed data)."""
    f = ctx["findings"]
    runs, summaries, corr = ctx["runs"], ctx["summaries"], ctx["correlations"]
    lines = ["## Beyond the paper", ""]
    lines += [
        f"Seed {ctx['seed']}{' (quick run)' if ctx['quick'] else ''}. The paper judges robustness by a condition"
        " number alone, without image noise and with the scale factors given. Here both routes run end to end"
        " on synthetic images: random 3D points seen by every camera, Gaussian pixel noise, F from OpenCV's"
        " eight-point (`cv2.findFundamentalMat`, `FM_8POINT`) on all image pairs, a projective reconstruction"
        " (canonical cameras from F12, triangulation, resection, "
        f"{ctx['reconstruction_rounds']} rounds of re-triangulation and re-resection), the scale factors"
        " estimated (not given), linear steps, then a trust-region least-squares refinement"
        f" (`scipy.optimize.least_squares`, method `{REFINE_METHOD}`) on each route's own scale-free residuals.",
        "",
        "Rigs: " + "; ".join(
            f"**{c}**: {runs[c]['meta']['config']['n_images']} images of {runs[c]['meta']['config']['width']}x"
            f"{runs[c]['meta']['config']['height']} px, K = {runs[c]['meta']['config']['K']}, "
            f"{runs[c]['meta']['config']['n_points']} points, {runs[c]['meta']['trials']} trials per noise level"
            for c in runs) + ". Noise levels (px): " + ", ".join(fmt(v) for v in next(iter(runs.values()))["meta"]["levels"]) + ".",
        "",
        "Verdicts of the statement each finding names, by the audit's one decision table (section"
        " [Intervals and corrections](#intervals-and-corrections)); a failed estimate counts as the"
        " largest error in every comparison.",
        "",
    ]
    lines += _status_lines(runs)
    by_id = {x["id"]: x for x in f}
    # B1
    lines += ["### B1: does the paper's condition number predict the calibration error?", ""]
    lines += _verdict_lines(by_id["B1"])
    lines += [
              f"Stratified Spearman rho (ranks within each noise level > 0, pooled) between a trial's condition"
              f" number (row-normalised, as the paper) and its linear-step relative error (failures rank worst),"
              f" with a {ctx['confidence']:.0%} bootstrap interval ({ctx['resamples']} resamples). `paper`: the"
              " paper's A (pairs (1, k), exact s) and B (exact P, s' = 1, its H) of the trial's motion;"
              " `estimated`: the matrix whose null vector the linear step took.", ""]
    rows = []
    for key, v in corr.items():
        cname, m, stage, source, kind = key.split("/")
        if stage != "linear":
            continue
        rows.append([cname, _LABEL[m], source, kind, f"{fmt(v['rho'], 2)} [{fmt(v['low'], 2)}, {fmt(v['high'], 2)}]", str(v["n"])])
    lines += _table(["rig", "method", "matrix", "kind", "rho [95% CI]", "trials"], rows)
    lines += ["", "![condition number vs error](" + ctx["figures"]["scatter"] + ")", ""]
    # B2 / B5
    lines += ["### B2 and B5: which route calibrates better, and does normalisation matter?", ""]
    lines += _verdict_lines(by_id["B2"]) + _verdict_lines(by_id["B5"])
    lines += [
              "Median relative error (RMS of the five parameters over the mean focal length; a failure,"
              " no K, counts as the largest error, `fail` where the median is one);"
              f" in parentheses the failures with their Wilson {INTERVAL_CONFIDENCE:.0%} interval (no K: a"
              " critical, near-critical or ambiguous capture, no solution within the noise, no"
              " positive-definite C) and the share not converged (linear: the scale-free equations'"
              " iteration; refined: the least-squares"
              " refinement within its evaluation cap, the last iterate kept).", ""]
    for cname, data in runs.items():
        levels = data["meta"]["levels"]
        rows = []
        for m in data["meta"]["methods"]:
            for stage in ("linear", "refined"):
                cells = [summaries[cname][f"{m}/{stage}/{lv:g}"] for lv in levels]
                rows.append([_LABEL[m], stage] + [
                    f"{'fail' if c['median'] is None else fmt(c['median'], 2)}"
                    f" ({c['failures']['failures']}/{c['failures']['trials']}"
                    f" [{fmt(c['failures']['interval'][0], 2)}, {fmt(c['failures']['interval'][1], 2)}];"
                    f" {fmt(c['nonconvergence_rate'], 2)})"
                    for c in cells])
        lines += [f"**{cname} rig**", ""]
        lines += _table(["method", "step"] + [f"sigma = {fmt(lv)} px" for lv in levels], rows)
        lines.append("")
    lines += ["![error vs noise](" + ctx["figures"]["error"] + ")", ""]
    # B3
    lines += ["### B3: is the comparison intrinsic? Gauge study", ""]
    lines += _verdict_lines(by_id["B3"])
    lines += [
              f"The paper's setting (3 images, {ctx['gauge_settings']['trials']} trials of `selfcal.simulate`),"
              " exact scales and scales with 10% noise. Each cell: `invariant` (every trial within "
              f"{ctx['gauge_settings']['tolerance']}) or the range over the gauge's options of the median fold"
              " change of the condition number. Last rows: the share of trials with cond(B) > cond(A)"
              f" over the options (FLIPS: two options whose {INTERVAL_CONFIDENCE:.0%} Wilson intervals lie on"
              " opposite sides of 1/2).", ""]
    lines += gauge_table_markdown(ctx["gauge_table"]).splitlines()
    lines.append("")
    # B4
    b4 = next(x for x in f if x["id"] == "B4")["evidence"]
    pl = b4["poselib"]
    lines += ["### B4: cross-checks with OpenCV and PoseLib", ""]
    lines += _verdict_lines(by_id["B4"])
    rows = [[src, str(v["both_finite"]), fmt(v["max_rel_difference"], 2), fmt(v["median_rel_difference"], 2),
             fmt(v["median_rel_error_selfcal"], 2), fmt(v["median_rel_error_poselib"], 2),
             str(v["selfcal_failures"]), str(v["poselib_failures"])] for src, v in pl.items()]
    lines += _table(["F from", "trials (both finite)", "max rel. diff", "median rel. diff", "selfcal median error",
                     "PoseLib median error", "selfcal failures", "PoseLib failures"], rows)
    lines += ["", f"Tolerance at zero noise: {fmt(b4['agreement_tol'], 2)} relative (sqrt(eps)); componentwise"
              f" condition number of the focal length: median {fmt(pl['exact'].get('kappa_median'), 3)}, max"
              f" {fmt(pl['exact'].get('kappa_max'), 3)}.", ""]
    rows = [[k, fmt(v["max_opencv_vs_ours"], 2), fmt(v["max_opencv_vs_ours_float32_input"], 2), fmt(v["median_F_error"], 2)]
            for k, v in b4["fundamental"].items()]
    lines += _table(["rig / sigma", "max dist OpenCV vs ours", "same, ours on float32-rounded points", "median dist to true F"], rows)
    zero = b4["zero_noise_with_our_eight_point"]
    if zero:
        lines += ["", "Zero noise with our float64 eight-point instead of OpenCV's (float32 input), refined: " + "; ".join(
            f"{_LABEL[m]} max relative error {fmt(v['max_rel_error'], 2)}" for m, v in zero.items()) + "."]
    lines.append("")
    return "\n".join(lines) + "\n"
