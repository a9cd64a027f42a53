"""Rendering of findings: figures (PNG), raw tables (CSV) and Markdown. Reads data only."""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from selfcal._figure_ticks import readable_log_ticks  # noqa: E402
from selfcal._io import write_figure_atomic, write_text_atomic  # noqa: E402
from selfcal.audit._config import KINDS  # noqa: E402
from selfcal.audit._finding import Finding  # noqa: E402

__all__ = ["write_raw", "plot_finding", "finding_markdown", "intervals_markdown", "PLOTTERS", "FIGURE_DPI"]

COLORS = {"kruppa": "tab:blue", "quadric": "tab:red"}
LABELS = {"kruppa": "Kruppa A(s)", "quadric": "dual quadric B(s')"}


def _csv_text(columns: dict[str, Any]) -> str:
    names = list(columns)
    cols = [np.asarray(columns[n]) for n in names]
    length = max(len(c) for c in cols)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(names)
    for i in range(length):
        writer.writerow([_csv_value(c[i]) if i < len(c) else "" for c in cols])
    return out.getvalue()


def _csv_value(value: Any) -> str:
    """A table entry: the shortest repr of a number, empty for None (undefined: every trial of
    the point failed)."""
    if value is None:
        return ""
    return repr(value.item() if hasattr(value, "item") else value)


def write_raw(finding: Finding, data_dir: Path) -> list[str]:
    """One CSV per raw table of the finding; returns the file names."""
    names = []
    for name, columns in sorted(finding.raw.items()):
        path = data_dir / f"{name}.csv"
        write_text_atomic(path, _csv_text(columns))
        names.append(path.name)
    return names


#: Resolution of the audit's figures (dots per inch).
FIGURE_DPI = 110


def _save(fig: Any, path: Path) -> None:
    readable_log_ticks(fig)
    fig.tight_layout()
    write_figure_atomic(fig, path, FIGURE_DPI)
    plt.close(fig)


def _per_trial(finding: Finding, n: int, out: Path, title: str) -> str:
    raw = finding.raw[f"{finding.id}_per_trial_n{n}"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), sharex=True)
    for ax, kind in zip(axes, KINDS, strict=True):
        for m in ("kruppa", "quadric"):
            ax.semilogy(
                raw["trial"], raw[f"{m}_{kind}"], ".-", lw=0.6, color=COLORS[m], label=LABELS[m]
            )
        ax.set_title(f"{kind} condition number")
        ax.set_xlabel("trial")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("condition number (row-normalised)")
    axes[0].legend()
    fig.suptitle(title)
    name = f"{finding.id.lower()}_per_trial_n{n}.png"
    _save(fig, out / name)
    return name


def _ordering_boundary(finding: Finding, n: int, out: Path) -> str:
    cells = finding.evidence["per_image_count"][str(n)]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for kind, marker in zip(KINDS, "osd", strict=True):
        pts = sorted(
            (
                float(c["setting"]["kwargs"].get("translation_scale", 1.0)),
                c["fraction_quadric_larger"],
            )
            for c in cells
            if c["kind"] == kind and c["setting"]["factor"] in ("default", "translation scale")
        )
        xs, ys = zip(*pts, strict=True)
        ax.semilogx(xs, ys, marker + "-", label=kind)
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="claim: every trial")
    ax.axhline(0.5, color="gray", lw=0.6, ls=":")
    ax.set_xlabel("translation scale (world units; paper: unspecified)")
    ax.set_ylabel("fraction of trials with cond(B) > cond(A)")
    ax.set_ylim(-0.02, 1.05)
    ax.set_title(f"{finding.id}: {n} images, exact scales")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    name = f"{finding.id.lower()}_vs_translation_n{n}.png"
    _save(fig, out / name)
    return name


def plot_ordering(finding: Finding, out: Path) -> list[str]:
    names = []
    for n in finding.evidence["per_image_count"]:
        names.append(
            _per_trial(
                finding,
                int(n),
                out,
                f"{finding.id}: per-trial condition numbers, {n} images,"
                " exact scales (cf. paper fig. 1)",
            )
        )
        names.append(_ordering_boundary(finding, int(n), out))
    return names


def plot_noise(finding: Finding, out: Path) -> list[str]:
    names = []
    for n, curves in finding.evidence["curves"].items():
        for law in sorted({k.split("_", 1)[0] for k in curves}):
            fig, axes = plt.subplots(2, 3, figsize=(14, 7), sharex=True)
            for col, kind in enumerate(KINDS):
                c = curves[f"{law}_{kind}"]
                for row, stat in enumerate(("mean", "std")):
                    ax = axes[row, col]
                    for m in ("kruppa", "quadric"):
                        ax.semilogy(
                            c["level"], c[f"{stat}_{m}"], "o-", color=COLORS[m], label=LABELS[m]
                        )
                    ax.set_title(f"{kind}: {'mean' if stat == 'mean' else 'standard deviation'}")
                    ax.grid(True, alpha=0.3)
                    if row == 1:
                        ax.set_xlabel(
                            f"scale noise level ({'std' if law == 'std' else 'variance'} / true value)"
                        )
            axes[0, 0].legend()
            fig.suptitle(f"{finding.id}: {n} images, noisy scales, law '{law}' (cf. paper fig. 2)")
            name = f"{finding.id.lower()}_noise_n{n}_{law}.png"
            _save(fig, out / name)
            names.append(name)
    return names


def plot_c5(finding: Finding, out: Path) -> list[str]:
    cells = [c for c in finding.evidence["cells"] if c["setting"]["factor"] == "default"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), sharex=True)
    for ax, kind in zip(axes, KINDS, strict=True):
        for c in cells:
            if c["kind"] == kind:
                ax.semilogy(
                    c["image_counts"],
                    c["median"],
                    "o-",
                    color=COLORS[c["method"]],
                    label=LABELS[c["method"]],
                )
        ax.set_title(f"{kind}: median over trials")
        ax.set_xlabel("number of images")
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    _save(fig, out / "c5_vs_images.png")
    return ["c5_vs_images.png"]


def plot_c6(finding: Finding, out: Path) -> list[str]:
    raw = finding.raw["C6_median_vs_translation"]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for m in ("kruppa", "quadric"):
        for kind, ls in zip(KINDS, ("-", "--", ":"), strict=True):
            ax.loglog(
                raw["translation_scale"],
                raw[f"{m}_{kind}"],
                "o" + ls,
                color=COLORS[m],
                label=f"{m} {kind}",
            )
    ax.set_xlabel("translation scale")
    ax.set_ylabel("median condition number")
    ax.set_title("C6: condition number against translation size")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    _save(fig, out / "c6_vs_translation.png")
    return ["c6_vs_translation.png"]


def plot_c7(finding: Finding, out: Path) -> list[str]:
    raw = finding.raw["C7_vs_angle"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), sharex=True)
    for ax, kind in zip(axes, KINDS, strict=True):
        for m in ("kruppa", "quadric"):
            med = np.array(raw[f"{m}_{kind}_median"])
            ax.semilogy(raw["angle_deg"], med, "o-", color=COLORS[m], label=LABELS[m])
            ax.fill_between(
                raw["angle_deg"],
                raw[f"{m}_{kind}_q1"],
                raw[f"{m}_{kind}_q3"],
                color=COLORS[m],
                alpha=0.2,
            )
        ax.set_title(f"{kind}: median and quartiles")
        ax.set_xlabel("rotation angle of every motion (deg)")
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    _save(fig, out / "c7_vs_angle.png")
    return ["c7_vs_angle.png"]


def plot_c8(finding: Finding, out: Path) -> list[str]:
    raw = finding.raw["C8_noise0"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for ax, kind in zip(axes, KINDS, strict=True):
        for m in ("kruppa", "quadric"):
            ax.loglog(
                raw[f"{m}_{kind}_raw"],
                raw[f"{m}_{kind}_normalised"],
                ".",
                color=COLORS[m],
                label=LABELS[m],
            )
        lims = [min(ax.get_xlim()[0], ax.get_ylim()[0]), max(ax.get_xlim()[1], ax.get_ylim()[1])]
        ax.plot(lims, lims, "k--", lw=0.8, label="no change")
        ax.set_xlabel("condition number, raw rows")
        ax.set_ylabel("condition number, normalised rows")
        ax.set_title(f"{kind} (exact scales)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    _save(fig, out / "c8_normalisation.png")
    return ["c8_normalisation.png"]


def plot_c9(finding: Finding, out: Path) -> list[str]:
    curves = finding.evidence["curves"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    for key, c in curves.items():
        law, m = key.split("_")
        ls = "-" if law == "std" else "--"
        axes[0].plot(
            np.array(c["level"]) * 100,
            np.array(c["median_worst_relative"], dtype=float) * 100,
            "o" + ls,
            color=COLORS[m],
            ms=3,
            label=f"{LABELS[m]}, {law} law",
        )
        axes[1].plot(
            np.array(c["level"]) * 100,
            np.array(c["failure_rate"]) * 100,
            "o" + ls,
            color=COLORS[m],
            ms=3,
            label=f"{LABELS[m]}, {law} law",
        )
    axes[0].set_ylabel("median worst parameter error (% of f)")
    axes[1].set_ylabel("C not positive definite (% of trials)")
    for ax in axes:
        ax.set_xlabel("scale noise level (%)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("C9: linear calibration from the null vector")
    _save(fig, out / "c9_calibration.png")
    return ["c9_calibration.png"]


def plot_c10(finding: Finding, out: Path) -> list[str]:
    raw = finding.raw["C10_quadric_per_trial"]
    planes = list(finding.evidence["planes"])
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for ax, kind in zip(axes, KINDS, strict=True):
        ax.boxplot([np.log10(raw[f"{p}_{kind}"]) for p in planes], tick_labels=planes)
        ax.set_ylabel("log10 cond(B)")
        ax.set_title(f"{kind}")
        ax.tick_params(axis="x", labelrotation=20, labelsize=8)
        ax.grid(True, alpha=0.3)
    fig.suptitle("C10: the quadric condition number under different frames (a, d)")
    _save(fig, out / "c10_frames.png")
    return ["c10_frames.png"]


PLOTTERS: dict[str, Callable[[Finding, Path], list[str]]] = {
    "C1": plot_ordering,
    "C2": plot_noise,
    "C3": plot_ordering,
    "C4": plot_noise,
    "C5": plot_c5,
    "C6": plot_c6,
    "C7": plot_c7,
    "C8": plot_c8,
    "C9": plot_c9,
    "C10": plot_c10,
}


def plot_finding(finding: Finding, figures_dir: Path) -> list[str]:
    plotter = PLOTTERS.get(finding.id)
    return plotter(finding, figures_dir) if plotter else []


# ---------------------------------------------------------------------------- markdown
def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def _table(header: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def _setting_label(cell: dict[str, Any]) -> str:
    s = cell["setting"]
    return "default" if s["factor"] == "default" else f"{s['factor']}: {s['label']}"


def _ordering_tables(finding: Finding) -> str:
    parts = []
    for n, cells in finding.evidence["per_image_count"].items():
        by_setting: dict[str, dict[str, dict[str, Any]]] = {}
        for c in cells:
            by_setting.setdefault(_setting_label(c), {})[c["kind"]] = c
        rows = []
        for label, kinds in by_setting.items():
            row: list[Any] = [label]
            for kind in KINDS:
                c = kinds[kind]
                interval = c.get("share_interval")
                ci = f" [{interval[0]:.2f}, {interval[1]:.2f}]" if interval else ""
                row.append(
                    f"{c['quadric_larger']}/{c['trials']}{ci}"
                    + (f" {c['majority_holm']}" if c.get("majority_holm") else "")
                    if c["meaningful"]
                    else f"ill-posed ({c['quadric_larger']}/{c['trials']})"
                )
            rows.append(row)
        parts.append(
            f"**{n} images**: trials with cond(B) > cond(A), per setting and kind, with the share's"
            " Wilson 95 % interval and the majority after Holm's correction (`ill-posed`: sigma_min"
            " at rounding level in most trials)\n\n" + _table(["setting"] + list(KINDS), rows)
        )
    return "\n\n".join(parts)


def _noise_tables(finding: Finding) -> str:
    parts = []
    for n, cells in finding.evidence["per_image_count"].items():
        by: dict[str, dict[str, dict[str, Any]]] = {}
        for c in cells:
            by.setdefault(f"{_setting_label(c)}, {c['noise_law']} law", {})[c["kind"]] = c
        rows = []
        for label, kinds in by.items():
            row: list[Any] = [label]
            for kind in KINDS:
                c = kinds[kind]
                row.append(
                    f"{c['levels_both_larger']}/{c['levels']} (mean {c['levels_mean_quadric_larger']},"
                    f" spread {c['levels_spread_quadric_larger']}; resolved B/A: mean"
                    f" {c['levels_mean_resolved_quadric_larger']}/{c['levels_mean_resolved_kruppa_larger']},"
                    f" spread {c['levels_spread_resolved_quadric_larger']}/{c['levels_spread_resolved_kruppa_larger']})"
                    + (f" **{c['decision']}**" if "decision" in c else "")
                )
            rows.append(row)
        parts.append(
            f"**{n} images**: noise levels at which both the mean and the spread of cond(B) exceed"
            " those of cond(A); 'resolved B/A': levels at which a paired bootstrap interval of the"
            " difference excludes 0 with B, resp. A, larger\n\n"
            + _table(["setting, noise law"] + list(KINDS), rows)
        )
    return "\n\n".join(parts)


def _generic_cells(finding: Finding) -> str:
    cells = (
        finding.evidence.get("cells")
        or finding.evidence.get("rows")
        or finding.evidence.get("table")
    )
    if not cells:
        flat = {k: v for k, v in finding.evidence.items() if not isinstance(v, dict | list)}
        return _table(["quantity", "value"], [[k, v] for k, v in flat.items()]) if flat else ""
    keys = [
        k
        for k in cells[0]
        if not isinstance(cells[0][k], dict | list) or k in ("median", "median_error_px")
    ]
    rows = []
    for c in cells:
        row = []
        for k in keys:
            v = c.get(k)
            if isinstance(v, list):
                v = ", ".join(_fmt(x) for x in v)
            elif isinstance(v, dict):
                v = ", ".join(f"{a} {_fmt(b)}" for a, b in v.items())
            row.append(v)
        rows.append(row)
    if "setting" in cells[0]:
        keys = ["setting"] + keys
        rows = [[_setting_label(c)] + r for c, r in zip(cells, rows, strict=True)]
    return _table(keys, rows)


TABLES: dict[str, Callable[[Finding], str]] = {
    "C1": _ordering_tables,
    "C2": _noise_tables,
    "C3": _ordering_tables,
    "C4": _noise_tables,
}


def finding_markdown(
    finding: Finding,
    where: str,
    seed: int,
    raw_files: list[str],
    trials: int | None = None,
    stable: dict[str, Any] | None = None,
) -> str:
    """A claim's section: the claim, its verdict and evidence at ``trials`` trials per setting,
    and, where a stability study ran to more trials (``stable``, from
    :func:`selfcal.audit._stability.headline_verdicts`), the verdict the headline gives."""
    counted = f" at {trials} trials per setting" if trials is not None and stable else ""
    lines = [
        f'<a id="{finding.id.lower()}"></a>',
        "",
        f"### {finding.id}: {finding.title}",
        "",
        f"*Claim ({where})*: {finding.claim}",
        "",
        f"**Verdict{counted}: {finding.verdict}.** {finding.summary}.",
        "",
    ]
    if stable and stable["trials"] != trials:
        lines += [
            f"**At {stable['trials']} trials per setting** (the headline's verdict,"
            f" [stability.md](stability.md)): **{stable['verdict']}**. {stable['deciding']}",
            "",
        ]
    lines += [
        TABLES.get(finding.id, _generic_cells)(finding),
        "",
    ]
    for fig in finding.figures:
        lines += [f"![{finding.id}]({fig})", ""]
    if raw_files:
        lines.append(
            "Raw data: " + ", ".join(f"[`{r}`](data/{r})" for r in raw_files) + f". Seed {seed}."
        )
        lines.append("")
    return "\n".join(lines)


def intervals_markdown(statistics: dict[str, Any]) -> str:
    """The report's section on the decision table, the intervals and the corrections its
    verdicts use (every rule read from :mod:`selfcal.audit._decisions`)."""
    from selfcal.audit._decisions import CELL_TESTS, RULES, VERDICT_TABLE

    level = f"{100 * statistics['confidence']:.0f} %"
    lines = [
        "## Intervals and corrections",
        "",
        "Every claim and finding is judged by one decision table. A *cell* is one of the choices"
        " the report names (a setting of the sweep, a kind of condition number, a rig, a noise"
        " level, a closeness threshold); inside a cell the claim's own quantifier holds (in every"
        " trial, at every level, under every gauge). Each cell is decided from its intervals:",
        "",
        "| cell test | shown | refuted | tie |",
        "|---|---|---|---|",
        *[f"| {t} | {shown} | {refuted} | {tie} |" for t, shown, refuted, tie in CELL_TESTS],
        "",
        "The meaningful cells of a claim make its verdict:",
        "",
        "| cells | verdict |",
        "|---|---|",
        *[f"| {condition} | `{verdict}` |" for condition, verdict in VERDICT_TABLE],
        "",
        "The table is symmetric: swapping the two methods leaves every decision as it is, and"
        " replacing a claim by its negation turns every shown cell into a refuted one and back,"
        " `confirmed` into `refuted` and back (property-tested for every cell test and every"
        " claim's rule). A claim of no effect is shown only by an equivalence test (two one-sided"
        " tests, TOST) against its stated margin: an interval that fails to find an effect is a"
        " tie, and absence of evidence is `inconclusive`. A trial, draw or rig without an"
        " estimate (a failure) is the largest error in every comparison, in every statistic and"
        " for both methods (medians and differences keep every trial, so paired statistics stay"
        " paired), and each cell reports its failures with a Wilson interval beside its error"
        " statistic.",
        "",
        "Each claim's cells and cell test:",
        "",
        "| claim | cells | test |",
        "|---|---|---|",
        *[
            f"| {cid} | {rule.cells.format(**statistics['rule_numbers'])} |"
            f" {rule.test.format(**statistics['rule_numbers'])} |"
            for cid, rule in RULES.items()
        ],
        "",
        f"Every share carries a two-sided {level} Wilson score interval ('changes hands' needs two"
        " cells on opposite sides of 1/2; two shares differ only if their intervals are disjoint)."
        f" 'In every trial' counts carry the one-sided {level} Clopper-Pearson upper bound on the"
        f" failure rate (0 of {statistics['trials']} trials: below"
        f" {100 * statistics['zero_failure_bound']:.1f} %). Multiplicity: the \"every\" test needs no"
        " correction to show a claim (an intersection of tests) and uses one to refute it: Holm's"
        f" step-down procedure (family-wise error {100 * statistics['family_level']:.0f} %) across"
        " the levels of each C2/C4 cell (p-values from the bootstrap standard error), Bonferroni"
        " across the comparisons of a C5 cell, the (method, level) medians of a C9 threshold, the"
        " gauges of a B3 cell and the geometries of a B7 rig; Holm across the cells of C1 and C3 for"
        " the majorities shown beside the verdicts, and across the Kruskal-Wallis tests of C7"
        f" (family level {statistics['dependence_p']:g}), which are reported beside its end-point"
        " contrast. Means and spreads (C2, C4) carry paired percentile bootstrap intervals"
        f" ({statistics['mean_resamples']} resamples), medians and ratios paired or one-sample"
        f" percentile bootstrap intervals ({statistics['median_resamples']} resamples), their"
        " bounds order statistics taken symmetrically so that a difference and its negative have"
        " mirrored intervals; both methods are resampled on the same trials, and where the same"
        " geometry is seen at several noise levels (B1, B2) whole geometries are resampled. The"
        " resampling is keyed by the seed, so reruns are identical.",
        "",
    ]
    return "\n".join(lines)
