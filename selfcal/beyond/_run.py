"""``run_beyond``: every computation of the beyond-the-paper study, its files and findings."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from selfcal._io import write_json_atomic
from selfcal.audit._intervals import CONFIDENCE as INTERVAL_CONFIDENCE
from selfcal.beyond._analysis import (
    b1_verdict,
    clean,
    correlations,
    crosscheck_summary,
    gauge_summary,
    method_comparison,
    normalisation_effect,
    per_level_summary,
)
from selfcal.beyond._crosscheck_run import crosscheck_data
from selfcal.beyond._experiment import NOISE_LEVELS, run_end_to_end
from selfcal.beyond._gauge import gauge_data, invariance_table
from selfcal.beyond._render import (
    figure_condition_vs_error,
    figure_error_vs_noise,
    markdown,
)
from selfcal.beyond._report import fmt, write_npz, write_rows_csv, write_trials_csv
from selfcal.beyond._scene import OTHER_RIG, PAPER_RIG
from selfcal.beyond._stats import BOOTSTRAP_RESAMPLES, CONFIDENCE
from selfcal.images._reconstruct import RECONSTRUCTION_REFINEMENTS

__all__ = ["run_beyond", "SIZES"]

#: Work per run: trials per noise level and rig, gauge-study trials, PoseLib trials. The default
#: fits the audit's budget (about 15 s on a 2-core machine); quick is a smoke test.
SIZES: dict[str, dict[str, Any]] = {
    "default": {"trials": 40, "rigs": ("paper", "other"), "gauge": 100, "poselib": 100},
    "quick": {"trials": 4, "rigs": ("paper",), "gauge": 10, "poselib": 5},
}

#: The noise level of the scatter figure (px).
SCATTER_LEVEL = 1.0

Progress = Callable[[int, int], None]


def run_beyond(out_dir: Path, seed: int, quick: bool, progress: Progress | None = None) -> dict[str, Any]:
    """Run the study, write its raw data and figures into ``out_dir``, return the findings.

    Parameters
    ----------
    out_dir : Path
        Folder for ``beyond_*.csv``, ``beyond_gauge.npz``, ``beyond_*.png``,
        ``beyond_findings.json``.
    seed : int >= 0
    quick : bool
        A small run (CI smoke test).
    progress : callable (done, total), optional

    Returns
    -------
    dict
        ``{"findings": [{"id", "statement", "verdict", "summary", "evidence", "figures"}, ...],
        "markdown": str}``; figures are paths relative to ``out_dir``; JSON-safe.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer but got {seed!r}")
    out_dir = Path(out_dir)
    size = SIZES["quick" if quick else "default"]
    rigs = {"paper": PAPER_RIG, "other": OTHER_RIG}
    stages = len(size["rigs"]) + 4
    step = 0

    def tick() -> None:
        nonlocal step
        step += 1
        if progress is not None:
            progress(step, stages)

    runs = {}
    for name in size["rigs"]:
        runs[name] = run_end_to_end(rigs[name], size["trials"], int(seed))
        tick()
    exact_run = run_end_to_end(PAPER_RIG, size["trials"], int(seed), levels=(0.0,), estimator="ours")
    tick()
    gdata = gauge_data(size["gauge"], int(seed))
    gtable = invariance_table(gdata)
    tick()
    cross = crosscheck_data(size["poselib"], int(seed), NOISE_LEVELS)
    tick()
    corr = correlations(runs, int(seed))
    summaries = {c: per_level_summary(d) for c, d in runs.items()}
    v1, e1 = b1_verdict(corr)
    v2, e2 = method_comparison(runs, int(seed))
    v3, e3 = gauge_summary(gtable)
    v4, e4 = crosscheck_summary(cross, runs, exact_run)
    v5, e5 = normalisation_effect(runs, int(seed))
    tick()

    figures = {"error": "beyond_error_vs_noise.png", "scatter": "beyond_condition_vs_error.png"}
    for name, data in runs.items():
        write_trials_csv(out_dir / f"beyond_trials_{name}.csv", data)
    write_trials_csv(out_dir / "beyond_trials_zero_noise_ours.csv", exact_run)
    write_rows_csv(out_dir / "beyond_poselib.csv", cross["rows"])
    arrays = {f"{g}__{o}__{m.replace('/', '_')}": v for g, opts in gdata["values"].items()
              for o, ms in opts.items() for m, v in ms.items()}
    write_npz(out_dir / "beyond_gauge.npz", arrays)
    figure_error_vs_noise(out_dir / figures["error"], summaries, runs)
    figure_condition_vs_error(out_dir / figures["scatter"], runs, corr, SCATTER_LEVEL)

    settings = {
        "seed": int(seed), "quick": bool(quick),
        "rigs": {c: d["meta"] for c, d in runs.items()},
        "gauge": gdata["settings"], "poselib": cross["settings"],
        "bootstrap_resamples": BOOTSTRAP_RESAMPLES, "confidence": CONFIDENCE,
        "reconstruction_rounds": RECONSTRUCTION_REFINEMENTS,
    }
    kinds1 = e1["by_kind"]
    b3_kruppa = [g for g, ok in e3["invariant_under"]["kruppa"].items() if ok]
    b3_quadric = [g for g, ok in e3["invariant_under"]["quadric"].items() if ok]
    pl0 = e4["poselib"]["exact"]
    pl1 = e4["poselib"].get("1", {})
    findings = [
        {
            "id": "B1",
            "statement": "Within a method, a trial with a larger condition number (the paper's measure) has a larger calibration error under pixel noise.",
            "verdict": v1,
            "summary": (
                f"{e1['paper_measure_predicting']} of {e1['paper_measure_cells']} (rig, method, kind) cells of the paper's"
                " measure predict the linear-step error (rank correlation CI above 0); by kind: "
                + ", ".join(f"{k} {v['predicting']}/{v['of']} (rho {fmt(v['rho_min'], 2)}..{fmt(v['rho_max'], 2)})" for k, v in kinds1.items())
                + f"; {e1['paper_measure_opposite']} cells show the opposite (CI below 0); largest rho"
                f" {fmt(e1['paper_measure_rho_max'], 2)}; the matrix actually solved predicts in"
                f" {e1['estimated_measure_predicting']} of {e1['estimated_measure_cells']}."
            ),
            "evidence": {"correlations": corr, **e1, "settings": settings},
            "figures": [figures["scatter"]],
        },
        {
            "id": "B2",
            "statement": "End to end from noisy images, Kruppa calibrates more accurately than the dual quadric (the paper's C14).",
            "verdict": v2,
            "summary": (
                f"Kruppa has the lower median refined error in {e2['kruppa_better_cells']} of {e2['cells_compared']}"
                f" (rig, coordinates, noise level) cells; by the paired bootstrap interval of the median difference"
                f" ({INTERVAL_CONFIDENCE:.0%}) Kruppa is better in {e2['decisions']['shown']}, the dual quadric in"
                f" {e2['decisions']['refuted']}, a tie in {e2['decisions']['tie']}"
                f" ({len(e2['cells_excluded_unconverged'])} cells left out: a"
                f" refinement converged in fewer than {fmt(e2['min_converged'], 2)} of the trials; by coordinates: "
                + ", ".join(f"{k} {v['kruppa_better']}/{v['of']}" for k, v in e2["kruppa_better_by_coordinates"].items())
                + "); the paper's per-trial comparison cond(A) < cond(B) names the"
                f" trial's more accurate method in {fmt(e2['paper_comparison_names_winner'], 2)} of {e2['trials_compared']} trials"
                + (
                    f" of {e2['paper_comparison_record']['geometries']} geometries, each at every noise level"
                    f" ({INTERVAL_CONFIDENCE:.0%} interval resampling the geometries"
                    f" {fmt(e2['paper_comparison_record']['interval'][0], 2)}"
                    f"-{fmt(e2['paper_comparison_record']['interval'][1], 2)}: {e2['paper_comparison_record']['side']} 1/2)."
                    if e2["paper_comparison_record"]
                    else "."
                )
                + " A failure counts as the largest error; each cell's failures are in the table below."
            ),
            "evidence": {**e2, "per_level": summaries},
            "figures": [figures["error"]],
        },
        {
            "id": "B3",
            "statement": "The comparison of cond(A) with cond(B) is intrinsic: unchanged by the unit of translation, the projective frame, the image coordinates and the scaling of the unknowns.",
            "verdict": v3,
            "summary": (
                f"Kruppa's condition numbers are invariant under {', '.join(b3_kruppa) or 'no gauge'} and change under the"
                f" others; the quadric's are invariant under {', '.join(b3_quadric) or 'no gauge'}; per (kind, scales)"
                f" the comparison is unchanged by every gauge in {e3['decisions']['shown']}, moved by some gauge"
                f" (Bonferroni across the gauges) in {e3['decisions']['refuted']}, undecided in {e3['decisions']['tie']}"
                f" of {len(e3['comparison_cells'])}: "
                + "; ".join(f"{k} moved by {', '.join(c['moved_by']) or 'none'}" for k, c in e3["comparison_cells"].items())
                + f"; the majority cond(B) > cond(A) changes side under {len(e3['flips'])} (kind, gauge)"
                f" combinations: {', '.join(e3['flips']) or 'none'}."
            ),
            "evidence": {**e3, "settings": gdata["settings"]},
            "figures": [],
        },
        {
            "id": "B4",
            "statement": "selfcal's eight-point F and its Kruppa focal length agree with OpenCV and PoseLib.",
            "verdict": v4,
            "summary": (
                f"PoseLib's focals_from_fundamental and selfcal's Kruppa focal agree to {fmt(pl0['max_rel_difference'], 2)}"
                f" (max relative, exact F, {pl0['both_finite']} trials; tolerance {fmt(e4['agreement_tol'], 2)}); at 1 px"
                f" noise the median difference is {fmt(pl1.get('median_rel_difference'), 2)} with errors"
                f" {fmt(pl1.get('median_rel_error_selfcal'), 2)} (selfcal) and {fmt(pl1.get('median_rel_error_poselib'), 2)}"
                " (PoseLib); OpenCV's F equals ours on float32-rounded points to "
                f"{fmt(max(v['max_opencv_vs_ours_float32_input'] for v in e4['fundamental'].values()), 2)}"
                " (OpenCV rounds its input points to float32)."
            ),
            "evidence": e4,
            "figures": [],
        },
        {
            "id": "B5",
            "statement": "Pollefeys' image-coordinate normalisation improves both routes end to end.",
            "verdict": v5,
            "summary": (
                f"The normalised route has the lower median refined error in {e5['normalised_better_cells']} of"
                f" {e5['cells_compared']} (rig, method, noise level) cells; by the paired bootstrap interval of the"
                f" median difference ({INTERVAL_CONFIDENCE:.0%}) it is better in {e5['decisions']['shown']}, worse in"
                f" {e5['decisions']['refuted']}, a tie in {e5['decisions']['tie']}."
            ),
            "evidence": e5,
            "figures": [figures["error"]],
        },
    ]
    findings = clean(findings)
    ctx = {
        "findings": findings, "runs": runs, "summaries": summaries, "correlations": corr,
        "seed": int(seed), "quick": bool(quick), "figures": figures,
        "gauge_table": gtable, "gauge_settings": gdata["settings"],
        "confidence": CONFIDENCE, "resamples": BOOTSTRAP_RESAMPLES,
        "reconstruction_rounds": RECONSTRUCTION_REFINEMENTS,
    }
    result = {"findings": findings, "markdown": markdown(ctx)}
    write_json_atomic(out_dir / "beyond_findings.json", {"seed": int(seed), "findings": findings})
    return result
