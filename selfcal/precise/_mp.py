"""High-precision tier (mpmath): the chain of section 3 at a chosen number of decimal digits.

Every operation is rounded to the working precision, exactly what the double run does at 53
bits: :func:`simulate_precise` and :func:`monte_carlo_precise` recompute the trials of
:func:`selfcal.simulate` / :func:`selfcal.monte_carlo` from their exact float64 draws;
:func:`singular_values_precise` (mpmath ``svd_r``) and :func:`condition_number_precise` take
given matrices. They answer which of the paper's double-precision condition numbers (claims
C1-C4, remark 3) survive at a higher precision.

mpmath's working precision is a process-wide setting: code that does its own object-array
arithmetic on mpmath numbers must run inside :func:`working_precision`, or the numbers are
rounded to the precision in force.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any, Literal

import mpmath
import numpy as np
from numpy.typing import NDArray

from selfcal._linalg import check_kind
from selfcal._simulate import Simulation
from selfcal._validation import as_array
from selfcal.precise._arb import CERTIFY_RTOL, GUARD_BITS, condition_enclosures
from selfcal.precise._chain import (
    _LOCK,
    KINDS,
    METHODS,
    _digits,
    _inputs,
    _matrices,
    _names,
    _objects,
    _planned_run,
    _simulation,
)

__all__ = [
    "DEFAULT_DIGITS",
    "working_precision",
    "singular_values_precise",
    "condition_number_precise",
    "condition_numbers_precise",
    "simulate_precise",
    "monte_carlo_precise",
]

#: Default working precision of the high-precision tier, in decimal digits.
DEFAULT_DIGITS = 50


@contextmanager
def working_precision(digits: int) -> Iterator[None]:
    """Run the enclosed mpmath arithmetic at ``digits`` decimal digits (then restore).

    Object arrays of ``mpmath.mpf`` compute with mpmath's process-wide precision, so any
    arithmetic on the high-precision tier's arrays (``kruppa_matrix(sim.F, ...)`` on
    :func:`simulate_precise`'s output, say) belongs inside this block. Re-entrant and guarded
    by the module's lock.
    """
    digits = _digits(digits)
    with _LOCK, mpmath.workdps(digits):
        yield


# --------------------------------------------------------------------------------------------
# singular values and condition numbers of given matrices
# --------------------------------------------------------------------------------------------


def _mpmath_matrices(M: Any) -> NDArray[Any]:
    """Matrices (..., r, c) as an object array of mpf (float64 entries exact); inside context."""
    array = np.asarray(M)
    if array.dtype != object:
        return _objects(as_array(array, "M", (None, None), allow_object=False), "mpmath")
    array = as_array(array, "M", (None, None))
    bad = [v for v in array.flat if not isinstance(v, mpmath.mpf | int | float)]
    if bad:
        raise ValueError(
            "M: expected float64 values or mpmath numbers but got an object array holding"
            f" {type(bad[0]).__name__}"
        )
    return np.asarray(np.frompyfunc(mpmath.mpf, 1, 1)(array), dtype=object)


_check_kind = check_kind


def _svd_mpmath(M: NDArray[Any]) -> NDArray[Any]:
    batch, (rows, cols) = M.shape[:-2], M.shape[-2:]
    out = np.empty(batch + (min(rows, cols),), dtype=object)
    for index in np.ndindex(*batch):
        values = mpmath.svd_r(mpmath.matrix(M[index].tolist()), compute_uv=False)
        out[index] = sorted((values[i] for i in range(values.rows)), reverse=True)
    return out


def singular_values_precise(M: Any, digits: int = DEFAULT_DIGITS) -> NDArray[Any]:
    """Singular values (..., min(r, c)), descending, by mpmath's ``svd_r`` at ``digits`` digits.

    Parameters
    ----------
    M : array_like, shape (..., r, c)
        float64 matrices, their values taken as exact, or object arrays of mpmath numbers.
    digits : int >= 16
        Working precision in decimal digits.

    Returns
    -------
    ndarray of object (``mpmath.mpf``), shape (..., min(r, c))
        Each accurate to about ``digits`` digits relative to ``sigma_1`` (a backward-stable
        SVD at that precision).
    """
    digits = _digits(digits)
    with working_precision(digits):
        return _svd_mpmath(_mpmath_matrices(M))


def _ratio_mp(num: Any, den: Any) -> Any:
    return mpmath.inf if den == 0 else num / den


_RATIO_MP = np.frompyfunc(_ratio_mp, 2, 1)


def condition_numbers_precise(
    M: Any,
    digits: int = DEFAULT_DIGITS,
    kinds: Sequence[str] = KINDS,
    *,
    fixed: int | None = None,
) -> dict[str, NDArray[Any]]:
    """Several kinds of condition number of matrices (..., r, c) at ``digits`` digits (mpmath).

    One ``svd_r`` per matrix serves ``"plain"`` and ``"effective"``; ``"dehomogenised"`` takes
    a second one of ``M`` without column ``fixed`` (see :func:`selfcal.condition_number`).

    Returns
    -------
    dict
        kind -> object array (...) of ``mpmath.mpf`` (``mpmath.inf`` where the relevant
        singular value is exactly 0).
    """
    digits = _digits(digits)
    kinds = _names(kinds, "kinds", KINDS)
    out: dict[str, NDArray[Any]] = {}
    with working_precision(digits):
        Mo = _mpmath_matrices(M)
        cols = Mo.shape[-1]
        columns = {
            kind: _check_kind(kind, fixed if kind == "dehomogenised" else None, Mo.shape)
            for kind in kinds
        }
        if "plain" in kinds or "effective" in kinds:
            sv = _svd_mpmath(Mo)
            if "plain" in kinds:
                out["plain"] = np.asarray(_RATIO_MP(sv[..., 0], sv[..., -1]), dtype=object)
            if "effective" in kinds:
                out["effective"] = np.asarray(
                    _RATIO_MP(sv[..., 0], sv[..., cols - 2]), dtype=object
                )
        if "dehomogenised" in kinds:
            removed = columns["dehomogenised"]
            assert removed is not None  # _check_kind returns the column for this kind
            sv = _svd_mpmath(np.delete(Mo, removed, axis=-1))
            out["dehomogenised"] = np.asarray(_RATIO_MP(sv[..., 0], sv[..., -1]), dtype=object)
    return {kind: out[kind] for kind in kinds}


def condition_number_precise(
    M: Any, kind: str = "plain", digits: int = DEFAULT_DIGITS, *, fixed: int | None = None
) -> NDArray[Any]:
    """One kind of condition number (...) of matrices (..., r, c) at ``digits`` digits (mpmath).

    The high-precision counterpart of :func:`selfcal.condition_number`. ``M`` is float64 (its
    values taken as exact) or an object array of mpmath numbers; the result is an object array
    of ``mpmath.mpf``. See :data:`selfcal.CONDITION_KINDS` for the kinds.
    """
    _check_kind(kind, fixed, np.shape(M) if np.ndim(M) >= 2 else (0, 0))
    return condition_numbers_precise(M, digits, (kind,), fixed=fixed)[kind]


# --------------------------------------------------------------------------------------------
# the chain at high precision
# --------------------------------------------------------------------------------------------


def simulate_precise(
    n_images: int,
    trials: int,
    seed: int,
    *,
    digits: int = DEFAULT_DIGITS,
    experiment: str = "simulate",
    first_trial: int = 0,
    **motion: Any,
) -> Simulation:
    """:func:`selfcal.simulate`'s trials, recomputed at ``digits`` decimal digits (mpmath).

    The same seed, experiment and motion settings give the same draws (float64, from
    :mod:`selfcal._random`); they are taken as exact and the whole chain -- the axis norm, cos
    and sin of the rotation, F, e', s, H, P, s', Omega* -- is computed at the working precision.

    Parameters
    ----------
    n_images, trials, seed, experiment, first_trial
        As :func:`selfcal.simulate`.
    digits : int >= 16
        Working precision in decimal digits.
    **motion
        ``K``, ``a``, ``d``, ``angle_range``, ``translation_scale``, ``translation_law``,
        ``pairs`` of :func:`selfcal.simulate`.

    Returns
    -------
    Simulation
        Object arrays of ``mpmath.mpf``; ``settings`` adds ``"precision_digits"``. Arithmetic
        on them must run inside :func:`working_precision` (``digits``).
    """
    digits = _digits(digits)
    inputs = _inputs(n_images, trials, seed, experiment, first_trial, motion)
    with working_precision(digits):
        return _simulation(inputs, "mpmath", {**inputs.settings, "precision_digits": digits})


#: Decimal orders beyond ``digits`` by which the smallest singular value of a matrix built at
#: ``digits`` digits can fall below sigma_1 when it is 0 in exact arithmetic (its rounding
#: noise; measured: the exact condition numbers of the 30-, 50- and 100-digit matrices of the
#: paper's setting reach 10^(digits + 5.7)); one decade of margin.
ROUNDING_DECADES = 7


def _flint_bits(digits: int) -> int:
    """Starting precision for certified singular values of ``digits``-digit matrices: their
    Gram eigenvalues span 2 (digits + ROUNDING_DECADES) decades, plus the target width."""
    decades = 2 * (digits + ROUNDING_DECADES)
    return math.ceil(decades * math.log2(10) + math.log2(1 / CERTIFY_RTOL)) + GUARD_BITS


def monte_carlo_precise(
    n_images: int,
    trials: int,
    seed: int,
    *,
    digits: int = DEFAULT_DIGITS,
    experiment: str = "monte_carlo",
    scale_noise: float = 0.0,
    noise_law: str = "std",
    normalize: bool = True,
    kinds: Sequence[str] = ("plain", "effective"),
    methods: Sequence[str] = METHODS,
    first_trial: int = 0,
    singular: Literal["mpmath", "flint"] = "mpmath",
    **motion: Any,
) -> dict[str, Any]:
    """:func:`selfcal.monte_carlo`'s trials at ``digits`` decimal digits (mpmath chain).

    Same arguments and keys as :func:`selfcal.monte_carlo` (trial ``j`` is the same motion and
    the same scale noise), but the chain is recomputed from the exact float64 draws at the
    working precision.

    Parameters
    ----------
    singular : {"mpmath", "flint"}
        How the singular values of the ``digits``-digit matrices are taken: ``"mpmath"``,
        mpmath's ``svd_r`` at ``digits`` digits (the reference; about 18 ms per 3-image trial
        at 50 digits, see ``bench/precision.py``); ``"flint"``, the certified enclosures of
        :func:`condition_enclosures` of those same matrices, at a precision that resolves a
        singular value at their rounding level (10^-digits sigma_1, see
        :data:`ROUNDING_DECADES`), reported by their midpoints: the exact condition numbers
        of the ``digits``-digit matrices to about 12 significant digits, faster.

    Returns
    -------
    dict
        ``"{method}_{kind}"`` -> object array (trials,) of ``mpmath.mpf``, plus ``"seed"`` and
        ``"settings"`` (with ``"precision_digits"`` and ``"singular"``).
    """
    digits = _digits(digits)
    if singular not in ("mpmath", "flint"):
        raise ValueError(f"singular: expected 'mpmath' or 'flint' but got {singular!r}")
    plan, inputs = _planned_run(
        n_images, trials, seed, experiment, first_trial, scale_noise, noise_law, normalize,
        kinds, methods, motion,
    )
    out: dict[str, Any] = {}
    with working_precision(digits):
        mats = _matrices(plan, inputs, np.arange(plan.trials), "mpmath")
        for method, M in mats.items():
            if singular == "mpmath":
                values = condition_numbers_precise(M, digits, plan.kinds)
            else:
                found = condition_enclosures(
                    M, plan.kinds, prec=_flint_bits(digits), max_prec=4 * _flint_bits(digits)
                )
                values = {
                    kind: np.asarray(np.frompyfunc(mpmath.mpf, 1, 1)(enc.midpoint), dtype=object)
                    for kind, enc in found.items()
                }
            for kind, value in values.items():
                out[f"{method}_{kind}"] = value
    out["seed"] = plan.seed
    out["settings"] = {**plan.settings(), "precision_digits": digits, "singular": singular}
    return out
