"""The one printing layer of every kernel target: the families a printer can print, their
generator order, their entries as polynomials with integer coefficients (term by term in
SymPy's lexicographic monomial order) and the "generated file" notices.

Every printer (:mod:`symbolic.codegen` for NumPy, :mod:`symbolic.codegen_xp`,
:mod:`symbolic.codegen_c`, :mod:`symbolic.codegen_chain`) reads the derivations through this
module and nothing else; the derivations (:mod:`symbolic.derivation`,
:mod:`symbolic.jacobians`) import no printer.

Printing each target from the same term list in the same order is what makes the float64
kernels of different targets agree to the last bit: a term ``c * x1 * x2**2`` is evaluated as
``((c * x1) * (x2 * x2))`` by the Python printers (Python's precedence) and printed with the
same parentheses by the C printers, and the terms are summed left to right in all of them.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import sympy as sp

from symbolic import derivation, jacobians
from symbolic.derivation import Family

__all__ = [
    "Term",
    "c_integer",
    "constant",
    "derivative_families",
    "expression",
    "family",
    "generators",
    "kernel_families",
    "python_notice",
    "python_power",
    "square_power",
    "terms",
    "used_symbols",
]

#: (integer coefficient, exponent of each generator)
Term = tuple[int, tuple[int, ...]]

#: The first lines of every generated Python file: what it is printed from and by.
_PYTHON_NOTICE = """\
# GENERATED FILE -- DO NOT EDIT.
# Source: {source},
# printed by {printer}. Regenerate with `python -m symbolic.codegen`;
# `python -m symbolic.codegen --check` fails when this file drifts from the derivation.
"""


def kernel_families() -> tuple[Family, ...]:
    """The coefficient families (symbolic/derivation.py), in the order they are printed."""
    return derivation.families()


def derivative_families() -> tuple[Family, ...]:
    """The derivative families of the covariance propagation (symbolic/jacobians.py)."""
    return jacobians.families()


@cache
def _by_name() -> dict[str, Family]:
    return {f.name: f for f in (*kernel_families(), *derivative_families())}


def family(name: str) -> Family:
    """The coefficient or derivative family called ``name``."""
    by_name = _by_name()
    if name not in by_name:
        raise ValueError(f"family: expected one of {sorted(by_name)} but got {name!r}")
    return by_name[name]


def python_notice(source: str, printer: str) -> str:
    """The "generated file, do not edit" lines of a printed Python module: ``source`` names
    the derivation (``symbolic/derivation.py (SymPy derivation of ...)``), ``printer`` the
    module that printed it (``symbolic/codegen.py``)."""
    return _PYTHON_NOTICE.format(source=source, printer=printer)


def generators(family: Family) -> list[sp.Symbol]:
    """The family's symbols in argument order, then index order within an argument."""
    args = [a for a, _ in family.inputs]
    return sorted(
        family.components,
        key=lambda sym: (args.index(family.components[sym][0]), family.components[sym][1]),
    )


def used_symbols(family: Family) -> set[sp.Symbol]:
    """The symbols some entry of the family depends on."""
    return set().union(*(entry.free_symbols for entry in family.matrix))


def constant(entry: sp.Expr) -> int | None:
    """The integer value of a constant entry (0 for a zero), None for a polynomial."""
    entry = sp.expand(entry)
    if entry == 0:
        return 0
    if not entry.is_Number:
        return None
    if not entry.is_Integer:
        raise ValueError(f"non-integer constant {entry}")
    return int(entry)


def terms(entry: sp.Expr, gens: list[sp.Symbol]) -> list[Term]:
    """The terms of a polynomial entry with integer coefficients, in lex monomial order."""
    poly = sp.Poly(sp.expand(entry), *gens)
    out = []
    for monomial, coefficient in poly.terms():  # lexicographic order, deterministic
        if not coefficient.is_Integer:
            raise ValueError(f"non-integer coefficient {coefficient} in {entry}")
        out.append((int(coefficient), tuple(int(k) for k in monomial)))
    return out


def expression(
    entry: sp.Expr,
    gens: list[sp.Symbol],
    power: Callable[[str, int], str],
    integer: Callable[[int], str] = str,
) -> str:
    """Source of a polynomial entry: ``power(name, k)`` prints ``name**k`` (k >= 2),
    ``integer(c)`` an integer constant; terms joined by `` + `` / `` - ``, left to right."""
    names = [g.name for g in gens]
    parts = []
    for coefficient, monomial in terms(entry, gens):
        factors = []
        for text, k in zip(names, monomial, strict=True):
            if k == 1:
                factors.append(text)
            elif k > 1:
                factors.append(power(text, k))
        magnitude = abs(coefficient)
        if not factors:
            body = integer(magnitude)
        elif magnitude == 1:
            body = "*".join(factors)
        else:
            body = f"{integer(magnitude)}*" + "*".join(factors)
        parts.append(("-" if coefficient < 0 else "+") + body)
    text = " ".join(parts)
    text = text.replace(" +", " + ").replace(" -", " - ")
    return text[1:] if text.startswith("+") else "-" + text[1:]


def python_power(name: str, k: int) -> str:
    """``x**k`` (binds tighter than ``*`` and unary minus in Python)."""
    return f"{name}**{k}"


def square_power(name: str, k: int) -> str:
    """``(x*x)``: a square as one parenthesised product, which is what NumPy's ``x**2``
    computes, so the value does not depend on a library's ``pow`` (C, array API)."""
    if k != 2:
        raise ValueError(f"power {k} of {name}: only squares are printed (as a parenthesised x*x)")
    return f"({name}*{name})"


def c_integer(value: int) -> str:
    """An integer constant as a C ``double`` literal."""
    return f"{value}.0"
