"""The "Bottom line" of the audit report: one sentence per finding (claims C1..C14 of the paper,
findings B1..B7 beyond it) and a short answer to the paper's headline question (abstract and
sec. 6: is Kruppa-equation self-calibration more robust than the absolute dual quadric?).

Rendering only: every sentence is built from a finding's ``evidence`` (the same dict that
``claims.json`` stores), never from typed numbers. When a finding's evidence carries a
``deciding`` entry with a ``text``, that sentence is printed instead of the one built here.
With a stability study (:func:`selfcal.audit._stability.headline_verdicts`), a claim's bullet
and the answer give the verdict and deciding sentence at the largest trial count the audit ran,
the verdict at the paper's 100 trials beside it where it differs. Every count is printed with
its denominator.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ["bottom_line_markdown", "finding_sentence", "headline_paragraph", "SENTENCES"]

Evidence = Mapping[str, Any]


def _g(x: float, digits: int = 3) -> str:
    return f"{float(x):.{digits}g}"


def _pct(x: float) -> str:
    return f"{100 * float(x):.0f} %"


def _default_cells(cells: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    return [c for c in cells if c.get("setting", {}).get("factor") == "default"]


def _by_kind_over_images(per_n: Mapping[str, Sequence[Mapping[str, Any]]], value: Callable[
        [Mapping[str, Any]], str], keep: Callable[[Mapping[str, Any]], bool]) -> str:
    """'3 images: effective 50/100, dehomogenised 99/100' (one image count) or '4, 5 images:
    effective 50/100, 49/100; ...' (several), for the default setting's cells that pass ``keep``."""
    counts = list(per_n)
    kinds: dict[str, list[str]] = {}
    for n in counts:
        for c in _default_cells(per_n[n]):
            if keep(c):
                kinds.setdefault(c["kind"], []).append(value(c))
    body = "; ".join(f"{kind} {', '.join(vals)}" for kind, vals in kinds.items())
    return f"{', '.join(counts)} images: {body}"


def _ordering(ev: Evidence) -> str:
    text = _by_kind_over_images(
        ev["per_image_count"],
        lambda c: f"{c['quadric_larger']}/{c['trials']}",
        lambda c: bool(c["meaningful"]),
    )
    return f"trials with cond(B) > cond(A) at the paper's setting, {text}"


def _noise(ev: Evidence) -> str:
    text = _by_kind_over_images(
        ev["per_image_count"],
        lambda c: f"{c['levels_both_larger']}/{c['levels']}",
        lambda c: bool(c["meaningful"]) and c["noise_law"] == "std",
    )
    return f"noise levels with mean and spread of cond(B) above cond(A) (paper's setting, std law), {text}"


def _c5(ev: Evidence) -> str:
    cells = [c for c in _default_cells(ev["cells"]) if c["meaningful"]]
    shown = [f"{c['method']} {c['kind']}" for c in cells if c["decision"] == "shown"]
    first, second = cells[0]["image_counts"][:2]
    return (
        f"at the paper's setting a monotone fall with the biggest step {first}->{second} images is"
        f" shown for {', '.join(shown) or 'no cell'} of {len(cells)} (method, kind) cells"
    )


def _c6(ev: Evidence) -> str:
    cells = [c for c in ev["cells"] if c["meaningful"]]
    kruppa = [c for c in cells if c["method"] == "kruppa"]
    quadric = [c for c in cells if c["method"] == "quadric"]
    worst = min(kruppa, key=lambda c: c["trials_invariant"])
    change = max(quadric, key=lambda c: c["median_max_relative_change"])
    scales = ev["scales"]
    return (
        f"over translation scales {_g(min(scales))} to {_g(max(scales))} Kruppa's cond is invariant in"
        f" {worst['trials_invariant']}/{worst['trials']} trials; the quadric's median changes"
        f" x{_g(change['median_max_relative_change'])}"
    )


def _c7(ev: Evidence) -> str:
    cells = [c for c in ev["cells"] if c["meaningful"]]
    d = ev["decisions"]
    return (
        f"the median at the sweep's end points differs by more than x{_g(ev['dependence_factor'])}"
        f" in {d['shown']} of {len(cells)} (method, kind) cells, by less in {d['refuted']}"
    )


def _c8(ev: Evidence) -> str:
    cells = [c for c in ev["cells"] if c["meaningful"]]
    fewest = min(cells, key=lambda c: c["trials_lower"] / c["trials"])
    worst = max(cells, key=lambda c: c["median_ratio_normalised_over_raw"])
    return (
        f"row normalisation lowers cond in at least {fewest['trials_lower']}/{fewest['trials']} trials"
        f" of every meaningful cell; median ratio normalised/raw at most"
        f" {_g(worst['median_ratio_normalised_over_raw'])}"
    )


def _c9(ev: Evidence) -> str:
    window = ev["thresholds"]["std"]["shown_window"]
    d = ev["decisions"]
    interval = (
        f"tau in [{_pct(window[0])}, {_pct(window[1])}) of f" if window else "no threshold tau"
    )
    return (
        f"{interval} separates 'close' from 'far' with 95 % bounds (std law); stretches of the tau"
        f" axis shown {d['shown']}, refuted {d['refuted']}, tied {d['tie']}"
    )


def _c10(ev: Evidence) -> str:
    cells = [c for c in ev["cells"] if c["meaningful"] and c["method"] == "quadric"]
    moved = max(
        cells, key=lambda c: abs(c["fraction_quadric_larger"] - c["fraction_quadric_larger_paper_plane"])
    )
    change = max(cells, key=lambda c: c["median_relative_change"])
    return (
        f"the frame (a, d) changes the quadric's cond (median relative change up to"
        f" {_g(change['median_relative_change'])}) and moves cond(B) > cond(A) from"
        f" {_pct(moved['fraction_quadric_larger_paper_plane'])} to {_pct(moved['fraction_quadric_larger'])}"
        f" ({moved['kind']})"
    )


def _c11(ev: Evidence) -> str:
    rows = [r for r in ev["rows"] if r["n_images"] == min(x["n_images"] for x in ev["rows"])]
    by_pairs = {r["pairs"]: r for r in rows}
    per_f = rows[0]["constraints_per_F"][0]
    every, first = by_pairs["all"], by_pairs["first"]
    return (
        f"each F gives {per_f} constraints on C; {every['n_images']} images give"
        f" {every['constraints_total'][0]} with all {every['pair_count']} pairs, only"
        f" {first['constraints_total'][0]} with the appendix's {first['pair_count']}"
    )


def _c12(ev: Evidence) -> str:
    exponent = ev["symbolic"]["kruppa_identity_holds_for_det_K_exponents"][0]
    return (
        f"least-squares scales match s = det(K)^-{exponent} to {_g(ev['max_relative_error_s'])} and"
        f" s' to {_g(ev['max_error_s_quadric'])} (at most"
        f" {_g(max(ev['largest_error_over_bound_s'], ev['largest_error_over_bound_s_quadric']))}"
        " of each trial's rounding bound)"
    )


def _c13(ev: Evidence) -> str:
    return (
        f"Omega* from random a, d projects to K K^T within {_g(ev['max_projection_residual'])} with rank gap"
        f" at least {_g(ev['min_sigma3_over_sigma4'])}; the printed canonical form has rank"
        f" {ev['printed_canonical_rank']}"
    )


def _c14(ev: Evidence) -> str:
    kinds = ", ".join(ev["changing_hands_kinds"])
    d = ev["decisions"]
    gauge = (
        f"the lower condition number changes hands under geometry-preserving gauge changes ({kinds})"
        if kinds else "the lower condition number keeps its side under geometry-preserving gauge changes"
    )
    return f"{gauge}; cells favouring Kruppa {d['shown']}, the quadric {d['refuted']}, neither {d['tie']}"


def _b1(ev: Evidence) -> str:
    return (
        f"the paper's condition number predicts the linear-step error in {ev['paper_measure_predicting']}"
        f" of {ev['paper_measure_cells']} (rig, method, kind) cells; largest rank correlation"
        f" {_g(ev['paper_measure_rho_max'], 2)}"
    )


def _b2(ev: Evidence) -> str:
    d = ev["decisions"]
    return (
        f"Kruppa's median error: lower in {d['shown']} of {ev['cells_compared']} cells, higher in"
        f" {d['refuted']}, tied in {d['tie']} (paired intervals); cond(A) < cond(B) names the winner"
        f" in {_pct(ev['paper_comparison_names_winner'])}"
        + (
            f" ({ev['paper_comparison_record']['side']} 1/2)"
            if isinstance(ev.get("paper_comparison_record"), Mapping)
            else ""
        )
    )


def _b3(ev: Evidence) -> str:
    d = ev["decisions"]
    return (
        f"the comparison is unchanged by every gauge in {d['shown']} of {ev['cells_judged']}"
        f" (kind, scales) cells, moved in {d['refuted']}; the majority flips in {len(ev['flips'])}"
        " (kind, gauge) combinations"
    )


def _b4(ev: Evidence) -> str:
    exact = ev["poselib"]["exact"]
    opencv = max(v["max_opencv_vs_ours_float32_input"] for v in ev["fundamental"].values())
    return (
        f"Kruppa's focal length agrees with PoseLib to {_g(exact['max_rel_difference'], 2)} (tolerance"
        f" {_g(ev['agreement_tol'], 2)}); OpenCV's F equals ours on float32 points to {_g(opencv, 2)}"
    )


def _b5(ev: Evidence) -> str:
    d = ev["decisions"]
    return (
        f"the normalised routes' median error: lower in {d['shown']} of {ev['cells_compared']} (rig,"
        f" method, noise level) cells, higher in {d['refuted']}, tied in {d['tie']} (paired intervals)"
    )


#: The sentence builder of each finding: its evidence -> the number(s) that decide the verdict.
SENTENCES: dict[str, Callable[[Evidence], str]] = {
    "C1": _ordering, "C2": _noise, "C3": _ordering, "C4": _noise, "C5": _c5, "C6": _c6,
    "C7": _c7, "C8": _c8, "C9": _c9, "C10": _c10, "C11": _c11, "C12": _c12, "C13": _c13,
    "C14": _c14, "B1": _b1, "B2": _b2, "B3": _b3, "B4": _b4, "B5": _b5,
}


def _deciding_text(finding: Mapping[str, Any]) -> str | None:
    deciding = finding.get("evidence", {}).get("deciding", {})
    text = deciding.get("text") if isinstance(deciding, Mapping) else None
    return str(text).strip().rstrip(".") if text else None


def finding_sentence(finding: Mapping[str, Any]) -> str:
    """The bottom-line sentence of one finding, without its id and verdict.

    Parameters
    ----------
    finding : mapping
        A finding as stored in ``claims.json``: at least ``id``, ``verdict`` and ``evidence``.

    Returns
    -------
    str
        ``evidence["deciding"]["text"]`` when present, else the sentence that
        :data:`SENTENCES` builds from the evidence; for an unknown id or evidence of another
        shape, a pointer to the finding's section.
    """
    text = _deciding_text(finding)
    if text:
        return text
    builder = SENTENCES.get(str(finding["id"]))
    if builder is not None:
        try:
            return builder(finding["evidence"])
        except (KeyError, IndexError, TypeError, ValueError):
            pass  # evidence of another shape (a subset run, an older report): no sentence
    return "the evidence is in its section"


def _bullet(finding: Mapping[str, Any], stable: Mapping[str, Any] | None = None) -> str:
    fid = str(finding["id"])
    if stable is None:
        return f"- **[{fid}](#{fid.lower()})** {finding['verdict']}: {finding_sentence(finding)}."
    note = f"{stable['trials']} trials" + (
        f"; {stable['reference_verdict']} at {stable['reference_trials']}" if stable["differs"] else ""
    )
    sentence = str(stable["deciding"]).strip().rstrip(".")
    return f"- **[{fid}](#{fid.lower()})** {stable['verdict']} ({note}): {sentence}."


#: The headline's answer for each verdict of C14 (the paper's conclusion).
ANSWER = {
    "confirmed": "Yes, by the paper's own measure",
    "refuted": "No",
    "conditional": "Only under choices the paper leaves open",
    "ill-posed": "Not as the paper asks it: the question has no gauge-free answer",
    "inconclusive": "Undecided",
}


def headline_paragraph(
    findings: Mapping[str, Mapping[str, Any]],
    headline: Mapping[str, Mapping[str, Any]] | None = None,
) -> str:
    """A short answer to 'is Kruppa more robust?' from the evidence of C14 and B1, B2, B3, B5-B7.

    Parameters
    ----------
    findings : mapping
        Finding id -> finding (as in ``claims.json``); missing findings are left out.
    headline : mapping, optional
        Claim id -> the verdict at the largest trial count
        (:func:`selfcal.audit._stability.headline_verdicts`); C14's answer and deciding sentence
        are then read from it, with the trial count and the reference verdict where it differs.

    Returns
    -------
    str
        One Markdown paragraph with links to the sections, or ``""`` without C14.
    """
    if "C14" not in findings:
        return ""
    c14 = findings["C14"]
    stable = (headline or {}).get("C14")
    verdict = stable["verdict"] if stable else c14["verdict"]
    where = "[C14](#c14)"
    if stable:
        where += f", at {stable['trials']} trials per setting" + (
            f"; {stable['reference_verdict']} at {stable['reference_trials']}" if stable["differs"] else ""
        )
    parts = [f"**Is Kruppa more robust, as the paper concludes?** {ANSWER.get(verdict, verdict)}"
             f" ({where})."]
    ev = c14["evidence"]
    if stable:
        parts.append(str(stable["deciding"]).strip())
    elif isinstance(ev.get("deciding"), Mapping) and ev["deciding"].get("text"):
        parts.append(str(ev["deciding"]["text"]))
    try:
        if "B3" in findings:
            b3 = findings["B3"]["evidence"]
            d = b3["decisions"]
            parts.append(
                f"Over all gauges the comparison is moved by some gauge in {d['refuted']} of"
                f" {b3['cells_judged']} (kind, scales) cells, and its majority flips in"
                f" {len(b3['flips'])} (kind, gauge) combinations ([B3](#b3))."
            )
        if "B1" in findings:
            b1 = findings["B1"]["evidence"]
            parts.append(
                f"Within a method the paper's measure predicts the calibration error in"
                f" {b1['paper_measure_predicting']} of {b1['paper_measure_cells']} cells and the"
                f" opposite in {b1['paper_measure_opposite']} ([B1](#b1))."
            )
        if "B2" in findings:
            b2 = findings["B2"]["evidence"]
            excluded = len(b2["cells_excluded_unconverged"])
            parts.append(
                f"End to end from noisy images Kruppa calibrates better, beyond the interval, in"
                f" {b2['decisions']['shown']} of {b2['cells_compared']} cells and worse in"
                f" {b2['decisions']['refuted']}, the rest tied"
                + (f" ({excluded} more cells left out: a refinement did not converge)" if excluded else "")
                + " ([B2](#b2))"
                + (
                    f", while normalising the image coordinates helps in"
                    f" {findings['B5']['evidence']['decisions']['shown']} and hurts in"
                    f" {findings['B5']['evidence']['decisions']['refuted']}"
                    f" of {findings['B5']['evidence']['cells_compared']} ([B5](#b5))."
                    if "B5" in findings else "."
                )
            )
        if "B6" in findings:
            b6 = findings["B6"]["evidence"]["kruppa_only_families"]["kruppa"]
            parts.append(
                "At critical motions the dual quadric with its rank-3 constraint fails wherever"
                " Kruppa does"
                + (f", and Kruppa alone fails for {', '.join(b6)} captures" if b6 else "")
                + " ([B6](#b6))."
            )
        if "B7" in findings:
            b7 = findings["B7"]["evidence"]["agreement"]
            parts.append(
                f"The first-order predicted error names the more accurate method in"
                f" {b7['better_named']} of {b7['named']} geometries and the less accurate one in"
                f" {b7['worse_named']}, the rest unresolved ([B7](#b7))."
            )
            total = findings["B7"]["evidence"].get("same_minimum_total")
            if total:
                fewest = total["fewest_converged"]
                parts.append(
                    "By the maximum-likelihood covariance, which no gauge moves, the two are one"
                    " estimator where a bundle adjustment from either linear step converges: the"
                    f" same minimum in {total['same']} of the {total['both_converged']} draws in"
                    f" which both converged, of {total['draws']} (the fewest from the"
                    f" {fewest['start']} start on the {fewest['rig']} rig, {fewest['converged']} of"
                    f" {fewest['draws']}) ([B7](#b7))."
                )
    except (KeyError, TypeError):
        pass  # evidence of another shape: the answer and its link stand alone
    parts.append("Details: [Claims](#claims), [Beyond the paper](#beyond-the-paper).")
    return " ".join(parts)


def bottom_line_markdown(
    findings: Sequence[Mapping[str, Any]],
    headline: Mapping[str, Mapping[str, Any]] | None = None,
) -> str:
    """The report's "Bottom line" section: one bullet per finding, then the headline answer.

    Parameters
    ----------
    findings : sequence of mapping
        The findings in report order, as stored in ``claims.json``.
    headline : mapping, optional
        Claim id -> the verdict at the largest trial count the audit ran
        (:func:`selfcal.audit._stability.headline_verdicts`); those claims' bullets give it,
        with their trial count and the reference verdict where it differs.

    Returns
    -------
    str
        Markdown, starting with the ``## Bottom line`` heading.
    """
    stable = headline or {}
    lines = ["## Bottom line", ""]
    lines += [_bullet(f, stable.get(str(f["id"]))) for f in findings]
    text = headline_paragraph({str(f["id"]): f for f in findings}, headline)
    if text:
        lines += ["", text]
    return "\n".join(lines) + "\n"
