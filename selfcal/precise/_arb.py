"""Certified enclosures (python-flint arb): condition numbers of section 3 as guaranteed intervals.

The singular values come from certified eigenvalue enclosures of ``M^T M`` (``acb_mat.eig``,
:func:`gram_eigenvalue_enclosures`), so a condition number is returned as an interval that
contains the exact one (:class:`ConditionEnclosure`, :func:`condition_enclosures`).
Precision is raised until the enclosure is tight. Two condition numbers are *certified* to
be ordered when their intervals do not overlap (:func:`certify_order`);
:func:`summary_enclosure` bounds the mean or spread of a batch of intervals. It costs about
1 ms per matrix (all three kinds), 5 to 10 times less than mpmath's ``svd_r`` alone at 50
digits (``bench/precision.py``), so the audit confirms every comparison of claims C1-C4
with it. The chain of section 3 that feeds these enclosures in ball arithmetic is
:mod:`selfcal.precise._certified`.

An enclosure whose singular value cannot be told from 0 is unbounded above (``upper = +inf``),
never a guess; the certified chain reports the plain condition number of A(s) and B(1) at exact
scales, +inf exactly, as ``[inf, inf]``, and such comparisons as undecided.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import flint
import numpy as np
from numpy.typing import NDArray

from selfcal._linalg import FIXED_COLUMN, check_kind
from selfcal._validation import as_array
from selfcal.precise._chain import (
    KINDS,
    _arb_precision,
    _json_floats,
    _names,
    _precisions,
)

__all__ = [
    "CERTIFY_PREC",
    "CERTIFY_MAX_PREC",
    "CERTIFY_RTOL",
    "ConditionEnclosure",
    "gram_eigenvalue_enclosures",
    "condition_enclosure",
    "condition_enclosures",
    "certify_order",
    "summary_enclosure",
]

#: Starting precision of the certified tier, in bits. At 128 bits an effective condition
#: number up to 1e12 still gets an enclosure of relative width below CERTIFY_RTOL at the first
#: attempt (eigenvalue radius ~ 2^-128 |M|^2 against sigma^2 >= 1e-24 |M|^2), which covers
#: nearly every trial of the paper's setting; harder trials are redone at a higher precision.
#: It is also the fastest start: at 64 or 96 bits flint's eigensolver needs more work and most
#: enclosures are not tight (measured on B: 3.1 ms at 64 bits, 1.7 at 96, 0.9 at 128).
CERTIFY_PREC = 128
#: Largest precision the certified tier raises to, in bits: 8 x CERTIFY_PREC resolves
#: condition numbers up to ~1e150; beyond, or for an exactly singular matrix, the upper bound
#: stays +inf (an honest "unbounded"), never a guess.
CERTIFY_MAX_PREC = 1024
#: Relative width ``(upper - lower) / lower`` at which a finite enclosure counts as tight and
#: its precision stops rising: 2^-40 (~1e-12) resolves every ordering of two condition
#: numbers that differ in their 12th digit, while staying ~2^9 above the few-ulp widening of
#: the bounds (the intervals are returned as outward-rounded float64 pairs, ~5 ulps wide).
CERTIFY_RTOL = 2.0**-40

#: Bits the eigenvalue enclosures of flint lose beyond the ratio of the eigenvalues and the
#: target width (the radius of an eigenvalue ball is a modest multiple of 2^-prec |M^T M|):
#: added to the estimate of the precision a condition number needs.
GUARD_BITS = 32

_check_kind = check_kind


# --------------------------------------------------------------------------------------------
# eigenvalue enclosures of M^T M and condition-number intervals
# --------------------------------------------------------------------------------------------


def _down(x: Any) -> Any:
    return np.nextafter(x, -np.inf)


def _up(x: Any) -> Any:
    return np.nextafter(x, np.inf)


def _float_down(x: Any) -> float:
    """The largest float64 <= the exact arb ``x`` (float() rounds to nearest: step down only
    when it went up, so exact values such as 0 stay exact)."""
    f = float(x)
    return f if flint.arb(f) <= x else float(np.nextafter(f, -np.inf))


def _float_up(x: Any) -> float:
    """The smallest float64 >= the exact arb ``x``."""
    f = float(x)
    return f if flint.arb(f) >= x else float(np.nextafter(f, np.inf))


def _arb_rows(M: NDArray[Any]) -> list[list[Any]]:
    if M.dtype == object:
        return [
            [v if isinstance(v, flint.arb) else flint.arb(v) for v in row] for row in M.tolist()
        ]
    return M.tolist()


def _eigen_bounds(
    M: NDArray[Any], last: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Outward-rounded bounds (lower, upper), each sorted ascending, of the eigenvalues of
    ``M^T M`` for one matrix (r, c), at the current ``flint.ctx.prec``.

    ``acb_mat.eig(multiple=True)`` returns c balls, certified for every matrix in the input
    ball, that are pairwise disjoint or identical, a group of k identical balls holding
    exactly k eigenvalues (with multiplicity): so the eigenvalues can be matched one to one
    with the balls. The true eigenvalues are real (M^T M is symmetric), so each lies in the
    real part of its ball; and the k-th smallest of c numbers matched to c intervals is at
    least the k-th smallest lower end and at most the k-th smallest upper end. The ends are
    rounded outward to float64 (down for lower ends, up for upper ends; exact ends, 0 say, stay
    exact), which is monotone, so sorting them keeps these order statistics. Eigenvalues of
    M^T M are >= 0.

    When flint cannot enclose them at this precision: None, or with ``last`` the bounds that
    hold for every positive semidefinite matrix (every eigenvalue in [0, trace], the largest
    at least the largest diagonal entry), so a caller never has to report NaN.
    """
    A = flint.arb_mat(_arb_rows(M))
    G = A.transpose() * A
    E = flint.acb_mat(G).eig(nonstop=True, multiple=True)
    lower = np.empty(len(E))
    upper = np.empty(len(E))
    for i, e in enumerate(E):
        re = e.real
        if not re.is_finite():
            if not last:
                return None
            cols = G.ncols()
            trace = sum((G[j, j] for j in range(cols)), flint.arb(0))
            diagonal = max(float(G[j, j].lower()) for j in range(cols))
            lower, upper = np.zeros(cols), np.full(cols, _float_up(trace.upper()))
            lower[-1] = max(0.0, float(_down(diagonal)))
            return lower, upper
        lower[i] = _float_down(re.lower())
        upper[i] = _float_up(re.upper())
    return np.maximum(np.sort(lower), 0.0), np.sort(upper)


def gram_eigenvalue_enclosures(
    M: Any, *, prec: int = CERTIFY_PREC, max_prec: int = CERTIFY_MAX_PREC
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Certified enclosures of the eigenvalues of ``M^T M`` (the squared singular values).

    Parameters
    ----------
    M : array_like, shape (..., r, c)
        float64 matrices (values exact), or object arrays of mpmath numbers (exact) or of
        python-flint ``arb`` balls (the enclosures then hold for every matrix in the balls).
    prec, max_prec : int
        Starting and largest working precision in bits; the precision of a matrix is doubled
        until flint encloses all c eigenvalues.

    Returns
    -------
    lower, upper : ndarray of float64, shape (..., c)
        Ascending: the k-th smallest eigenvalue of ``M^T M`` lies in ``[lower[k], upper[k]]``
        (so the k-th largest singular value in ``sqrt`` of the mirrored entries). Where flint
        cannot enclose them by ``max_prec``, the bounds valid for every positive semidefinite
        matrix (``[0, trace]``): wide, never NaN.
    prec : ndarray of int64, shape (...)
        Bits of the last attempt on each matrix.
    """
    prec, max_prec = _precisions(prec, max_prec)
    M = as_array(M, "M", (None, None))
    batch, cols = M.shape[:-2], M.shape[-1]
    lower = np.full(batch + (cols,), np.nan)
    upper = np.full(batch + (cols,), np.nan)
    used = np.full(batch, -1, dtype=np.int64)
    for index in np.ndindex(*batch):
        p = prec
        while p <= max_prec:
            with _arb_precision(p):
                bounds = _eigen_bounds(M[index], last=2 * p > max_prec)
            used[index] = p
            if bounds is not None:
                lower[index], upper[index] = bounds
                break
            p *= 2
    return lower, upper, used


@dataclass(frozen=True)
class ConditionEnclosure:
    """Certified intervals ``[lower, upper]`` that contain the exact condition numbers.

    Attributes
    ----------
    lower, upper : ndarray of float64, shape (...)
        Rigorous, outward-rounded bounds; ``upper = +inf`` when the relevant singular value
        could not be told from 0 (an exact null vector, or a matrix too close to singular for
        ``max_prec``), ``lower = upper = +inf`` when it is 0 by theorem (the plain condition
        number at exact scales, see :func:`monte_carlo_certified`). Never NaN for matrices
        (see :func:`gram_eigenvalue_enclosures`).
    prec : ndarray of int64, shape (...)
        Working precision (bits) of the last attempt on each entry.
    """

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    prec: NDArray[np.int64]

    @property
    def midpoint(self) -> NDArray[np.float64]:
        """``(lower + upper) / 2`` where finite, ``+inf`` where the enclosure is unbounded."""
        with np.errstate(invalid="ignore", over="ignore"):
            mid = self.lower / 2 + self.upper / 2
        return np.where(np.isfinite(self.upper), mid, np.inf)

    @property
    def relative_width(self) -> NDArray[np.float64]:
        """``(upper - lower) / lower`` (0 for ``[inf, inf]``, inf when unbounded above)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            width = (self.upper - self.lower) / self.lower
        return np.where(np.isinf(self.lower), 0.0, np.where(np.isinf(self.upper), np.inf, width))

    def contains(self, values: Any) -> NDArray[np.bool_]:
        """Whether each value (float64 or mpmath numbers, shape (...)) lies in its interval."""
        v = np.asarray(np.frompyfunc(float, 1, 1)(np.asarray(values)), dtype=np.float64)
        return (self.lower <= v) & (v <= self.upper)

    def __getitem__(self, index: Any) -> ConditionEnclosure:
        return ConditionEnclosure(self.lower[index], self.upper[index], self.prec[index])

    def to_json(self) -> dict[str, Any]:
        """Lists of floats; ``+inf`` is written as the string ``"inf"`` (JSON has no infinity)."""
        return {
            "lower": _json_floats(self.lower),
            "upper": _json_floats(self.upper),
            "prec": self.prec.tolist(),
        }


def _cond_bounds(
    lower: NDArray[np.float64], upper: NDArray[np.float64], top: int, k: int
) -> tuple[float, float]:
    """Rigorous bounds of ``sqrt(lambda_top / lambda_k)`` from the eigenvalue bounds (c,) of
    one matrix. In arb, not float64: the quotient of a huge and a tiny eigenvalue can exceed
    float64's range, and an overflow to inf would be a false lower bound."""
    num_lo, num_hi, den_lo, den_hi = lower[top], upper[top], lower[k], upper[k]
    if den_hi == 0:
        # lambda_k is exactly 0: sigma_k = 0 and the condition number is +inf (as
        # selfcal.condition_number reports it), also for the zero matrix
        return np.inf, np.inf
    lo = (flint.arb(num_lo) / flint.arb(den_hi)).sqrt().lower()
    # a condition number is >= 1; a float64 beyond range rounds down to the largest float
    low = max(1.0, float(_down(float(lo))))
    if den_lo <= 0:
        return low, np.inf
    hi = (flint.arb(num_hi) / flint.arb(den_lo)).sqrt().upper()
    return low, float(_up(float(hi)))


def _kind_columns(kind: str, cols: int, fixed: int | None) -> tuple[int | None, int, int]:
    """(removed column, index of lambda_max, index of the lambda of the kind), ascending order."""
    if kind == "plain":
        return None, cols - 1, 0
    if kind == "effective":
        return None, cols - 1, 1
    column = FIXED_COLUMN if fixed is None else fixed
    return column, cols - 2, 0


def _tight(lo: float, hi: float, rtol: float) -> bool:
    """Finite with relative width <= rtol, or exactly +inf (nothing left to resolve)."""
    return bool(lo == hi or (math.isfinite(hi) and hi - lo <= rtol * lo))


def _needed_bits(
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]], top: int, k: int, rtol: float
) -> int:
    """Bits an enclosure of lambda_k of relative width rtol needs: its radius is about
    2^-prec lambda_max, so prec >= log2(lambda_max / lambda_k) + log2(1 / rtol) + guard. The
    upper end of lambda_k stands in for it (a lower estimate of the bits: never too many)."""
    lam_max, lam_k = bounds[1][top], bounds[1][k]
    if not (lam_k > 0 and math.isfinite(lam_max)):
        return 0
    return math.ceil(math.log2(lam_max) - math.log2(lam_k) + math.log2(1 / rtol)) + GUARD_BITS


def _next_prec(p: int, wanted: int, max_prec: int) -> int:
    """Raise the precision at least 1.25-fold, to ``wanted`` if more, capped at ``max_prec``."""
    return min(max_prec, max(wanted, p + max(p // 4, 32)))


def _enclose(
    M: NDArray[Any],
    kinds: Sequence[str],
    columns: Mapping[str, int | None],
    p: int,
    last: bool,
    rtol: float,
) -> dict[str, tuple[float, float, bool, int]]:
    """One attempt at precision ``p`` (set by the caller) on one matrix (r, c): kind ->
    (lower, upper, tight, bits wanted next). One eigen-enclosure of M^T M serves plain and
    effective, one of the reduced matrix serves dehomogenised."""
    cols = M.shape[-1]
    cache: dict[int | None, Any] = {}
    out: dict[str, tuple[float, float, bool, int]] = {}
    for kind in kinds:
        removed, top, k = _kind_columns(kind, cols, columns.get(kind))
        if removed not in cache:
            cache[removed] = _eigen_bounds(
                M if removed is None else np.delete(M, removed, axis=-1), last
            )
        bounds = cache[removed]
        if bounds is None:
            out[kind] = (np.nan, np.nan, False, 2 * p)
            continue
        lo, hi = _cond_bounds(bounds[0], bounds[1], top, k)
        out[kind] = (lo, hi, _tight(lo, hi, rtol), _needed_bits(bounds, top, k, rtol))
        if kind == "plain":
            out["_plain_lambda_min_lower"] = (float(bounds[0][0]), 0.0, False, 0)
    return out


def condition_enclosures(
    M: Any,
    kinds: Sequence[str] = KINDS,
    *,
    fixed: int | None = None,
    prec: int = CERTIFY_PREC,
    max_prec: int = CERTIFY_MAX_PREC,
    rtol: float = CERTIFY_RTOL,
) -> dict[str, ConditionEnclosure]:
    """Certified condition-number intervals of given matrices (..., r, c), several kinds.

    Each matrix's precision is raised from ``prec`` (at least 1.25-fold, or straight to the
    estimate of the bits its eigenvalue ratio needs) until its interval is finite with
    relative width at most ``rtol``, or ``max_prec`` is reached (the interval is then what that
    precision gives: still rigorous, maybe wide or unbounded above). For ``M`` float64 or
    mpmath the intervals hold for the matrix with exactly those entries; for ``arb`` balls,
    for every matrix in the balls.

    Returns
    -------
    dict
        kind -> :class:`ConditionEnclosure` of shape (...).
    """
    prec, max_prec = _precisions(prec, max_prec)
    kinds = _names(kinds, "kinds", KINDS)
    M = as_array(M, "M", (None, None))
    columns = {
        kind: _check_kind(kind, fixed if kind == "dehomogenised" else None, M.shape)
        for kind in kinds
    }
    batch = M.shape[:-2]
    out = {
        kind: ConditionEnclosure(
            np.full(batch, np.nan), np.full(batch, np.nan), np.full(batch, -1, dtype=np.int64)
        )
        for kind in kinds
    }
    for index in np.ndindex(*batch):
        todo, p = list(kinds), prec
        while todo:
            with _arb_precision(p):
                found = _enclose(M[index], todo, columns, p, p >= max_prec, rtol)
            wanted = 0
            for kind in list(todo):
                lo, hi, tight, bits = found[kind]
                enc = out[kind]
                enc.lower[index], enc.upper[index], enc.prec[index] = lo, hi, p
                if tight:
                    todo.remove(kind)
                wanted = max(wanted, bits)
            if p >= max_prec:
                break
            p = _next_prec(p, wanted, max_prec)
    return out


def condition_enclosure(
    M: Any,
    kind: str = "effective",
    *,
    fixed: int | None = None,
    prec: int = CERTIFY_PREC,
    max_prec: int = CERTIFY_MAX_PREC,
    rtol: float = CERTIFY_RTOL,
) -> ConditionEnclosure:
    """Certified interval of one kind of condition number of matrices (..., r, c).

    See :func:`condition_enclosures`; ``kind`` as :data:`selfcal.CONDITION_KINDS`.
    """
    return condition_enclosures(M, (kind,), fixed=fixed, prec=prec, max_prec=max_prec, rtol=rtol)[
        kind
    ]


def certify_order(first: ConditionEnclosure, second: ConditionEnclosure) -> NDArray[np.int8]:
    """+1 where ``first`` is certainly larger, -1 where certainly smaller, 0 where the intervals
    overlap (not certified; also for two exact infinities, which are not ordered)."""
    larger = first.lower > second.upper
    smaller = first.upper < second.lower
    return np.where(larger, 1, np.where(smaller, -1, 0)).astype(np.int8)


# --------------------------------------------------------------------------------------------
# summaries of batches of intervals
# --------------------------------------------------------------------------------------------


Statistic = Literal["mean", "std"]


def _ball(lo: float, hi: float) -> Any:
    """An arb ball containing ``[lo, hi]`` (finite ends)."""
    return flint.arb(lo).union(flint.arb(hi))


def summary_enclosure(
    enclosure: ConditionEnclosure, statistic: Statistic = "mean"
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Certified bounds of a summary over the last axis (trials) of a batch of intervals.

    Parameters
    ----------
    enclosure : ConditionEnclosure, shape (..., trials)
        Per-trial intervals.
    statistic : {"mean", "std"}
        The mean, or the sample standard deviation (``ddof = 1``; the spread: the variance and
        any ``ddof`` order two samples of the same size the same way).

    Returns
    -------
    lower, upper : ndarray of float64, shape (...)
        Bounds valid for every choice of the per-trial values inside their intervals, from
        ball arithmetic on the intervals (the standard deviation's bounds are a little wider
        than the exact range, never narrower). An infinite upper end gives ``upper = inf``
        (and ``lower = 0`` for the standard deviation); NaN intervals give NaN.
    """
    if statistic not in ("mean", "std"):
        raise ValueError(f"statistic: expected 'mean' or 'std' but got {statistic!r}")
    if enclosure.lower.ndim < 1 or enclosure.lower.shape[-1] < 2:
        raise ValueError(
            f"enclosure: expected at least 2 trials on the last axis but got shape {enclosure.lower.shape}"
        )
    batch = enclosure.lower.shape[:-1]
    lower = np.full(batch, np.nan)
    upper = np.full(batch, np.nan)
    with _arb_precision(2 * CERTIFY_PREC):
        for index in np.ndindex(*batch):
            lo, hi = enclosure.lower[index], enclosure.upper[index]
            if np.isnan(lo).any() or np.isnan(hi).any():
                continue
            n = lo.size
            if statistic == "mean":
                # the mean is increasing in every value: its range is [mean(lo), mean(hi)]
                for ends, out, rounding in ((lo, lower, _down), (hi, upper, _up)):
                    if np.isinf(ends).any():
                        out[index] = np.inf
                    else:
                        total = sum((flint.arb(float(v)) for v in ends), flint.arb(0)) / n
                        edge = total.lower() if out is lower else total.upper()
                        out[index] = rounding(float(edge))
                continue
            if np.isinf(hi).any():
                lower[index], upper[index] = 0.0, np.inf
                continue
            x = [_ball(float(a), float(b)) for a, b in zip(lo, hi, strict=True)]
            m = sum(x, flint.arb(0)) / n
            # d * d, not d ** 2: arb's power of a ball reaching below 0 is NaN
            var = sum(((v - m) * (v - m) for v in x), flint.arb(0)) / (n - 1)
            # sqrt is increasing: the ends of sqrt(var) are the square roots of var's ends
            low = var.lower()
            lower[index] = max(0.0, _down(float(low.sqrt()))) if low > 0 else 0.0
            upper[index] = _up(float(var.upper().sqrt()))
    return lower, upper
