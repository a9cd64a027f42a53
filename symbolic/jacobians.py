"""SymPy derivation of the derivative kernels of first-order covariance propagation.

The linear self-calibration routes end in algebraic steps whose derivatives are polynomials
with integer coefficients; each is derived here by differentiating the identity it comes from
(never typed in); :mod:`symbolic.codegen` prints them into ``selfcal/_generated/jacobians.py``
and :mod:`symbolic.codegen_c` into the C header (this module imports no printer):

* ``kruppa_block_jacobian``: the derivative of one pair's six rows ``L(F) - s R(e)`` of A(s)
  (eq. (2)) with respect to ``(vec F, e, s)``, row-major vec;
* ``quadric_block_jacobian``: the derivative of one camera's six rows ``L - s' R(P)`` of B(s')
  (eq. (3), (4)) with respect to ``(vec P, s')``;
* ``conic_jacobian_from_intrinsics``: ``d vech(K K^T) / d theta`` (6x5) for
  ``theta = (fx, fy, skew, u0, v0)``, K33 = 1; the derivative of K from C is its inverse
  (together with the scale of C), see :mod:`selfcal.images._covariance`.

The null vectors and factorisations between these steps are differentiated by their
perturbation formulas in :mod:`selfcal.images._covariance` (Hartley and Zisserman, sec. 5.2;
Golub and Van Loan, sec. 8.1).
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from symbolic.derivation import (
    Family,
    kruppa_L,
    kruppa_R,
    quadric_L,
    quadric_R,
    symbols_e,
    symbols_F,
    symbols_P,
    vech3,
)

__all__ = [
    "conic_jacobian_from_intrinsics",
    "families",
    "kruppa_block_jacobian",
    "quadric_block_jacobian",
]


def _vector(letter: str, n: int) -> sp.Matrix:
    return sp.Matrix(n, 1, [sp.Symbol(f"{letter}{i + 1}", real=True) for i in range(n)])


def _flat(M: sp.Matrix) -> list[sp.Symbol]:
    return [M[i, j] for i in range(M.rows) for j in range(M.cols)]


def _components(arg: str, M: sp.Matrix) -> dict[sp.Symbol, tuple[str, tuple[int, ...]]]:
    return {
        M[i, j]: (arg, (i,) if M.cols == 1 else (i, j)) for i in range(M.rows) for j in range(M.cols)
    }


def _vec(M: sp.Matrix) -> sp.Matrix:
    return sp.Matrix(_flat(M))


@cache
def kruppa_block_jacobian() -> sp.Matrix:
    """``d vec(L(F) - s R(e)) / d (vec F, e, s)`` (36x13), both vec row-major."""
    F, e = symbols_F(), symbols_e()
    s = sp.Symbol("s", real=True)
    block = _vec(kruppa_L() - s * kruppa_R())
    return block.jacobian(sp.Matrix([*_flat(F), *e, s])).applyfunc(sp.expand)


@cache
def quadric_block_jacobian() -> sp.Matrix:
    """``d vec(L - s R(P)) / d (vec P, s)`` (60x13), both vec row-major."""
    P = symbols_P()
    s = sp.Symbol("s", real=True)
    block = _vec(quadric_L() - s * quadric_R())
    return block.jacobian(sp.Matrix([*_flat(P), s])).applyfunc(sp.expand)


@cache
def conic_jacobian_from_intrinsics() -> sp.Matrix:
    """``d vech(K K^T) / d theta`` (6x5), ``K = [[fx, skew, u0], [0, fy, v0], [0, 0, 1]]``."""
    t = _vector("t", 5)
    K = sp.Matrix([[t[0], t[2], t[3]], [0, t[1], t[4]], [0, 0, 1]])
    return vech3(K * K.T).jacobian(t).applyfunc(sp.expand)


@cache
def families() -> tuple[Family, ...]:
    """The derivative kernels, in the order they are generated."""
    F, e, P = symbols_F(), symbols_e(), symbols_P()
    t = _vector("t", 5)
    s = sp.Symbol("s", real=True)
    cs = {s: ("s", ())}
    return (
        Family(
            "kruppa_block_jacobian",
            kruppa_block_jacobian(),
            (("F", (3, 3)), ("e", (3,)), ("s", ())),
            {**_components("F", F), **_components("e", e), **cs},
            "d vec(L(F) - s R(e)) / d(vec F, e, s), one pair's rows of A(s), eq. (2), vec row-major",
        ),
        Family(
            "quadric_block_jacobian",
            quadric_block_jacobian(),
            (("P", (3, 4)), ("s", ())),
            {**_components("P", P), **cs},
            "d vec(L - s' R(P)) / d(vec P, s'), one camera's rows of B(s'), eq. (3), (4), vec row-major",
        ),
        Family(
            "conic_jacobian_from_intrinsics",
            conic_jacobian_from_intrinsics(),
            (("theta", (5,)),),
            _components("theta", t),
            "d vech(K K^T) / d theta, theta = (fx, fy, skew, u0, v0), K33 = 1",
        ),
    )
