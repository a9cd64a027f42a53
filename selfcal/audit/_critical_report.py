"""The report section "Critical motions" (finding B6): the figure of the near-critical curves,
its Markdown, and the audit stage that writes them, all read from the data and the finding of
:mod:`selfcal.audit._critical`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from selfcal._io import write_json_atomic
from selfcal._motions import FAMILIES, MOTIONS
from selfcal.audit._critical import (
    CURVE_METHODS,
    SLOPE_MAX_DEPARTURE,
    blind_curves,
    critical_data,
    critical_finding,
    families_critical_for,
    table_entry,
)
from selfcal.audit._critical_images import IMAGE_FAMILIES
from selfcal.exact import CRITICAL_METHODS

__all__ = [
    "BLIND_REASONS",
    "FLAGGED_MAJORITY",
    "critical_markdown",
    "critical_section",
    "plot_critical",
    "run_critical",
]

#: The figure marks an end-to-end point whose valid Ks come from captures that
#: ``selfcal diagnose`` flags for the method in at least this share (most of them).
FLAGGED_MAJORITY = 0.5
#: Why a measure is blind to a family, where the algebra says it (method, family).
BLIND_REASONS = {
    ("kruppa", "pure_translation"): (
        "for a pure translation F = lambda [e']x, so L(F) = lambda^2 R(e') and A(s) ="
        " (lambda^2 - s) R(e'): at the exact scale every block of A(s) is zero, and near the family"
        " it is the departure times a fixed matrix, which row normalisation rescales to size one"
    ),
}


def plot_critical(data: dict[str, Any], path: Path) -> None:
    """Median effective condition number and calibration error against departure, per family
    (columns: Kruppa A(s), dual quadric B(s')). A curve blind to its critical family
    (:func:`blind_curves`) is drawn dotted with open markers and labelled so; a family critical
    for no method is labelled a control; end-to-end points where most returned Ks come from
    captures ``selfcal diagnose`` flags for the method are drawn as crosses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    departures = data["curves"]["departures"]
    blind = {(b["motion"], b["method"]) for b in blind_curves(data)}
    n = data["size"]["n_images"]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for col, method in enumerate(CURVE_METHODS):
        for motion in FAMILIES:
            curve = data["curves"]["families"][motion][method]
            row_table = table_entry(data["table"], motion, method, n)
            label = motion
            style: dict[str, Any] = {"marker": "o", "markersize": 3}
            if (motion, method) in blind:
                label = f"{motion}: critical, row normalisation hides it"
                style = {"marker": "o", "markersize": 4, "linestyle": ":", "markerfacecolor": "none"}
            elif row_table is not None and not row_table["critical"]:
                label = f"{motion} (not critical: control)"
            for row, quantity in enumerate(("effective", "error")):
                y = [q[1] if q[1] is not None else np.nan for q in curve[quantity]]
                axes[row][col].loglog(departures, y, label=label, **style)
        images = data["images"]
        for motion in IMAGE_FAMILIES:
            entry = images["families"][motion][f"{method}_n"]
            y = [q[1] if q[1] is not None else np.nan for q in entry["error"]]
            (line,) = axes[1][col].loglog(
                images["departures"],
                y,
                linestyle="--",
                marker="s",
                markersize=3,
                label=f"{motion}, {images['pixel_noise']:g} px images",
            )
            returned = entry.get("returned_flagged", [])
            bad = [
                (d, v) for d, v, k, ok in zip(images["departures"], y, returned, entry["valid"], strict=False)
                if np.isfinite(v) and k > 0 and k >= FLAGGED_MAJORITY * ok * data["size"]["image_trials"]
            ]
            if bad:
                axes[1][col].scatter(
                    *zip(*bad, strict=True), marker="x", s=60, color=line.get_color(), zorder=3,
                    label=f"{motion}: Ks on captures diagnosed near-critical (should not be returned)",
                )
        axes[1][col].legend(fontsize=6)
        axes[0][col].set_title({"kruppa": "Kruppa A(s)", "quadric": "dual quadric B(s')"}[method])
        axes[0][col].set_ylabel("median effective condition number")
        axes[1][col].set_ylabel("median relative error of K")
        axes[1][col].set_xlabel("departure from the family (rad)")
        axes[0][col].legend(fontsize=6)
    fig.tight_layout()
    from selfcal._io import write_figure_atomic
    from selfcal.audit._render import FIGURE_DPI

    write_figure_atomic(fig, path, FIGURE_DPI)
    plt.close(fig)


def _blind_markdown(data: dict[str, Any], finding: dict[str, Any]) -> list[str]:
    """The finding in words: every curve blind to its critical family."""
    lines = []
    for b in finding["evidence"]["blind_curves"]:
        others = b["other_slopes"]
        reason = BLIND_REASONS.get((b["method"], b["motion"]))
        block = b["slope_block_size"]
        lines += [
            "",
            f"**The paper's measure is blind to {b['motion']} for {b['method']}.** Toward that"
            f" family the row-normalised effective condition number of {b['method']} does not grow"
            f" (log-log slope {b['slope_effective']:.2f}"
            + (f", against {others[0]:.2f} to {others[1]:.2f} for every other critical family and"
               " method" if others else "")
            + f"), although the exact rank there is {b['rank']} of the {b['needed_rank']} a unique"
            " solution needs (table above). "
            + (f"The reason: {reason}. " if reason else "")
            + (
                f"The unnormalised blocks vanish with the departure themselves (their smallest size"
                f" relative to their terms has slope {block:.2f}), and row normalisation divides"
                " that vanishing factor away: "
                if block is not None else "Row normalisation divides the vanishing factor away: "
            )
            + "the curve in the figure (dotted, open markers) is the conditioning of the normalised"
            " first-order term, not of the calibration problem, which the exact rank shows"
            " degenerate.",
        ]
    return lines


def _returned_markdown(data: dict[str, Any]) -> list[str]:
    """The Ks that should not have been returned: valid linear Ks on captures ``selfcal
    diagnose`` flags near-critical or critical for the method."""
    images = data["images"]
    parts = []
    for motion in IMAGE_FAMILIES:
        for method in ("kruppa_n", "quadric_n"):
            entry = images["families"][motion][method]
            for d, flagged, returned, err in zip(
                images["departures"], entry["flagged"], entry["returned_flagged"], entry["flagged_error"],
                strict=True,
            ):
                if returned:
                    parts.append(
                        f"{motion}, {method} at {d:g} rad: {returned} of the {flagged} flagged captures"
                        f" (of {data['size']['image_trials']}), median error {err:.3g}"
                    )
    if not parts:
        return ["", "No linear step returned a K on a capture `selfcal diagnose` flags for it."]
    return [
        "",
        "**Ks that should not have been returned.** A linear step judges its own null-space gap"
        " against its data's inconsistency (near-critical when the noise can close the gap),"
        " while `selfcal diagnose` judges the noise-free capture: on captures that it flags"
        " near-critical or critical for the method (`*` in the table above), the step still"
        " returned a positive-definite K, one point of a family of solutions the data cannot tell"
        " apart: " + "; ".join(parts) + ".",
    ]


def critical_markdown(data: dict[str, Any], finding: dict[str, Any], figure: str) -> str:
    """The report section "Critical motions" (every number from ``data``)."""
    table = data["table"]
    n_max = max(data["size"]["table_images"])
    lines = [
        '<a id="b6"></a>',
        "",
        "## Critical motions",
        "",
        f"**B6** ({finding['verdict']}): {finding['statement']}. {finding['summary']}.",
        "",
        f"Exact ranks (rational motions, python-flint) with {n_max} images, all pairs; a cell is"
        " `critical (d)` when the method admits a d-dimensional family of solutions (up to"
        " scale), `unique` otherwise. Every image count and pairing is in `critical/critical.json`.",
        "",
        "| motion | " + " | ".join(CRITICAL_METHODS) + " |",
        "|---|" + "---|" * len(CRITICAL_METHODS),
    ]
    for motion in MOTIONS:
        cells = []
        for method in CRITICAL_METHODS:
            r = next(
                x
                for x in table
                if x["motion"] == motion
                and x["method"] == method
                and x["n_images"] == n_max
                and x["pairs"] == "all"
            )
            cells.append(f"critical ({r['solution_dim']})" if r["critical"] else "unique")
        lines.append(f"| {motion} | " + " | ".join(cells) + " |")
    groups: dict[tuple[str, int], tuple[set[str], set[str]]] = {}
    for r in table:
        if r["critical"] and r["motion"] not in families_critical_for(table, r["method"]):
            methods, pairings = groups.setdefault((r["motion"], r["n_images"]), (set(), set()))
            methods.add(r["method"])
            pairings.add(r["pairs"])
    if groups:
        lines += [
            "",
            "Critical only for some image counts: "
            + "; ".join(
                f"{motion} with {n} images ({', '.join(sorted(methods))}; pairs"
                f" {' and '.join(sorted(pairings))})"
                for (motion, n), (methods, pairings) in sorted(groups.items())
            )
            + ".",
        ]
    lines += [
        "",
        f"Near-critical: {data['size']['n_images']} images, all pairs, {data['size']['trials']} trials per"
        f" departure; log-log slope of the median against the departure (departures <= {SLOPE_MAX_DEPARTURE:g};"
        " toward a critical family a measure that sees it grows, a slope near -1):",
        "",
        "| family | Kruppa: condition | Kruppa: error | quadric: condition | quadric: error |",
        "|---|---|---|---|---|",
    ]
    slopes = finding["evidence"]["slopes"]

    def fmt(v: float | None) -> str:
        return "no K (median)" if v is None else f"{v:.2f}"

    for motion in FAMILIES:
        s = slopes[motion]
        lines.append(
            f"| {motion} | {fmt(s['kruppa']['effective'])} | {fmt(s['kruppa']['error'])} |"
            f" {fmt(s['quadric']['effective'])} | {fmt(s['quadric']['error'])} |"
        )
    lines += _blind_markdown(data, finding)
    images = data["images"]
    lines += [
        "",
        f"End to end from images ({images['pixel_noise']:g} px noise, the pipeline of B1..B5,"
        f" normalised coordinates, {data['size']['image_trials']} trials per departure): median"
        " relative RMS error of K (share of trials with a valid K; `*` k: k of the valid Ks come"
        " from captures `selfcal diagnose` flags near-critical or critical for the method)",
        "",
        "| family | method | " + " | ".join(f"{d:g} rad" for d in images["departures"]) + " |",
        "|---|---|" + "---|" * len(images["departures"]),
    ]
    for motion in IMAGE_FAMILIES:
        for method in ("kruppa_n", "quadric_n"):
            curve = images["families"][motion][method]
            cells = [
                ("no K" if q[1] is None else f"{q[1]:.3g}") + f" ({v:.0%})"
                + (f" `*` {k}" if k else "")
                for q, v, k in zip(curve["error"], curve["valid"], curve["returned_flagged"], strict=True)
            ]
            lines.append(f"| {motion} | {method} | " + " | ".join(cells) + " |")
    lines += _returned_markdown(data)
    lines += ["", f"![condition number and calibration error against departure]({figure})", ""]
    return "\n".join(lines)


def run_critical(out_dir: Path, seed: int, quick: bool) -> dict[str, Any]:
    """Run the stage: ``critical.json`` and ``critical_motions.png`` into ``out_dir``; returns
    ``{"findings": [B6], "markdown": str}`` with figure paths relative to ``out_dir``."""
    out_dir = Path(out_dir)
    data = critical_data(seed, quick)
    write_json_atomic(out_dir / "critical.json", data)
    figure = "critical_motions.png"
    plot_critical(data, out_dir / figure)
    finding = critical_finding(data, [figure])
    return {"findings": [finding], "markdown": critical_markdown(data, finding, figure)}


def critical_section(folder: Path, seed: int, quick: bool) -> dict[str, Any]:
    """:func:`run_critical` for the audit report: figure paths prefixed by the folder's name
    (the report's README sits beside it), and ``c14_note``, the sentence C14's summary cites."""
    result = run_critical(folder, seed, quick)
    prefix = Path(folder).name
    finding = result["findings"][0]
    markdown = result["markdown"]
    for name in finding["figures"]:
        markdown = markdown.replace(f"]({name})", f"]({prefix}/{name})")
    markdown = markdown.replace("`critical/critical.json`", f"`{prefix}/critical.json`")
    finding["figures"] = [f"{prefix}/{name}" for name in finding["figures"]]
    finding["claim"] = finding["statement"]
    always = finding["evidence"]["always_critical"]
    note = (
        f"; at critical motions (B6, {finding['verdict']}) Kruppa is critical for"
        f" {', '.join(always['kruppa'])} and the rank-3 dual quadric only for"
        f" {', '.join(always['quadric_rank3'])}"
    )
    return {"findings": [finding], "markdown": markdown, "c14_note": note}
