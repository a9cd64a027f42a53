"""SymPy derivation of the Kruppa and dual-quadric coefficient families.

Every coefficient is derived from a matrix identity, never typed in:

* Kruppa side (paper eq. (1), (2) and the appendix matrix A):
  ``vech(F C F^T) = L(F) x`` and ``vech([e]_x C [e]_x^T) = R(e) x`` with
  ``x = vech(C) = (c11, c12, c13, c22, c23, c33)``.
* Quadric side (paper eq. (3), (4) and the appendix matrix B):
  ``vech(P Omega P^T) = R(P) y`` and ``vech(upper-left 3x3 of Omega) = L y`` with
  ``y = (O11, O12, O13, O22, O23, O33, O14, O24, O34, O44)``, the appendix's order.

Conventions (written down once, used everywhere in selfcal):

* ``vech`` of a symmetric 3x3 matrix lists the entries (11, 12, 13, 22, 23, 33); equation
  rows follow the same order.
* ``vech`` of a symmetric 4x4 matrix lists the 3x3 part first, then (14, 24, 34, 44).
* Each unknown appears once, so an off-diagonal unknown carries the factor 2 wherever it
  occurs twice in an entry of the product.
* ``[e]_x`` is the cross-product matrix, ``[e]_x v = e x v``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

__all__ = [
    "VECH3_INDEX",
    "VECH4_INDEX",
    "Family",
    "cross_matrix",
    "families",
    "kruppa_L",
    "kruppa_R",
    "quadric_L",
    "quadric_R",
    "symbols_C",
    "symbols_Omega",
    "symbols_F",
    "symbols_P",
    "symbols_e",
    "vech3",
    "vech4",
]

#: (row, col), 0-based, of the entries of vech for a symmetric 3x3 matrix.
VECH3_INDEX: tuple[tuple[int, int], ...] = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
#: (row, col), 0-based, of the entries of vech for a symmetric 4x4 matrix (appendix order).
VECH4_INDEX: tuple[tuple[int, int], ...] = VECH3_INDEX + ((0, 3), (1, 3), (2, 3), (3, 3))


def _matrix_symbols(letter: str, rows: int, cols: int) -> sp.Matrix:
    return sp.Matrix(rows, cols, lambda i, j: sp.Symbol(f"{letter}{i + 1}{j + 1}", real=True))


@cache
def symbols_F() -> sp.Matrix:
    """The 3x3 fundamental matrix with entries ``F11 .. F33`` (``F_k^{ij}`` of the appendix)."""
    return _matrix_symbols("F", 3, 3)


@cache
def symbols_e() -> sp.Matrix:
    """The epipole ``e' = (e1, e2, e3)^T`` (``e'^i_k`` of the appendix)."""
    return sp.Matrix(3, 1, [sp.Symbol(f"e{i + 1}", real=True) for i in range(3)])


@cache
def symbols_P() -> sp.Matrix:
    """The 3x4 projective camera with entries ``P11 .. P34`` (``P_k^{ij}`` of the appendix)."""
    return _matrix_symbols("P", 3, 4)


def _symmetric_from(letter: str, n: int) -> sp.Matrix:
    return sp.Matrix(
        n, n, lambda i, j: sp.Symbol(f"{letter}{min(i, j) + 1}{max(i, j) + 1}", real=True)
    )


@cache
def symbols_C() -> sp.Matrix:
    """The symmetric image of the absolute conic's dual, ``C = K K^T`` (entries ``c11 .. c33``)."""
    return _symmetric_from("c", 3)


@cache
def symbols_Omega() -> sp.Matrix:
    """The symmetric 4x4 absolute dual quadric ``Omega*`` (entries ``O11 .. O44``)."""
    return _symmetric_from("O", 4)


def vech3(M: sp.Matrix) -> sp.Matrix:
    """The 6-vector of a symmetric 3x3 matrix, order (11, 12, 13, 22, 23, 33)."""
    return sp.Matrix([M[i, j] for i, j in VECH3_INDEX])


def vech4(M: sp.Matrix) -> sp.Matrix:
    """The 10-vector of a symmetric 4x4 matrix, order (11,12,13,22,23,33,14,24,34,44)."""
    return sp.Matrix([M[i, j] for i, j in VECH4_INDEX])


def cross_matrix(v: sp.Matrix) -> sp.Matrix:
    """``[v]_x`` with ``[v]_x w = v x w``."""
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _linear_coefficients(expressions: sp.Matrix, unknowns: sp.Matrix) -> sp.Matrix:
    """The matrix ``M`` with ``expressions = M unknowns``, checked to be exact."""
    expanded = expressions.applyfunc(sp.expand)
    M = expanded.jacobian(unknowns).applyfunc(sp.expand)
    if any(c.free_symbols & set(unknowns) for c in M):
        raise AssertionError("the identity is not linear in the unknowns")
    residual = (expanded - M * unknowns).applyfunc(sp.expand)
    if any(r != 0 for r in residual):
        raise AssertionError("the linear form does not reproduce the identity")
    return M


@cache
def kruppa_L() -> sp.Matrix:
    """Kruppa ``L(F)`` (6x6): ``vech(F C F^T) = L(F) vech(C)``; the appendix's ``L^k``."""
    F, C = symbols_F(), symbols_C()
    return _linear_coefficients(vech3(F * C * F.T), vech3(C))


@cache
def kruppa_R() -> sp.Matrix:
    """Kruppa ``R(e)`` (6x6): ``vech([e]_x C [e]_x^T) = R(e) vech(C)``; the appendix's ``R^k``."""
    E, C = cross_matrix(symbols_e()), symbols_C()
    return _linear_coefficients(vech3(E * C * E.T), vech3(C))


@cache
def quadric_R() -> sp.Matrix:
    """Quadric ``R(P)`` (6x10): ``vech(P Omega P^T) = R(P) vech(Omega)``; appendix ``R^k`` of B."""
    P, Om = symbols_P(), symbols_Omega()
    return _linear_coefficients(vech3(P * Om * P.T), vech4(Om))


@cache
def quadric_L() -> sp.Matrix:
    """Quadric ``L`` (6x10): ``vech(Omega[:3, :3]) = L vech(Omega)``, i.e. ``[I_6 | 0]``.

    With the first camera ``P_1 = [I | 0]``, ``C = P_1 Omega P_1^T`` is the upper-left block, so
    the k-th equation ``C = s'_k P_k Omega P_k^T`` reads ``L y - s'_k R(P_k) y = 0``.
    """
    Om = symbols_Omega()
    return _linear_coefficients(vech3(Om[:3, :3]), vech4(Om))


@dataclass(frozen=True)
class Family:
    """One derived coefficient family, ready for code generation.

    Attributes
    ----------
    name : str
        Kernel name in the generated module.
    matrix : sympy.Matrix
        The derived coefficients.
    inputs : tuple of (str, tuple of int)
        Argument names and the trailing shape each argument has.
    components : dict
        Maps each free symbol to ``(argument name, index tuple)``.
    identity : str
        The identity the family is derived from, for the generated docstring.
    """

    name: str
    matrix: sp.Matrix
    inputs: tuple[tuple[str, tuple[int, ...]], ...]
    components: dict[sp.Symbol, tuple[str, tuple[int, ...]]]
    identity: str


def _components(arg: str, M: sp.Matrix) -> dict[sp.Symbol, tuple[str, tuple[int, ...]]]:
    out: dict[sp.Symbol, tuple[str, tuple[int, ...]]] = {}
    for i in range(M.rows):
        for j in range(M.cols):
            sym = M[i, j]
            out[sym] = (arg, (i,) if M.cols == 1 else (i, j))
    return out


@cache
def families() -> tuple[Family, ...]:
    """All coefficient families, in the order they are generated."""
    F, e, P = symbols_F(), symbols_e(), symbols_P()
    s = sp.Symbol("s", real=True)
    cF, ce, cP = _components("F", F), _components("e", e), _components("P", P)
    cs = {s: ("s", ())}
    return (
        Family("kruppa_L", kruppa_L(), (("F", (3, 3)),), cF, "vech(F C F^T) = L(F) vech(C)"),
        Family(
            "kruppa_R",
            kruppa_R(),
            (("e", (3,)),),
            ce,
            "vech([e]_x C [e]_x^T) = R(e) vech(C)",
        ),
        Family(
            "kruppa_block",
            (kruppa_L() - s * kruppa_R()).applyfunc(sp.expand),
            (("F", (3, 3)), ("e", (3,)), ("s", ())),
            {**cF, **ce, **cs},
            "L(F) - s R(e), one pair's 6 rows of A(s) (paper eq. (2), appendix)",
        ),
        Family("quadric_L", quadric_L(), (("P", (3, 4)),), cP, "vech(Omega[:3, :3]) = L vech(Omega)"),
        Family(
            "quadric_R",
            quadric_R(),
            (("P", (3, 4)),),
            cP,
            "vech(P Omega P^T) = R(P) vech(Omega)",
        ),
        Family(
            "quadric_block",
            (quadric_L() - s * quadric_R()).applyfunc(sp.expand),
            (("P", (3, 4)), ("s", ())),
            {**cP, **cs},
            "L - s' R(P), one camera's 6 rows of B(s') (paper eq. (3), (4), appendix)",
        ),
    )
