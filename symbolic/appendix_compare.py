"""The comparison engine of the appendix audit: printed matrix entries against the derivation.

Every legible entry of the transcribed appendix matrices (:mod:`symbolic.appendix`; the
Kruppa blocks L, R of section 2.1.1 and the quadric blocks R, L of section 2.2) is compared
with the matrix :mod:`symbolic.derivation` derives, and each disagreement is classified as a
:class:`Discrepancy` of one of :data:`KINDS` (``sign``, ``factor``, ``symbol``, ``shape``;
``definition`` and ``terminology`` are the text's). :func:`paper_notation_from_expr` writes a
derived entry in the appendix's own notation, so the report can print what the entry should be.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import sympy as sp

from symbolic.appendix import (
    Place,
    PrintedMatrix,
)
from symbolic.derivation import (
    kruppa_L,
    kruppa_R,
    quadric_L,
    quadric_R,
    symbols_C,
    symbols_e,
    symbols_F,
    symbols_Omega,
    symbols_P,
    vech3,
    vech4,
)
from symbolic.printed_terms import (
    ILLEGIBLE,
    epipole_reading_from_printed,
    integer_from_printed,
    terms_from_printed,
)

__all__ = [
    "KINDS",
    "MATRIX_KEYS",
    "Discrepancy",
    "EntryVerdict",
    "MatrixComparison",
    "comparison_from_matrix",
    "derived_matrix",
    "paper_notation_from_expr",
]

#: The discrepancy kinds, in the order the report lists them.
KINDS: tuple[str, ...] = ("sign", "factor", "symbol", "shape", "definition", "terminology")
#: The appendix matrices, in the order of the report.
MATRIX_KEYS: tuple[str, ...] = ("kruppa.L", "kruppa.R", "quadric.R", "quadric.L")
#: Root seed of the rational points of the counts (the CLI's default seed).

_DERIVED: dict[str, Callable[[], sp.Matrix]] = {
    "kruppa.L": kruppa_L,
    "kruppa.R": kruppa_R,
    "quadric.L": quadric_L,
    "quadric.R": quadric_R,
}
_LETTER_SYMBOLS: dict[str, Callable[[], sp.Matrix]] = {
    "F": symbols_F,
    "P": symbols_P,
    "e": symbols_e,
}


def derived_matrix(key: str) -> sp.Matrix:
    """The derivation's matrix for a report key (``"kruppa.L"`` ... ``"quadric.R"``)."""
    if key not in _DERIVED:
        raise ValueError(f"expected a matrix key among {list(_DERIVED)} but got {key!r}")
    return _DERIVED[key]()


def _unknowns(key: str) -> sp.Matrix:
    return vech3(symbols_C()) if key.startswith("kruppa") else vech4(symbols_Omega())


def _unknown_name(symbol: sp.Symbol) -> str:
    """``c11`` -> ``c_11``, ``O44`` -> ``Omega*_44`` (plain text for notes)."""
    name = str(symbol)
    return ("Omega*_" if name.startswith("O") else "c_") + name[1:]


def _unknown_latex(symbol: sp.Symbol) -> str:
    name = str(symbol)
    return ("\\Omega_{" if name.startswith("O") else "c_{") + name[1:] + "}"


# --------------------------------------------------------------------------------------------
# The paper's notation for derived entries.


def _index_of(letter: str) -> dict[sp.Symbol, tuple[int, ...]]:
    M = _LETTER_SYMBOLS[letter]()
    if M.cols == 1:
        return {M[i, 0]: (i + 1,) for i in range(M.rows)}
    return {M[i, j]: (i + 1, j + 1) for i in range(M.rows) for j in range(M.cols)}


def _atom_text(letter: str, index: tuple[int, ...]) -> str:
    if letter == "e":
        return f"e'^{{{index[0]}}}_k"
    return f"{letter}_k^{{{''.join(map(str, index))}}}"


def paper_notation_from_expr(expr: sp.Expr, letter: str) -> str:
    """A derived entry written in the appendix's notation (``2F_k^{11}F_k^{12}``,
    ``-(e'^{3}_k)^2``, ``0``): terms in SymPy's lexicographic order, factors by index."""
    expr = sp.expand(expr)
    if expr == 0:
        return "0"
    if not letter:
        if not expr.is_Integer:
            raise ValueError(f"expected an integer entry but got {expr}")
        return str(int(expr))
    index = _index_of(letter)
    gens = list(index)
    poly = sp.Poly(expr, *gens)
    pieces: list[tuple[bool, str]] = []
    for monomial, coefficient in poly.terms():
        factors = []
        for gen, power in zip(gens, monomial, strict=True):
            if power:
                atom = _atom_text(letter, index[gen])
                factors.append(atom if power == 1 else f"({atom})^{power}")
        magnitude = abs(int(coefficient))
        body = (" " if letter == "e" else "").join(factors)
        text = (str(magnitude) if magnitude != 1 or not factors else "") + body
        pieces.append((coefficient < 0, text))
    out = ("-" if pieces[0][0] else "") + pieces[0][1]
    for negative, text in pieces[1:]:
        out += (" - " if negative else " + ") + text
    return out


# --------------------------------------------------------------------------------------------
# Entry comparison.


@dataclass(frozen=True)
class Discrepancy:
    """One discrepancy between the paper and the derivation.

    ``row`` and ``col`` are 1-based as in the paper, ``None`` for whole matrices and text.
    """

    id: str
    matrix: str
    row: int | None
    col: int | None
    printed: str
    derived: str
    kind: str
    note: str
    place: Place

    def as_json(self) -> dict[str, Any]:
        """The record of ``appendix.json`` (its schema)."""
        return {
            "id": self.id,
            "matrix": self.matrix,
            "row": self.row,
            "col": self.col,
            "printed": self.printed,
            "derived": self.derived,
            "kind": self.kind,
            "note": self.note,
        }


@dataclass(frozen=True)
class EntryVerdict:
    """The comparison of one derived entry with its printed cell (``printed`` is ``None``
    where the paper prints no cell there)."""

    row: int
    col: int
    printed: str | None
    derived: str
    reading: str
    findings: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class MatrixComparison:
    """One appendix matrix compared entry by entry."""

    key: str
    title: str
    places: tuple[Place, ...]
    printed_shape: tuple[int, int]
    derived_shape: tuple[int, int]
    entries: tuple[EntryVerdict, ...]
    discrepancies: tuple[Discrepancy, ...]

    @property
    def checked(self) -> int:
        """Entries of the derived matrix compared (a missing printed cell counts as checked
        and is reported by the ``shape`` discrepancy)."""
        return len(self.entries)


def _symbol(letter: str, superscript: str | None, cell: str) -> sp.Symbol:
    M = _LETTER_SYMBOLS[letter]()
    if superscript is None or not re.fullmatch(r"[1-9]{2}", superscript):
        raise ValueError(
            f"printed cell {cell!r}: expected an index ij in 1..9 but got {superscript!r}"
        )
    i, j = int(superscript[0]), int(superscript[1])
    if not (1 <= i <= M.rows and 1 <= j <= M.cols):
        raise ValueError(
            f"printed cell {cell!r}: expected an index within {M.rows}x{M.cols} but got {superscript}"
        )
    return M[i - 1, j - 1]


def _findings_polynomial(letter: str, cell: str, derived: sp.Expr) -> list[tuple[str, str]]:
    terms = terms_from_printed(cell)
    findings: list[tuple[str, str]] = []
    wrong = sorted({a.letter for t in terms for a in t.atoms if a.letter != letter})
    if wrong:
        findings.append(("symbol", f"letter {', '.join(wrong)} printed for {letter}"))
    expr = sp.Integer(0)
    for term in terms:
        monomial = sp.Integer(term.coefficient)
        for atom in term.atoms:
            monomial *= _symbol(letter, atom.superscript, cell) ** atom.power
        expr += monomial
    gens = list(_index_of(letter))
    printed_terms = dict(sp.Poly(expr, *gens).terms()) if expr != 0 else {}
    derived_terms = dict(sp.Poly(derived, *gens).terms()) if derived != 0 else {}
    if printed_terms == derived_terms:
        return findings
    if set(printed_terms) != set(derived_terms):
        findings.append(
            ("symbol", "printed monomials differ from the derived ones (index or term)")
        )
        return findings
    flipped = [m for m in derived_terms if (printed_terms[m] < 0) != (derived_terms[m] < 0)]
    scaled = [m for m in derived_terms if abs(printed_terms[m]) != abs(derived_terms[m])]
    n = len(derived_terms)
    if flipped:
        findings.append(("sign", "sign of the entry" if len(flipped) == n else "sign of one term"))
    if scaled:
        pairs = ", ".join(f"{abs(printed_terms[m])} for {abs(derived_terms[m])}" for m in scaled)
        findings.append(("factor", f"factor {pairs}"))
    return findings


def _derived_epipole(derived: sp.Expr) -> tuple[int, int, str, tuple[int, ...]]:
    """Sign, factor, pattern and component indices of a derived epipole entry."""
    if derived == 0:
        return 0, 0, "zero", ()
    e = list(symbols_e())
    terms = sp.Poly(derived, *e).terms()
    if len(terms) != 1:
        raise AssertionError(f"a derived R(e) entry with several terms: {derived}")
    ((monomial, coefficient),) = terms
    components = tuple(i + 1 for i, p in enumerate(monomial) for _ in range(p))
    pattern = "square" if len(set(components)) == 1 else "product"
    return (1 if coefficient > 0 else -1), abs(int(coefficient)), pattern, components


def _reading_text(cell: str) -> str:
    r = epipole_reading_from_printed(cell)
    if r.pattern == "zero":
        return "zero"
    comps = ", ".join("illegible" if c is ILLEGIBLE else str(c) for c in r.components)
    return f"sign {'+' if r.sign > 0 else '-'}, factor {r.factor}, {r.pattern}, index ({comps})"


def _findings_epipole(cell: str, derived: sp.Expr) -> list[tuple[str, str]]:
    r = epipole_reading_from_printed(cell)
    sign, factor, pattern, components = _derived_epipole(derived)
    findings: list[tuple[str, str]] = []
    wrong = sorted({letter for letter in r.letters if letter != "e"})
    if wrong:
        findings.append(("symbol", f"letter {', '.join(wrong)} printed for e'"))
    if r.pattern != pattern:
        findings.append(("symbol", f"printed a {r.pattern}, the derivation has a {pattern}"))
        return findings
    if pattern == "zero":
        return findings
    legible = [c for c in r.components if c is not ILLEGIBLE]
    if any(legible.count(c) > components.count(c) for c in set(legible)):
        findings.append(
            ("symbol", f"legible index {legible} not in the derived {list(components)}")
        )
    if r.sign != sign:
        findings.append(
            ("sign", f"printed {'+' if r.sign > 0 else '-'}, derived {'+' if sign > 0 else '-'}")
        )
    if r.factor != factor:
        findings.append(("factor", f"printed factor {r.factor}, derived {factor}"))
    return findings


def _findings_integer(cell: str, derived: sp.Expr) -> list[tuple[str, str]]:
    printed, value = integer_from_printed(cell), int(derived)
    if printed == value:
        return []
    if printed == -value:
        return [("sign", "sign of the entry")]
    if printed and value:
        return [("factor", f"factor {abs(printed)} for {abs(value)}")]
    return [("symbol", f"printed {printed}, derived {value}")]


def comparison_from_matrix(printed: PrintedMatrix) -> MatrixComparison:
    """Compare one printed appendix matrix with the derivation, entry by entry.

    Entries are compared at the same (row, column); a shape mismatch is one ``shape``
    discrepancy, and the cells both have are still compared.
    """
    derived = derived_matrix(printed.key)
    cells = {(i, j): (text, place) for i, j, text, place in printed.entries()}
    finders = {
        "polynomial": lambda cell, d: _findings_polynomial(printed.letter, cell, d),
        "epipole": _findings_epipole,
        "integer": _findings_integer,
    }
    entries, discrepancies = [], []
    for i in range(derived.rows):
        for j in range(derived.cols):
            d = derived[i, j]
            derived_text = paper_notation_from_expr(d, printed.letter)
            cell, place = cells.get((i + 1, j + 1), (None, printed.place_of(j + 1)))
            findings: list[tuple[str, str]] = []
            reading = ""
            if cell is not None:
                findings = finders[printed.notation](cell, d)
                reading = _reading_text(cell) if printed.notation == "epipole" else "as printed"
            entries.append(EntryVerdict(i + 1, j + 1, cell, derived_text, reading, tuple(findings)))
            for kind, note in findings:
                assert cell is not None
                discrepancies.append(
                    Discrepancy(
                        f"{printed.key}[{i + 1},{j + 1}].{kind}",
                        printed.key,
                        i + 1,
                        j + 1,
                        cell,
                        derived_text,
                        kind,
                        note,
                        place,
                    )
                )
    shape = printed.shape
    if shape != (derived.rows, derived.cols):
        names = _unknowns(printed.key)
        missing = [j for j in range(shape[1], derived.cols)]
        zero = all(derived[i, j] == 0 for i in range(derived.rows) for j in missing)
        parts = [f"printed {shape[0]}x{shape[1]}, derived {derived.rows}x{derived.cols}"]
        if missing:
            labels = ", ".join(f"{j + 1} ({_unknown_name(names[j])})" for j in missing)
            parts.append(
                f"missing column(s) {labels} of the unknown vector"
                + ("; the derived column is zero in every row" if zero else "")
            )
        if shape[0] != derived.rows or shape[1] > derived.cols:
            parts.append("extra or missing rows/columns beyond the derived matrix")
        discrepancies.insert(
            0,
            Discrepancy(
                f"{printed.key}.shape",
                printed.key,
                None,
                None,
                f"{shape[0]}x{shape[1]}",
                f"{derived.rows}x{derived.cols}",
                "shape",
                "; ".join(parts),
                printed.blocks[0].place,
            ),
        )
    return MatrixComparison(
        printed.key,
        printed.title,
        tuple(b.place for b in printed.blocks),
        shape,
        (derived.rows, derived.cols),
        tuple(entries),
        tuple(discrepancies),
    )


