"""Double-precision screening of the certified tier: rigorous condition-number bounds from a
float64 SVD, so that arb's eigenvalue enclosures are computed only where they decide something.

A matrix of the certified chain is known as a ball ``M in [Mc - Mr, Mc + Mr]`` (entrywise; the
arb chain of :mod:`selfcal.precise._chain`, section 3 of the paper). One float64 SVD
``Mc ~ U S V^T`` (U r x r, V c x c, both orthogonal only to rounding) gives bounds on every
singular value of every matrix in the ball:

* ``T = U^T M V`` is computed as ``fl(fl(U^T Mc) V)``; by Higham's bound on a computed dot
  product of length n, ``|fl(x^T y) - x^T y| <= gamma_n |x|^T |y|`` with
  ``gamma_n = n u / (1 - n u)`` (Accuracy and Stability of Numerical Algorithms, 2nd ed., eq.
  3.5; any summation order, with or without FMA), plus the ball's ``|U|^T Mr |V|``, every
  entry of T is known to within ``E``.
* ``T = D + F`` with D the diagonal of the computed T (exact floats) and ``|F|`` bounded
  entrywise by the computed off-diagonal plus E: Weyl's inequality for singular values gives
  ``|sigma_k(T) - sigma_k(D)| <= ||F||_2 <= ||F||_F`` (Horn and Johnson, Topics in Matrix
  Analysis, thm. 3.3.16).
* With ``||U^T U - I||_2 <= alpha_U`` (its computed value plus its own rounding bound), the
  singular values of U lie in ``[sqrt(1 - alpha_U), sqrt(1 + alpha_U)]``, and
  ``sigma_k(U^T M V) / sigma_k(M)`` lies between the products of the extreme singular values
  of U and V (``sigma_k(A B) <= sigma_k(A) ||B||_2``, Horn and Johnson, thm. 3.3.16(d), used
  both ways: B and its inverse).

Every bound is itself evaluated in float64 on non-negative terms and then widened by
:data:`BOUND_WIDENING` (far more than its own rounding) and :data:`UNDERFLOW_FLOOR`, so the
intervals are rigorous. Their relative width is about ``u sqrt(r c) kappa``: wide for an
ill-conditioned matrix, where arb is still asked (:func:`selfcal.precise.confirm_monte_carlo`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._linalg import check_kind
from selfcal.precise._arb import ConditionEnclosure

__all__ = [
    "SCREEN_PREC",
    "ball_bounds",
    "singular_value_bounds",
    "screened_condition_bounds",
]

#: The unit roundoff of float64, 2^-53.
UNIT_ROUNDOFF = 2.0**-53
#: The ``prec`` recorded for an interval that the float64 screen decided (bits of float64).
SCREEN_PREC = 53
#: Factor applied to every computed bound: a bound of non-negative terms evaluated in float64
#: through k operations is at least (1 - gamma_k) times the exact one, and k stays below a few
#: hundred here (gamma_k < 1e-13), so doubling it is rigorous with room to spare.
BOUND_WIDENING = 2.0
#: Absolute term added to every entry's error bound: a product that underflows loses at most
#: half the smallest subnormal, 2^-1075, and an entry of T passes through at most (r + 1)(c + 1)
#: products; 2^-1000 covers any size that fits in memory.
UNDERFLOW_FLOOR = 2.0**-1000
#: Relative widening of a quotient or square root of bounds (each float64 operation rounds by
#: at most one unit roundoff; a handful of them follow each other).
OUTWARD = 16 * UNIT_ROUNDOFF


def _gamma(n: int) -> float:
    """Higham's gamma_n = n u / (1 - n u)."""
    return n * UNIT_ROUNDOFF / (1 - n * UNIT_ROUNDOFF)


#: A matrix whose largest entry is outside [2^-480, 2^480] is scaled by it before its entries
#: are squared (their squares would underflow, and the norm would lose them, or overflow);
#: inside, the squares and their sum stay normal numbers and the entries are used as they are.
SQUARE_RANGE = (2.0**-480, 2.0**480)


def _frobenius_up(X: NDArray[np.float64]) -> NDArray[np.float64]:
    """An upper bound of the Frobenius norm over the last two axes of non-negative X.

    Where the largest entry s of a matrix is outside :data:`SQUARE_RANGE`, ``s ||X / s||``:
    the quotients carry a relative rounding of u each (one that underflows loses less than
    2^-1074 of s, against the largest term 1), inside the widening."""
    s = np.max(X, axis=(-2, -1)) if X.size else np.zeros(X.shape[:-2])
    outside = (s > 0) & ((s < SQUARE_RANGE[0]) | (s > SQUARE_RANGE[1]))
    scale = np.where(outside & np.isfinite(s), s, 1.0)
    Y = X / scale[..., None, None]
    with np.errstate(over="ignore"):
        return BOUND_WIDENING * np.sqrt(np.sum(Y * Y, axis=(-2, -1))) * scale + UNDERFLOW_FLOOR


def ball_bounds(M: NDArray[Any]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Midpoints and radii (float64) of an object array of python-flint ``arb`` balls (..., r, c).

    ``Mc`` is the ball's midpoint rounded to float64 and ``Mr`` an upper bound of the distance
    from it to every point of the ball (its outward-rounded ends, taken from ``Mc``), so
    ``|x - Mc| <= Mr`` for every x in the ball. A ball with an infinite or NaN end gives
    ``Mr = inf``.
    """
    M = np.asarray(M, dtype=object)
    mid = np.frompyfunc(lambda b: float(b.mid()), 1, 1)(M).astype(np.float64)
    lo = np.frompyfunc(lambda b: float(b.lower()), 1, 1)(M).astype(np.float64)
    hi = np.frompyfunc(lambda b: float(b.upper()), 1, 1)(M).astype(np.float64)
    # float(arb) rounds to nearest: one step outward makes the ends enclose the ball
    lo, hi = np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)
    with np.errstate(invalid="ignore", over="ignore"):
        rad = np.nextafter(np.maximum(hi - mid, mid - lo), np.inf)
    rad = np.where(np.isfinite(rad) & np.isfinite(mid), rad, np.inf)
    return np.where(np.isfinite(mid), mid, 0.0), rad


def _orthogonality_defect(Q: NDArray[np.float64]) -> NDArray[np.float64]:
    """An upper bound of ``||Q^T Q - I||_2`` for square Q (..., n, n)."""
    n = Q.shape[-1]
    G = np.swapaxes(Q, -1, -2) @ Q
    G[..., np.arange(n), np.arange(n)] -= 1.0  # exact: the diagonal is within [1/2, 2]
    A = np.abs(Q)
    err = _gamma(n) * (np.swapaxes(A, -1, -2) @ A)
    return _frobenius_up(np.abs(G)) + _frobenius_up(err)


def singular_value_bounds(
    Mc: NDArray[np.float64], Mr: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rigorous bounds of the singular values of every matrix in ``Mc +- Mr`` (module docstring).

    Parameters
    ----------
    Mc, Mr : ndarray of float64, shape (..., r, c)
        Midpoints and radii (``Mr >= 0``; ``inf`` for an unknown entry).

    Returns
    -------
    lower, upper : ndarray of float64, shape (..., c)
        Descending: the k-th largest singular value lies in ``[lower[k], upper[k]]``; for
        ``k >= r`` (more columns than rows) it is exactly 0. Where a radius is infinite, or the
        computed U or V are too far from orthogonal for the bound (never seen), ``[0, inf]``.
    """
    Mc = np.asarray(Mc, dtype=np.float64)
    Mr = np.asarray(Mr, dtype=np.float64)
    r, c = Mc.shape[-2:]
    k = min(r, c)
    U, _, Vt = np.linalg.svd(Mc, full_matrices=True)
    V = np.swapaxes(Vt, -1, -2)
    X = np.swapaxes(U, -1, -2) @ Mc
    T = X @ V
    aU, aV, aMc = np.abs(U), np.abs(V), np.abs(Mc)
    with np.errstate(invalid="ignore", over="ignore"):
        E = (
            _gamma(c) * (np.abs(X) @ aV)
            + _gamma(r) * ((np.swapaxes(aU, -1, -2) @ aMc) @ aV)
            + (np.swapaxes(aU, -1, -2) @ Mr) @ aV
        )
        E = BOUND_WIDENING * E + UNDERFLOW_FLOOR
        diag = np.abs(T[..., np.arange(k), np.arange(k)])
        F = np.abs(T) + E
        F[..., np.arange(k), np.arange(k)] = E[..., np.arange(k), np.arange(k)]
        phi = _frobenius_up(F)
    alpha_U, alpha_V = _orthogonality_defect(U), _orthogonality_defect(V)
    usable = np.isfinite(phi) & (alpha_U < 0.5) & (alpha_V < 0.5)
    order = np.argsort(-diag, axis=-1, kind="stable")
    d = np.take_along_axis(diag, order, axis=-1)
    shrink = np.sqrt((1 + alpha_U) * (1 + alpha_V))[..., None] * (1 + OUTWARD)
    grow = (1 + OUTWARD) / np.sqrt((1 - np.minimum(alpha_U, 0.5)) * (1 - np.minimum(alpha_V, 0.5)))
    with np.errstate(invalid="ignore", over="ignore"):
        lower = np.maximum(d - phi[..., None], 0.0) / shrink * (1 - OUTWARD)
        upper = (d + phi[..., None]) * grow[..., None]
    lower = np.where(usable[..., None], lower, 0.0)
    upper = np.where(usable[..., None], upper, np.inf)
    if k < c:
        pad = np.zeros(Mc.shape[:-2] + (c - k,))
        lower, upper = np.concatenate([lower, pad], -1), np.concatenate([upper, pad], -1)
    return lower, upper


def _kind_indices(kind: str, cols: int, fixed: int | None) -> tuple[int | None, int]:
    """(removed column, index among the descending singular values of the kind's sigma)."""
    if kind == "plain":
        return None, cols - 1
    if kind == "effective":
        return None, cols - 2
    return fixed, cols - 2


def _quotient_bounds(
    lower: NDArray[np.float64], upper: NDArray[np.float64], k: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bounds of ``sigma_0 / sigma_k`` from the singular-value bounds (..., c): a condition
    number is >= 1; a lower end beyond float64's range is the largest float (never inf), an
    upper end with ``sigma_k`` possibly 0 is inf, and exactly 0 gives ``[inf, inf]``."""
    biggest = np.finfo(np.float64).max
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lo = np.minimum(lower[..., 0] / upper[..., k] * (1 - OUTWARD), biggest)
        hi = upper[..., 0] / lower[..., k] * (1 + OUTWARD)
    lo = np.maximum(np.where(np.isnan(lo), 1.0, lo), 1.0)
    hi = np.where(lower[..., k] > 0, hi, np.inf)
    zero = upper[..., k] == 0
    return np.where(zero, np.inf, lo), np.where(zero, np.inf, hi)


def screened_condition_bounds(
    Mc: NDArray[np.float64],
    Mr: NDArray[np.float64],
    kinds: Sequence[str],
    fixed: int | None = None,
) -> dict[str, Any]:
    """Rigorous float64 intervals of several kinds of condition number of every matrix in the
    balls ``Mc +- Mr`` (..., r, c), as :func:`selfcal.precise.condition_enclosures` encloses
    them with arb (same kinds, same removed column for ``dehomogenised``).

    Returns
    -------
    dict
        kind -> :class:`ConditionEnclosure` (prec :data:`SCREEN_PREC`), and
        ``"_plain_sigma_min_lower"``: the lower bound of the smallest singular value (...),
        which a caller at exact scales checks to be 0.
    """
    cols = Mc.shape[-1]
    cache: dict[int | None, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
    out: dict[str, Any] = {}
    batch = Mc.shape[:-2]
    for kind in kinds:
        column = check_kind(kind, fixed if kind == "dehomogenised" else None, Mc.shape)
        removed, k = _kind_indices(kind, cols, column)
        if removed not in cache:
            cache[removed] = singular_value_bounds(
                Mc if removed is None else np.delete(Mc, removed, axis=-1),
                Mr if removed is None else np.delete(Mr, removed, axis=-1),
            )
        lower, upper = cache[removed]
        lo, hi = _quotient_bounds(lower, upper, k)
        out[kind] = ConditionEnclosure(lo, hi, np.full(batch, SCREEN_PREC, dtype=np.int64))
        if kind == "plain":
            out["_plain_sigma_min_lower"] = lower[..., k]
    return out
