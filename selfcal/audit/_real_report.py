"""The report's "Real captures" section (findings R1..R4): the Markdown and the figure of
:func:`selfcal.audit._real.real_data`, read from that data alone.

Every number of the section is read from ``real/real.json``: the captures and their ground
truth, each route's K against it (the error of fx and fy in px and %), the bundle adjustment's
predicted std and whether the error lies within k of them, each route's status and one-line
reason, and the findings' cells and decisions. The figure puts each bundle adjustment's |error|
against its predicted std (log-log) beside the line ``|error| = std``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from selfcal._io import dumps_json, write_text_atomic
from selfcal.images._calibration import PRIORS_ALONE

__all__ = ["FIGURE", "plot_real", "real_markdown", "real_section"]

#: The figure's file name inside the section's folder.
FIGURE = "real_error_vs_std.png"


def _g(value: float | None) -> str:
    """A number of the section: three significant digits (whole pixels from 1000 up), "-"
    where there is none."""
    if value is None:
        return "-"
    return f"{value:.0f}" if abs(value) >= 1000 else f"{value:.3g}"


def _error_cell(row: dict[str, Any], axis: int) -> str:
    if row["error_px"] is None:
        return "-"
    return f"{_g(row['error_px'][axis])} ({_g(row['error_percent'][axis])} %)"


def _std_cell(row: dict[str, Any]) -> str:
    if row["std"] is None:
        return "-"
    return f"{_g(row['std'][0])}, {_g(row['std'][1])}"


def _within_cell(row: dict[str, Any]) -> str:
    if row["within_std"] is None:
        return "no std" if row["params"] is not None else "-"
    return "yes" if row["within_std"] else "no"


def _reason_cell(reason: str) -> str:
    """The first clause of a refusal; for a bundle adjustment that also started from the
    priors alone, the first of those starts' reasons and how many starts there were."""
    linear, _, bundled = reason.partition(PRIORS_ALONE)
    cell = linear.split("; ")[0]
    if bundled:
        starts = bundled.split("; ")
        more = f" (the first of {len(starts)} starts)" if len(starts) > 1 else ""
        cell += f"; then from the priors alone{more}: {starts[0]}"
    return cell


def _diagnosis_cell(row: dict[str, Any]) -> str:
    parts = []
    if row["nearest_motion"] is not None:
        nm = row["nearest_motion"]
        parts.append(f"nearest family {nm['motion']} ({_g(nm['departure'])} rad)")
    if row["status"] != "ok" and row["reason"]:
        parts.append(_reason_cell(row["reason"].replace("|", "/")))
    if row["shared"] is not None:
        parts.append(f"the same start as {row['shared']}")
    return "; ".join(parts) or "-"


def _finding_lines(finding: dict[str, Any]) -> list[str]:
    fid = finding["id"]
    return [f'<a id="{fid.lower()}"></a>', "", f"**{fid}** ({finding['verdict']}): {finding['statement']}. {finding['summary']}.", ""]


def _c14_table(finding: dict[str, Any]) -> list[str]:
    lines = [
        "| capture | priors | step | dual quadric | Kruppa's error (%) | the quadric's (%) | decision |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in finding["evidence"]["cells"]:
        lines.append(
            f"| {c['capture']} | {c['priors']} | {'bundle' if c['bundle'] else 'linear'} | {c['quadric']} |"
            f" {_g(c['kruppa_error']) if c['kruppa_error'] is not None else 'refused'} |"
            f" {_g(c['quadric_error']) if c['quadric_error'] is not None else 'refused'} | {c['decision']} |"
        )
    return lines


def real_markdown(data: dict[str, Any], figure: str) -> str:
    """The section "Real captures" (every number from ``data``, :func:`selfcal.audit._real.
    real_data`); ``figure`` the figure's path relative to the report."""
    s = data["settings"]
    findings = {f["id"]: f for f in data["findings"]}
    quick_note = f" (quick run: {len(data['captures'])} of the captures)" if s["quick"] else ""
    lines = [
        "## Real captures",
        "",
        "Every route on the shipped captures with ground truth (`selfcal.datasets`), without priors"
        f" and with practitioners' priors ({s['priors'][1]}), linear and bundle-adjusted. Each capture"
        f" keeps {s['points']} points (those seen in at least two of its views, the most-seen"
        f" first, ties by a draw keyed by seed {s['seed']}), so that the section fits the audit's"
        f" budget{quick_note}. The predicted std is the bundle"
        f" adjustment's maximum-likelihood one at {_g(s['sigma'])} px of pixel noise (the captures"
        " publish none; the std scales with it); the linear routes on partial tracks give none. An"
        f" error is within the std when |error| <= {_g(s['within_std'])} std for fx and fy. A"
        " refusal is an outcome: it is counted in every finding and is the worst outcome of R2 and"
        " R4. Data: `real/real.json`.",
        "",
        "| capture | views | points kept (of those seen twice) | ground truth fx, fy (px) | source |",
        "|---|---|---|---|---|",
    ]
    for c in data["captures"]:
        lines.append(
            f"| {c['id']}: {c['what']} | {len(c['views'])} | {c['points']} ({c['seen_twice']}) |"
            f" {_g(c['truth'][0])}, {_g(c['truth'][1])} | {c['truth_source']} |"
        )
    lines.append("")
    for fid in ("R1", "R2", "R3"):
        if fid in findings:
            lines += _finding_lines(findings[fid])
    lines += [f"![|error| against the predicted std]({figure})", ""]
    for c in data["captures"]:
        rows = [r for r in data["rows"] if r["capture"] == c["id"]]
        lines += [
            f"### {c['id']}",
            "",
            f"| priors | route | step | status | fx error px (%) | fy error px (%) | std fx, fy (px) |"
            f" within {_g(s['within_std'])} std | start | diagnosis |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            lines.append(
                f"| {r['priors']} | {r['method']} | {'bundle' if r['bundle'] else 'linear'} | {r['status']} |"
                f" {_error_cell(r, 0)} | {_error_cell(r, 1)} | {_std_cell(r)} | {_within_cell(r)} |"
                f" {r['start'] or '-'} | {_diagnosis_cell(r)} |"
            )
        lines.append("")
    if "R4" in findings:
        lines += _finding_lines(findings["R4"]) + _c14_table(findings["R4"]) + [""]
    return "\n".join(lines)


def plot_real(data: dict[str, Any], path: Path) -> None:
    """|error| of fx and fy against the predicted std (log-log), one colour per capture, with
    ``|error| = std`` and ``|error| = k std``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = data["settings"]
    fig, ax = plt.subplots(figsize=(6, 5))
    values = []
    for c in data["captures"]:
        rows = [r for r in data["rows"] if r["capture"] == c["id"] and r["std"] is not None and r["shared"] is None]
        for axis, marker in ((0, "o"), (1, "s")):
            std = [r["std"][axis] for r in rows]
            err = [abs(r["error_px"][axis]) for r in rows]
            values += std + err
            if rows:
                ax.loglog(std, err, marker, linestyle="none", label=f"{c['id']} {'fx' if axis == 0 else 'fy'}")
    positive = [v for v in values if v > 0]
    low, high = (min(positive) / 2, max(positive) * 2) if positive else (0.1, 10.0)
    line = np.array([low, high])
    ax.loglog(line, line, "k-", label="|error| = std")
    ax.loglog(line, s["within_std"] * line, "k--", label=f"|error| = {s['within_std']:g} std")
    ax.set_xlabel(f"predicted std (px, at {s['sigma']:g} px of noise)")
    ax.set_ylabel("|error| against the ground truth (px)")
    ax.set_title("Bundle adjustment on real captures")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def real_section(folder: Path, seed: int, quick: bool) -> dict[str, Any]:
    """Compute the data (``real.json`` into ``folder``), draw the figure and render the
    section; figure paths prefixed by the folder's name (the README sits beside it).
    Returns ``{"findings", "markdown", "c14_note", "seconds"}``."""
    from selfcal.audit._real import real_data

    start = time.perf_counter()
    folder = Path(folder)
    data = real_data(seed, quick)
    write_text_atomic(folder / "real.json", dumps_json(data))
    plot_real(data, folder / FIGURE)
    prefix = folder.name
    findings = []
    for f in data["findings"]:
        findings.append(dict(f, figures=[f"{prefix}/{FIGURE}"] if f["id"] == "R1" else []))
    r4 = next(f for f in data["findings"] if f["id"] == "R4")
    note = f"; on real captures (R4, {r4['verdict']}) {r4['summary']}"
    return {
        "findings": findings, "markdown": real_markdown(data, f"{prefix}/{FIGURE}"), "c14_note": note,
        "seconds": time.perf_counter() - start,
    }
