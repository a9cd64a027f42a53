"""The appendix audit's result and report: ``appendix.md`` and ``appendix.json``.

:func:`audit_from_transcription` assembles the :class:`AuditResult` (the matrix comparisons of
:mod:`symbolic.appendix_compare`, the text verdicts of :mod:`symbolic.appendix_text`, the
proofs and counts of :mod:`symbolic.appendix_proofs`); :func:`json_from_audit` and
:func:`markdown_from_audit` only read it, and :func:`write_appendix_report` writes both files
(rows and columns 1-based as in the paper; deterministic, byte-identical for the same
derivation and transcription).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import sympy as sp

from symbolic.appendix import (
    SOURCE,
    TRANSCRIPTION,
    PrintedMatrix,
    Transcription,
)
from symbolic.appendix_compare import (
    KINDS,
    MATRIX_KEYS,
    Discrepancy,
    MatrixComparison,
    _atom_text,
    _index_of,
    _unknown_latex,
    comparison_from_matrix,
    derived_matrix,
)
from symbolic.appendix_proofs import (
    Counts,
    KruppaProof,
    QuadricProof,
    counts_at_rational_points,
    kruppa_proof,
    quadric_proof,
)
from symbolic.appendix_text import (
    TextVerdict,
    verdict_from_text_item,
)
from symbolic.appendix_text_verdict import _yes
from symbolic.derivation import (
    VECH3_INDEX,
    symbols_C,
    symbols_Omega,
    vech3,
    vech4,
)

__all__ = [
    "AuditResult",
    "audit_from_transcription",
    "json_from_audit",
    "markdown_from_audit",
    "write_appendix_report",
]

# --------------------------------------------------------------------------------------------
# The whole audit.


@dataclass(frozen=True)
class AuditResult:
    """The audit of the whole transcription."""

    matrices: tuple[MatrixComparison, ...]
    text: tuple[TextVerdict, ...]
    kruppa: KruppaProof
    quadric: QuadricProof
    counts: Counts

    @property
    def discrepancies(self) -> tuple[Discrepancy, ...]:
        out = [d for m in self.matrices for d in m.discrepancies]
        for v in self.text:
            if v.kind is not None:
                out.append(
                    Discrepancy(
                        f"text.{v.item.key}.{v.kind}",
                        "text",
                        None,
                        None,
                        v.item.printed,
                        v.derived,
                        v.kind,
                        v.note,
                        v.item.place,
                    )
                )
        return tuple(out)

    @property
    def checked_entries(self) -> int:
        """Derived matrix entries compared plus text items judged."""
        return sum(m.checked for m in self.matrices) + len(self.text)

    def by_kind(self) -> dict[str, int]:
        found = self.discrepancies
        return {kind: sum(d.kind == kind for d in found) for kind in KINDS}


def audit_from_transcription(transcription: Transcription = TRANSCRIPTION) -> AuditResult:
    """Compare every matrix entry and judge every text item of ``transcription``."""
    keys = [m.key for m in transcription.matrices]
    if sorted(keys) != sorted(MATRIX_KEYS):
        raise ValueError(f"transcription: expected the matrices {list(MATRIX_KEYS)} but got {keys}")
    matrices = tuple(comparison_from_matrix(transcription.matrix(k)) for k in MATRIX_KEYS)
    text = tuple(verdict_from_text_item(item, transcription) for item in transcription.text)
    return AuditResult(matrices, text, kruppa_proof(), quadric_proof(), counts_at_rational_points())


@cache
def default_audit() -> AuditResult:
    """The audit of the committed transcription (computed once, then cached)."""
    return audit_from_transcription(TRANSCRIPTION)


def json_from_audit(result: AuditResult) -> dict[str, Any]:
    """``appendix.json``: ``{"source", "checked_entries", "discrepancies": [...]}``."""
    return {
        "source": SOURCE,
        "checked_entries": result.checked_entries,
        "discrepancies": [d.as_json() for d in result.discrepancies],
    }


# --------------------------------------------------------------------------------------------
# Markdown.


def _cell(text: str) -> str:
    return "`" + text.replace("`", "'").replace("|", "\\|") + "`" if text else ""


def _plain(text: str) -> str:
    return text.replace("|", "\\|")


def _latex_names() -> dict[sp.Symbol, str]:
    names: dict[sp.Symbol, str] = {}
    for letter in ("F", "P", "e"):
        for sym, index in _index_of(letter).items():
            names[sym] = _atom_text(letter, index)
    return names


def _latex_matrix(M: sp.Matrix) -> str:
    return sp.latex(M, symbol_names=_latex_names(), mat_str="bmatrix", mat_delim="")


def _corrected_latex(comparison: MatrixComparison, printed: PrintedMatrix) -> list[str]:
    M = derived_matrix(comparison.key)
    splits = [b.first_col - 1 for b in printed.blocks] + [M.cols]
    if comparison.printed_shape[1] != M.cols:
        splits = [0, M.cols]
    lines = []
    for lo, hi in itertools.pairwise(splits):
        label = f"columns {lo + 1}..{hi}" if (lo, hi) != (0, M.cols) else "all columns"
        lines += [f"{comparison.key}, {label}:", "", "$$", _latex_matrix(M[:, lo:hi]), "$$", ""]
    return lines


def markdown_from_audit(result: AuditResult, transcription: Transcription = TRANSCRIPTION) -> str:
    """``appendix.md``: every number and entry filled in from ``result``."""
    counts = result.counts
    found = result.discrepancies
    kinds = result.by_kind()
    n_matrix = sum(m.checked for m in result.matrices)
    out = [
        "# The paper's printed formulas, audited entry by entry",
        "",
        f"> **Source.** {SOURCE}.",
        ">",
        "> **The transcription lost indices.** The epipole entries of the Kruppa R^k lost most of "
        "their sub- and superscripts: `(e'_k)^2` no longer says which component is squared, and "
        "`e'_k e'^3` keeps only the index of its second factor. Signs, factors of 2 and the "
        "letters P and R survived. Those entries are compared only as far as they are legible "
        "(sign, factor, letter, monomial pattern, surviving indices); a lost index is marked "
        "illegible and never filled in. This transcription is the only copy audited.",
        "",
        "## Summary",
        "",
        f"Checked: {result.checked_entries} items: {n_matrix} matrix entries ("
        + ", ".join(f"{m.key} {m.checked}" for m in result.matrices)
        + f") and {len(result.text)} formulas and statements of the text.",
        "",
        f"Discrepancies: {len(found)}.",
        "",
        "| kind | count |",
        "|---|---|",
        *[f"| {kind} | {kinds[kind]} |" for kind in KINDS],
        "",
        "## Discrepancies",
        "",
        "| id | where | row | col | printed | derived (corrected) | kind | note |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for d in found:
        out.append(
            f"| {d.id} | {d.place.text()} | {'' if d.row is None else d.row} | "
            f"{'' if d.col is None else d.col} | {_cell(d.printed)} | {_cell(d.derived)} | "
            f"{d.kind} | {_plain(d.note)} |"
        )
    out += ["", "## The appendix matrices", ""]
    x_names = ", ".join(_unknown_latex(v) for v in vech3(symbols_C()))
    y_names = ", ".join(_unknown_latex(v) for v in vech4(symbols_Omega()))
    out += [
        "Unknowns: $x = (" + x_names + ")^T$ (the paper's c_1..c_6) and $y = (" + y_names + ")^T$; "
        "rows in the order (11, 12, 13, 22, 23, 33) of the symmetric 3x3 equation. "
        "Corrected entries are written in the appendix's notation.",
        "",
    ]
    for m in result.matrices:
        printed = transcription.matrix(m.key)
        places = "; ".join(p.text() for p in m.places)
        out += [
            f"### {m.key}: {m.title}",
            "",
            f"Printed at {places}; printed shape {m.printed_shape[0]}x{m.printed_shape[1]}, "
            f"derived shape {m.derived_shape[0]}x{m.derived_shape[1]}; {m.checked} entries "
            f"checked, {len(m.discrepancies)} discrepancies.",
            "",
        ]
        flagged = [e for e in m.entries if e.findings or e.printed is None]
        if m.key == "kruppa.R":
            out += [
                "| row | col | printed | legible reading | derived | verdict |",
                "|---|---|---|---|---|---|",
            ]
            for e in m.entries:
                verdict = ", ".join(k for k, _ in e.findings) or "agrees"
                out.append(
                    f"| {e.row} | {e.col} | {_cell(e.printed or '')} | {e.reading} | "
                    f"{_cell(e.derived)} | {verdict} |"
                )
            out.append("")
        elif flagged:
            out += ["| row | col | printed | derived | verdict |", "|---|---|---|---|---|"]
            for e in flagged:
                verdict = ", ".join(k for k, _ in e.findings) or "not printed (shape)"
                out.append(
                    f"| {e.row} | {e.col} | {_cell(e.printed or '')} | {_cell(e.derived)} | "
                    f"{verdict} |"
                )
            out.append("")
        else:
            out += ["Every entry agrees with the derivation.", ""]
        out += ["Corrected matrix (SymPy):", ""] + _corrected_latex(m, printed)
    out += [
        "## The text's formulas and statements",
        "",
        "| item | where | printed | verdict | what the derivation says | evidence |",
        "|---|---|---|---|---|---|",
    ]
    for v in result.text:
        verdict = v.kind or "agrees"
        note = f" ({v.note})" if v.note else ""
        out.append(
            f"| {v.item.key} | {v.item.place.text()} | {_cell(v.item.printed)} | {verdict} | "
            f"{_plain(v.derived)}{_plain(note)} | {_plain('; '.join(v.evidence))} |"
        )
    k, q = result.kruppa, result.quadric
    tilde = sp.diag(*([1] * q.omega_rank + [0] * (q.omega_size - q.omega_rank)))
    out += [
        "",
        "## Symbolic proofs",
        "",
        "Polynomial identities over Z in generic symbols: K upper triangular with six free "
        "entries, R = N / (1 + |q|^2) the Cayley rotation of q = (q1, q2, q3), T, a, d; "
        "denominators cleared with K^-1 = adj(K) / det(K).",
        "",
        f"- K adj(K) = det(K) I: {_yes(k.adjugate)}; N N^T = (1 + |q|^2)^2 I: "
        f"{_yes(k.rotation_orthogonal)}; det N = (1 + |q|^2)^3: {_yes(k.rotation_proper)}.",
        "- F = K^-T [T]_x R K^-1, e' = K T: F C F^T = det(K)^-m [e']_x C [e']_x^T holds for m = "
        + ", ".join(str(mm) for mm, ok in k.scale_exponents if ok)
        + " and fails for m = "
        + ", ".join(str(mm) for mm, ok in k.scale_exponents if not ok)
        + ".",
        f"- F^T e' = 0: {_yes(k.epipole_left_null)}; x_k^T F x_1 = 0 for a generic point: "
        f"{_yes(k.epipolar_constraint)}.",
        f"- W(e') vech(D) = D e' (rank {k.annihilator_rank}) annihilates R(e'): "
        f"{_yes(k.annihilates_R)}, and L(F) for every F with e'^T F = 0: {_yes(k.annihilates_L)}; "
        f"so a Kruppa block has rank at most {len(VECH3_INDEX) - k.annihilator_rank} for every s.",
        f"- H = [[K^-1, 0], [a^T, d]]: K [I | 0] H = [I | 0]: {_yes(q.first_camera)}; det H = "
        f"d / det K: {_yes(q.det_H_is_d_over_det_K)}.",
        f"- Omega* = H^-1 I~ H^-T with I~ = ${_latex_matrix(tilde)}$: P_k Omega* P_k^T = K K^T "
        "(s' = 1): "
        f"{_yes(q.projection_is_C)}; upper-left block K K^T: {_yes(q.upper_left_is_C)}; rank "
        f"{q.omega_rank}; Omega* (a^T, d)^T = 0: {_yes(q.plane_at_infinity_null)}.",
        f"- With the printed I~ (a 1 at (4, 4)): P_k Omega* P_k^T = K K^T + e'_k e'_k^T: "
        f"{_yes(q.printed_tilde_adds_ee)}.",
        f"- K^T C^-1 K = I: {_yes(q.iac_pullback)} (C^-1 is the IAC, C the DIAC).",
        "",
        "## Counts (sections 2.1.1 and 2.2)",
        "",
        f"Exact ranks over Q at {counts.points} rational points: the paper's K, a, d as the "
        "decimals they are printed as; for images 2 and 3 the Cayley rotation of a rational "
        f"vector and an integer translation, drawn with seed {counts.seed} "
        '(`selfcal._random.generator_for(seed, "appendix", "motion", image, point)`). '
        "Per-point values are listed; the eliminated-scale count is the rank, at the true C or "
        "Omega*, of the Jacobian of the cross-multiplied ratio equations.",
        "",
        "| count | ranks at the points |",
        "|---|---|",
        f"| Kruppa, one pair, known s (rank of L - sR) | {list(counts.pair_known_scale)} |",
        f"| Kruppa, one pair, s eliminated | {list(counts.pair_eliminated)} |",
        f"| Kruppa, three images, pairs (1,2), (1,3), s eliminated | {list(counts.three_first_pairs)} |",
        f"| Kruppa, three images, all pairs, s eliminated | {list(counts.three_all_pairs)} |",
        f"| quadric, one camera, known s' (rank of L - s'R) | {list(counts.camera_known_scale)} |",
        f"| quadric, one camera, s' eliminated | {list(counts.camera_eliminated)} |",
        "",
        f"Unknowns up to scale: {counts.unknowns_kruppa} (Kruppa), {counts.unknowns_quadric} "
        f"(quadric). (L - sR) vech(K K^T) = 0 at every point: {_yes(counts.kruppa_null)}; "
        f"(L - R(P_k)) vech(Omega*) = 0: {_yes(counts.quadric_null)}; block 1 of B is zero: "
        f"{_yes(counts.first_quadric_block_zero)}.",
        "",
    ]
    return "\n".join(out)


def write_appendix_report(out_dir: str | Path) -> list[Path]:
    """Write ``appendix.md`` and ``appendix.json`` into ``out_dir``; return their paths.

    Deterministic: the same derivation and transcription give byte-identical files.
    """
    from selfcal._io import dumps_json, write_text_atomic

    out = Path(out_dir)
    result = default_audit()
    md, js = out / "appendix.md", out / "appendix.json"
    write_text_atomic(md, markdown_from_audit(result))
    write_text_atomic(js, dumps_json(json_from_audit(result)))
    return [md, js]
