r"""The reader of the paper's printed terms: what is legible of a transcribed cell.

A cell of the appendix matrices (:mod:`symbolic.appendix`) is LaTeX such as ``2F_k^{12}F_k^{11}``
or ``-2e'_k e'^3``. The readers accept the paper's lossy forms and complete forms alike
(``e'_k``, ``e'^3``, ``e'^{3}_k``, ``F_k^{12}``), and raise ``ValueError`` on anything else.
Nothing is corrected or completed: they return what is legible and mark the rest
:data:`ILLEGIBLE`. An epipole entry printed ``-2e'_k e'^3`` reads as sign ``-1``, factor ``2``,
letter ``e``, a product of two components whose first component index is illegible and whose
second is ``3`` (the superscript that survived); ``(e'_k)^2`` reads as the square of one component
whose index is illegible. Cells are read by regular expressions and :func:`int` only; no printed
text ever reaches ``sympify`` or ``eval``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import Literal

__all__ = [
    "ILLEGIBLE",
    "Atom",
    "EpipoleReading",
    "PrintedTerm",
    "atoms_from_printed_term",
    "epipole_reading_from_printed",
    "integer_from_printed",
    "terms_from_printed",
]

#: Marks an index the transcription lost.
ILLEGIBLE = None


@dataclass(frozen=True)
class Atom:
    """One printed factor: a letter with what survived of its scripts, raised to ``power``."""

    letter: str
    primed: bool
    superscript: str | None
    subscript: str | None
    power: int


@dataclass(frozen=True)
class PrintedTerm:
    """One printed term: a signed integer coefficient times atoms."""

    coefficient: int
    atoms: tuple[Atom, ...]


def _script_pattern(name: str) -> str:
    """A sub- or superscript: ``{...}`` or a single character, captured as ``name``/``name1``."""
    return rf"(?:\{{(?P<{name}>[0-9a-z]+)\}}|(?P<{name}1>[0-9a-z]))"


_ATOM = re.compile(
    r"(?P<letter>[A-Za-z])(?P<prime>')?"
    r"(?:_" + _script_pattern("sub_a") + r")?"
    r"(?:\^" + _script_pattern("sup") + r")?"
    r"(?:_" + _script_pattern("sub_b") + r")?"
)
_COEFFICIENT = re.compile(r"(?P<sign>-)?(?P<digits>[0-9]+)?")


def _script(match: re.Match[str], name: str) -> str | None:
    return match.group(name) or match.group(name + "1")


def _atom_at(text: str, pos: int, cell: str) -> tuple[Atom, int]:
    power = 1
    if text.startswith("(", pos):
        close = text.find(")", pos)
        if close < 0:
            raise ValueError(f"printed cell {cell!r}: unbalanced parenthesis")
        inner, end = text[pos + 1 : close], close + 1
        hat = re.compile(r"\^(?:\{([0-9]+)\}|([0-9]))").match(text, end)
        if hat is None:
            raise ValueError(f"printed cell {cell!r}: expected a power after {text[pos:end]!r}")
        power = int(hat.group(1) or hat.group(2))
        atom, used = _atom_at(inner, 0, cell)
        if used != len(inner) or atom.power != 1:
            raise ValueError(f"printed cell {cell!r}: expected one factor inside {text[pos:end]!r}")
        return replace(atom, power=power), hat.end()
    m = _ATOM.match(text, pos)
    if m is None or m.end() == pos:
        raise ValueError(f"printed cell {cell!r}: expected a factor at {text[pos:]!r}")
    sub = _script(m, "sub_a") or _script(m, "sub_b")
    return Atom(m.group("letter"), m.group("prime") is not None, _script(m, "sup"), sub, 1), m.end()


def atoms_from_printed_term(text: str, cell: str | None = None) -> PrintedTerm:
    """Read one printed term such as ``-2e'_k e'^3`` or ``2F_k^{12}F_k^{11}``."""
    cell = text if cell is None else cell
    text = text.strip()
    m = _COEFFICIENT.match(text)
    assert m is not None  # the pattern matches the empty string
    sign = -1 if m.group("sign") else 1
    magnitude = int(m.group("digits")) if m.group("digits") else 1
    pos, atoms = m.end(), []
    while pos < len(text):
        if text[pos] == " ":
            pos += 1
            continue
        atom, pos = _atom_at(text, pos, cell)
        atoms.append(atom)
    if not atoms and not m.group("digits"):
        raise ValueError(f"printed cell {cell!r}: expected a term but got {text!r}")
    return PrintedTerm(sign * magnitude, tuple(atoms))


def terms_from_printed(cell: str) -> tuple[PrintedTerm, ...]:
    """Read a printed cell into its terms (``0`` reads as no terms).

    Terms are separated by `` + `` or `` - `` with spaces around the operator, as printed.
    """
    text = cell.strip()
    if not text:
        raise ValueError("printed cell: expected an entry but got an empty string")
    if text == "0":
        return ()
    pieces = re.split(r" ([+-]) ", text)
    terms = [atoms_from_printed_term(pieces[0], cell)]
    for op, piece in zip(pieces[1::2], pieces[2::2], strict=True):
        term = atoms_from_printed_term(piece, cell)
        terms.append(replace(term, coefficient=-term.coefficient) if op == "-" else term)
    return tuple(terms)


def integer_from_printed(cell: str) -> int:
    """A printed integer cell (``0``, ``1``, ``-1`` ...)."""
    if re.fullmatch(r"-?[0-9]+", cell.strip()) is None:
        raise ValueError(f"printed cell: expected an integer but got {cell!r}")
    return int(cell)


@dataclass(frozen=True)
class EpipoleReading:
    """What is legible of a printed epipole entry.

    Attributes
    ----------
    printed : str
        The cell as printed.
    sign : int
        ``+1``, ``-1``, or ``0`` for a printed zero.
    factor : int
        The magnitude of the numeric factor (``0`` for a zero).
    letters : tuple of str
        The letter of each factor (``e`` for ``e'``), primes dropped.
    pattern : {"zero", "square", "product"}
        ``square``: one component squared; ``product``: two factors of power one.
    components : tuple of (int or None)
        The component index of each factor where it survived, :data:`ILLEGIBLE` where not.
    """

    printed: str
    sign: int
    factor: int
    letters: tuple[str, ...]
    pattern: Literal["zero", "square", "product"]
    components: tuple[int | None, ...]


def epipole_reading_from_printed(cell: str) -> EpipoleReading:
    """The legible part of an epipole cell: sign, factor, letters, pattern, surviving indices.

    The component index of ``e'^i_k`` is its superscript ``i``; where the superscript is
    missing (``e'_k``) the index is :data:`ILLEGIBLE`. Never guessed.
    """
    terms = terms_from_printed(cell)
    if not terms:
        return EpipoleReading(cell, 0, 0, (), "zero", ())
    if len(terms) != 1:
        raise ValueError(f"printed epipole cell {cell!r}: expected a single term")
    (term,) = terms
    atoms = term.atoms
    if not atoms:
        raise ValueError(f"printed epipole cell {cell!r}: expected a monomial in e' but got a number")
    components: list[int | None] = []
    for atom in atoms:
        sup = atom.superscript
        if sup is not None and not re.fullmatch(r"[1-3]", sup):
            raise ValueError(f"printed epipole cell {cell!r}: expected a component 1..3 but got {sup!r}")
        components.append(ILLEGIBLE if sup is None else int(sup))
    letters = tuple(atom.letter for atom in atoms)
    if len(atoms) == 1 and atoms[0].power == 2:
        pattern: Literal["zero", "square", "product"] = "square"
    elif len(atoms) == 2 and all(atom.power == 1 for atom in atoms):
        pattern = "product"
    else:
        raise ValueError(f"printed epipole cell {cell!r}: expected e'^2 or a product of two e'")
    return EpipoleReading(
        cell, 1 if term.coefficient > 0 else -1, abs(term.coefficient), letters, pattern,
        tuple(components),
    )
