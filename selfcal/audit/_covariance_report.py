"""The report section of finding B7 and of the re-judgement of C14 (tables, sentences, the
figure of predicted / observed error against the aim spread) and the audit stage that writes
them, all read from the data of :mod:`selfcal.audit._covariance` and the verdicts of
:mod:`selfcal.audit._covariance_findings`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from selfcal.audit._covariance import (
    MAD_TO_SIGMA,
    METHODS,
    RATIO_BAND,
    SAME_MINIMUM_TOL,
    ZERO_NOISE_TOL,
)
from selfcal.audit._covariance_findings import (
    FIGURE,
    RHO_TARGET,
    VALIDATION_MAX_SIGMA,
    covariance_findings,
    ratio_record,
)
from selfcal.audit._finding import fmt_count, fmt_rate
from selfcal.audit._intervals import (
    MEDIAN_RESAMPLES,
)
from selfcal.beyond._stats import BOOTSTRAP_RESAMPLES, CONFIDENCE

__all__ = [
    "covariance_markdown",
    "covariance_stage",
    "plot_covariance",
    "ratio_record",
    "covariance_findings",
]


def _fmt(v: float | None, digits: int = 2) -> str:
    return "n/a" if v is None else f"{v:.{digits}f}"


def _pct(v: float | None) -> str:
    return "n/a" if v is None else fmt_rate(v)


def _failures(f: dict[str, Any]) -> str:
    return f"{f['failures']}/{f['trials']} [{_pct(f['interval'][0])}, {_pct(f['interval'][1])}]"


def _ratio(record: dict[str, Any], failures: dict[str, Any]) -> str:
    """A ratio predicted / observed for a table: "0 (failures)" where the failures, the largest
    errors, make the observed RMS infinite."""
    if record["ratio"] == 0 and failures["failures"]:
        return "0 (failures)"
    return _fmt(record["ratio"])


def _breakdown(data: dict[str, Any], validation: dict[str, Any], spread: dict[str, Any],
               zero_noise: dict[str, Any]) -> str:
    """Where first order breaks down: the validation cells whose ratio misses the band, by
    method and noise level; then, across geometries, against the aim spread."""
    outside = [c for c in validation["cells"] if c["rms"]["decision"] == "refuted"]
    parts = []
    for method in METHODS:
        hit = [c for c in outside if c["method"] == method]
        if hit:
            where = ", ".join(f"{c['rig']} at {c['sigma']} px (ratio {_ratio(c['rms'], c['failures'])})" for c in hit)
            parts.append(f"{method}: {where}")
    first = (
        "In the validation no cell's ratio lies outside the band."
        if not outside else
        "In the validation the ratio lies outside the band (its interval wholly outside) for "
        + "; ".join(parts) + "."
    )
    rows = []
    for key, s in spread.items():
        rows.append(
            f"{key.replace('_', ', ')}: first order fits in {s['shown']}, misses in {s['refuted']},"
            f" neither in {s['tie']} of {s['judged']} geometries (median aim spread"
            f" {_fmt(s['median_spread_within'])} where it fits, {_fmt(s['median_spread_outside'])}"
            " where it misses)"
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
    by_cell = {(c["rig"], c["method"], c["sigma"]): c for c in v["cells"]}
    lines = [
        '<a id="b7"></a>',
        "",
        "## B7: the predicted error (first-order covariance of K) and C14 re-judged",
        "",
        f"**B7** ({summary['B7']['verdict']}): {summary['B7']['statement']} {summary['B7']['summary']}.",
        "",
        f"Validation: the rig's first geometry, {size['validation_draws']} noise draws per (rig,"
        f" method, sigma), the same standard-normal draws at every sigma. Ranking:"
        f" {size['geometries']} geometries per rig, {size['ranking_draws']} draws each at"
        f" {data['ranking_sigma']} px. A draw without an estimate (a failure) is the largest error"
        f" in every ratio and decision; failures carry Wilson {CONFIDENCE:.0%} intervals, ratios"
        f" percentile bootstrap intervals over the draws ({MEDIAN_RESAMPLES} resamples), rho a"
        f" bootstrap interval ({BOOTSTRAP_RESAMPLES} resamples), shares of geometries (independent"
        " draws) Wilson intervals.",
        "",
        f"First order against Monte Carlo: the ratio predicted / observed RMS error of fx lies in"
        f" {RATIO_BAND} (equivalence: its interval inside the band) in {v['rms']['shown']}, outside"
        f" it in {v['rms']['refuted']} and neither in {v['rms']['tie']} of {v['cells_judged']} cells"
        f" up to {VALIDATION_MAX_SIGMA} px ({v['rms_verdict']} by the decision table). The cells come"
        f" from {fmt_count(v['geometries'], 'geometry', 'geometries')}, each with one set of draws"
        " rescaled across sigma, not independent samples: the counts carry no interval."
        f" {v['undefined_cells']} cells have no prediction (the chain has no derivative there).",
        "",
        f"The RMS error counts the bias as well as the spread. Against the robust spread of the"
        f" errors ({MAD_TO_SIGMA:.4f} times their median absolute deviation from the median, the"
        f" Gaussian standard deviation where the errors are Gaussian; a failure deviates the most),"
        f" the first-order prediction lies in the band in {v['robust']['shown']}, outside it in"
        f" {v['robust']['refuted']} and neither in {v['robust']['tie']} of {v['cells_judged']} cells"
        f" ({v['robust_verdict']}).",
        "",
        _breakdown(data, v, summary["spread"], summary["zero_noise"]),
        "",
        "| rig | aim spread | method | sigma (px) | predicted | observed RMS (draws with an estimate) |"
        " failures [CI] | ratio | CI | fits | median error | robust spread | ratio | CI | fits |"
        " error at zero noise |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in data["cells"]:
        j = by_cell[(c["rig"], c["method"], c["sigma"])]
        lines.append(
            f"| {c['rig']} | {c['aim_spread']:.2f} | {c['method']} | {c['sigma']} |"
            f" {_fmt(c['predicted_rms_fx'])} | {_fmt(c['observed_rms_fx'])} | {_failures(j['failures'])} |"
            f" {_ratio(j['rms'], j['failures'])} | [{_fmt(j['rms']['low'])}, {_fmt(j['rms']['high'])}] |"
            f" {j['rms']['decision'] or 'n/a'} | {_fmt(c['median_error'])} | {_fmt(c['robust_spread'])} |"
            f" {_fmt(j['robust']['ratio'])} | [{_fmt(j['robust']['low'])}, {_fmt(j['robust']['high'])}] |"
            f" {j['robust']['decision'] or 'n/a'} | {_fmt(c['zero_noise_error'])} |"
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
        f"**B7 ({summary['B7']['verdict']}).** Per rig, each geometry's observed RMS difference"
        " (paired over its draws) against the method its predicted errors name: the better one"
        " (interval on that side), the worse one (on the other side at the Bonferroni level across"
        " the rig's geometries), or unresolved; a rig shows the statement when every geometry names"
        f" the better method and refutes it when one names the worse. Point estimates agree in"
        f" {a['agree']} of {a['trials']} geometries (CI [{_fmt(a['low'])}, {_fmt(a['high'])}]).",
        "",
        "| rig | geometries | better named | worse named | unresolved | no prediction | decision |",
        "|---|---|---|---|---|---|---|",
    ]
    for rig, r in a["by_rig"].items():
        lines.append(
            f"| {rig} | {r['geometries']} | {r['better_named']} | {r['worse_named']} |"
            f" {r['unresolved']} | {r['no_prediction']} | {r['decision'] or 'n/a'} |"
        )
    lines += [
        "",
        "C14 by the predicted error: share of geometries in which Kruppa's predicted error of fx"
        " is lower than the dual quadric's (a route without a prediction the worse; an interval"
        " holding 1/2 is a tie).",
        "",
        "| rig, coordinates | Kruppa lower | share | CI | decision |",
        "|---|---|---|---|---|",
    ]
    for key, r in c14.items():
        lines.append(f"| {key} | {r['kruppa_lower']} of {r['trials']} | {_fmt(r['share'])} |"
                     f" [{_fmt(r['low'])}, {_fmt(r['high'])}] | {r['decision'] or 'n/a'} |")
    lines += _ml_markdown(summary["ml"], data)
    verdict = summary["c14_verdict"]
    sentence = {
        "confirmed": "by the predicted error in pixels, Kruppa calibrates better in every rig and coordinate system measured.",
        "refuted": "by the predicted error in pixels, the dual quadric calibrates better in every rig and coordinate system measured.",
        "conditional": "by the predicted error in pixels, which method calibrates better depends on the rig and the coordinates (table above).",
        "inconclusive": "by the predicted error in pixels, neither method is better by more than the sampling uncertainty in every rig and coordinate system (table above).",
        "ill-posed": "no rig and coordinate system has a prediction to compare.",
    }[verdict]
    total = summary["same_minimum_total"]
    if total:
        fewest = total["fewest_converged"]
        sentence += (
            " By the maximum-likelihood covariance, which no gauge moves, the two are one estimator"
            f" where the adjustment from either reaches the same minimum: {total['same']} of the"
            f" {total['both_converged']} draws in which both adjustments converged (of"
            f" {total['draws']} draws; the fewest converged from the {fewest['start']} start on the"
            f" {fewest['rig']} rig, {fewest['converged']} of {fewest['draws']})."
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
        f" {data['ranking_sigma']} px, every draw adjusted from either linear step's K (a draw whose"
        " adjustment did not converge counts as the largest error in the ratio):",
        "",
        "| rig | start | converged (a start, then convergence) | failures [CI] | predicted (ML) |"
        " observed RMS (converged draws) | ratio | CI | fits | median error |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for rig, entry in ml.items():
        for start, c in entry["starts"].items():
            lines.append(
                f"| {rig} | {start} | {c['converged']} of {c['draws']} | {_failures(c['failures'])} |"
                f" {_fmt(c['predicted_ml_std_fx'])} | {_fmt(c['observed_rms_fx'])} | {_ratio(c['rms'], c['failures'])} |"
                f" [{_fmt(c['rms']['low'])}, {_fmt(c['rms']['high'])}] | {c['rms']['decision'] or 'n/a'} |"
                f" {_fmt(c['median_error'])} |"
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
        difference = entry["prediction_rel_difference"]
        parts.append(
            f"{rig}: the two starts reach the same minimum (fx within a relative"
            f" {SAME_MINIMUM_TOL:g}) in {same['same']} of the {same['both_converged']} draws where"
            f" both converged, of {same['draws']} (CI [{_fmt(same['low'])}, {_fmt(same['high'])}]),"
            f" their ML predictions differ by a relative"
            f" {'n/a' if difference is None else format(difference, '.1e')};"
            f" across the ranking geometries the linear step's RMS error is, in medians, {excess}"
            " times the ML std"
        )
    if parts:
        lines += ["", "By the intrinsic measure the formulation matters only as the start of the"
                  " adjustment (a start too far off ends in another minimum or fails) and by how far"
                  " its linear step stays from the bound: " + "; ".join(parts) + "."]
    return lines


def plot_covariance(data: dict[str, Any], summary: dict[str, Any], path: Path) -> None:
    """Predicted / observed RMS of fx (a failure the largest error) against the aim spread, per
    rig (ranking geometries), with the bootstrap intervals; a geometry whose failures make the
    ratio 0, or its interval reach 0, is marked as such rather than left out."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from selfcal._figure_ticks import readable_log_ticks

    rigs = data["size"]["rigs"]
    ratios = summary["geometry_ratios"]
    fig, axes = plt.subplots(1, len(rigs), figsize=(5 * len(rigs), 4), squeeze=False, sharey=True)
    for ax, rig in zip(axes[0], rigs, strict=True):
        rows = [r for r in data["geometries"] if r["rig"] == rig]
        for method, marker in zip(METHODS, ("o", "s"), strict=True):
            name = {"kruppa": "Kruppa", "quadric": "dual quadric"}[method]
            records = [(r, ratios[f"ranking/{rig}/{r['geometry']}/{method}"]) for r in rows]
            pts = [(r["aim_spread"], q["ratio"], q["low"], q["high"]) for r, q in records
                   if q["ratio"] and q["low"] and q["high"]]
            line = None
            if pts:
                s, q, lo, hi = (np.array(c) for c in zip(*pts, strict=True))
                line = ax.errorbar(s, q, yerr=[q - lo, hi - q], fmt=marker, markersize=4, capsize=2,
                                   label=name)
            color = line[0].get_color() if line is not None else None
            # an interval reaching 0 (a failure in some resamples): its upper bar, a downward mark
            reach = [(r["aim_spread"], q["ratio"], q["high"]) for r, q in records
                     if q["ratio"] and not q["low"] and q["high"]]
            if reach:
                s, q, hi = (np.array(c) for c in zip(*reach, strict=True))
                ax.errorbar(s, q, yerr=[np.zeros_like(q), hi - q], fmt="v", markersize=5, capsize=2,
                            color=color, label=f"{name}: interval reaches 0 (failures)")
            # ratio 0: the failures, the largest errors, make the observed RMS infinite
            zero = [r["aim_spread"] for r, q in records if q["ratio"] == 0]
            if zero:
                ax.scatter(zero, np.full(len(zero), 0.03), marker="x", s=40, color=color, zorder=3,
                           transform=ax.get_xaxis_transform(), clip_on=False,
                           label=f"{name}: ratio 0 (failures make the RMS infinite)")
            wrong = [(r["aim_spread"], q["ratio"]) for r, q in records
                     if q["ratio"] and r[f"zero_noise_{method}"] == "wrong"]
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
    plot_covariance(data, summary, figures / FIGURE)
    b1 = next((f for f in beyond_findings if f.get("id") == "B1"), None)
    section = covariance_markdown(summary, data, b1["summary"] if b1 else None, f"figures/{FIGURE}")
    finding = dict(summary["B7"])
    finding["claim"] = finding["statement"]
    c14_line = section.strip().splitlines()[-1].replace("**C14 re-judged", "**Re-judged by the predicted error")
    return finding, section, c14_line

