"""The paper's printed appendix matrices as callables, evaluated cell by cell from the
transcription (:mod:`symbolic.appendix`).

``printed_kruppa_blocks(F, e) -> (L, R)`` and ``printed_quadric_blocks(P) -> (L, R)`` compute
the appendix's ``L^k, R^k`` of A and of B exactly as printed, so that a conformance check
(:mod:`selfcal.testing`) can judge the printed formulas as it judges any implementation. The
reading rules, applied to every cell the same way:

* a polynomial cell (``2F_k^{12}F_k^{11}``) is the sum of its printed terms, each the printed
  integer coefficient times the printed factors; a factor whose letter is not the matrix's
  input (``R_k^{11}`` in the quadric ``R^k``, whose input is P) names nothing the callable is
  given and is read as 0;
* an epipole cell keeps its printed sign, factor and pattern (a square or a product of two
  components); its component indices, which the transcription lost, are the derivation's
  (:func:`symbolic.derivation.kruppa_R`) when the printed pattern is the derived one and every
  legible index is among the derived ones; any other epipole cell cannot be evaluated
  (ValueError) — the printed appendix has none;
* an integer cell is its integer; a printed block keeps its printed shape (the quadric ``L^k``
  is printed 6x9).

Nothing is parsed by ``sympify`` or ``eval``: the cells go through the transcription's readers.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import NDArray

from symbolic.appendix import (
    TRANSCRIPTION,
    PrintedMatrix,
    Transcription,
)
from symbolic.derivation import kruppa_R, symbols_e
from symbolic.printed_terms import (
    ILLEGIBLE,
    epipole_reading_from_printed,
    integer_from_printed,
    terms_from_printed,
)

__all__ = [
    "printed_kruppa_blocks",
    "printed_quadric_blocks",
    "kruppa_blocks_from_transcription",
    "quadric_blocks_from_transcription",
]

Cell = Callable[[dict[str, NDArray[Any]]], Any]


def _index(superscript: str | None, cell: str) -> tuple[int, int]:
    if superscript is None or len(superscript) != 2 or not superscript.isdigit():
        raise ValueError(f"printed cell {cell!r}: expected a two-digit index ij but got {superscript!r}")
    return int(superscript[0]) - 1, int(superscript[1]) - 1


def _polynomial_cell(cell: str, letter: str) -> Cell:
    terms = terms_from_printed(cell)
    plan: list[tuple[int, tuple[tuple[tuple[int, int], int], ...]]] = []
    for term in terms:
        if any(atom.letter != letter for atom in term.atoms):
            continue  # a letter the callable has no value for: the term reads as 0
        factors = tuple((_index(atom.superscript, cell), atom.power) for atom in term.atoms)
        plan.append((term.coefficient, factors))

    def value(inputs: dict[str, NDArray[Any]]) -> Any:
        X = inputs[letter]
        total = X[0, 0] * 0
        for coefficient, factors in plan:
            product = coefficient + X[0, 0] * 0
            for (i, j), power in factors:
                product = product * X[i, j] ** power
            total = total + product
        return total

    return value


@cache
def _derived_components() -> dict[tuple[int, int], tuple[int, ...]]:
    e = list(symbols_e())
    R = kruppa_R()
    out = {}
    for i in range(R.rows):
        for j in range(R.cols):
            if R[i, j] != 0:
                ((monomial, _),) = sp.Poly(R[i, j], *e).terms()
                out[(i, j)] = tuple(k for k, p in enumerate(monomial) for _ in range(p))
    return out


def _epipole_cell(cell: str, row: int, col: int) -> Cell:
    reading = epipole_reading_from_printed(cell)
    if reading.pattern == "zero" or any(letter != "e" for letter in reading.letters):
        return lambda inputs: inputs["e"][0] * 0
    derived = _derived_components().get((row, col))
    pattern = None if derived is None else ("square" if len(set(derived)) == 1 else "product")
    legible = [c - 1 for c in reading.components if c is not ILLEGIBLE]
    if derived is None or pattern != reading.pattern or any(
        legible.count(c) > derived.count(c) for c in set(legible)
    ):
        raise ValueError(
            f"printed epipole cell {cell!r} at ({row + 1}, {col + 1}): its lost component"
            " indices cannot be taken from the derivation (printed pattern or legible index"
            " differs from the derived entry)"
        )
    coefficient = reading.sign * reading.factor
    components = derived

    def value(inputs: dict[str, NDArray[Any]]) -> Any:
        e = inputs["e"]
        product = coefficient + e[0] * 0
        for k in components:
            product = product * e[k]
        return product

    return value


def _integer_cell(cell: str) -> Cell:
    n = integer_from_printed(cell)
    return lambda inputs: n + next(iter(inputs.values())).flat[0] * 0


def _cells(matrix: PrintedMatrix) -> tuple[tuple[int, int], list[tuple[int, int, Cell]]]:
    out = []
    for row, col, cell, _ in matrix.entries():
        if matrix.notation == "polynomial":
            fn = _polynomial_cell(cell, matrix.letter)
        elif matrix.notation == "epipole":
            fn = _epipole_cell(cell, row - 1, col - 1)
        else:
            fn = _integer_cell(cell)
        out.append((row - 1, col - 1, fn))
    return matrix.shape, out


def _evaluate(matrix: PrintedMatrix, inputs: dict[str, NDArray[Any]]) -> NDArray[Any]:
    shape, cells = _cells(matrix)
    exact = any(a.dtype == object for a in inputs.values())
    out = np.zeros(shape, dtype=object if exact else float)
    for i, j, fn in cells:
        out[i, j] = fn(inputs)
    return out


def _as_input(a: Any, name: str, shape: tuple[int, ...]) -> NDArray[Any]:
    array = np.asarray(a)
    if array.shape != shape:
        raise ValueError(f"{name}: expected shape {shape} but got shape {array.shape}")
    if array.dtype == object:
        return array
    return array.astype(float)


def kruppa_blocks_from_transcription(
    transcription: Transcription = TRANSCRIPTION,
) -> Callable[[Any, Any], tuple[NDArray[Any], NDArray[Any]]]:
    """``fn(F, e) -> (L, R)``: the Kruppa ``L^k`` and ``R^k`` as printed in ``transcription``.

    ``F`` (3, 3) and ``e`` (3,); float64 out for numeric input, object arrays for object
    input (exact for ``fmpq`` or Fraction entries). Shapes are the printed ones.
    """
    L_printed, R_printed = transcription.matrix("kruppa.L"), transcription.matrix("kruppa.R")
    _cells(L_printed)  # unreadable cells raise here, not at the first call
    _cells(R_printed)

    def blocks(F: Any, e: Any) -> tuple[NDArray[Any], NDArray[Any]]:
        inputs = {"F": _as_input(F, "F", (3, 3)), "e": _as_input(e, "e", (3,))}
        return _evaluate(L_printed, inputs), _evaluate(R_printed, inputs)

    return blocks


def quadric_blocks_from_transcription(
    transcription: Transcription = TRANSCRIPTION,
) -> Callable[[Any], tuple[NDArray[Any], NDArray[Any]]]:
    """``fn(P) -> (L, R)``: the quadric ``L^k`` and ``R^k`` of B as printed (P (3, 4))."""
    L_printed, R_printed = transcription.matrix("quadric.L"), transcription.matrix("quadric.R")
    _cells(L_printed)
    _cells(R_printed)

    def blocks(P: Any) -> tuple[NDArray[Any], NDArray[Any]]:
        inputs = {"P": _as_input(P, "P", (3, 4))}
        return _evaluate(L_printed, inputs), _evaluate(R_printed, inputs)

    return blocks


def printed_kruppa_blocks(F: Any, e: Any) -> tuple[NDArray[Any], NDArray[Any]]:
    """The Kruppa blocks as printed in the paper (see the module docstring)."""
    return kruppa_blocks_from_transcription()(F, e)


def printed_quadric_blocks(P: Any) -> tuple[NDArray[Any], NDArray[Any]]:
    """The dual-quadric blocks as printed in the paper (see the module docstring)."""
    return quadric_blocks_from_transcription()(P)

