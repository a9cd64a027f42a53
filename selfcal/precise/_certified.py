"""Certified tier (python-flint arb): the chain of section 3 in ball arithmetic.

Every number of the chain (motions, F, e', P, the scales, A(s), B(s'), row normalisation) is a
ball guaranteed to contain the exact value on the exact float64 draws (:func:`simulate_certified`),
and :func:`monte_carlo_certified` encloses the condition numbers of :func:`selfcal.monte_carlo`'s
trials in certified intervals (:mod:`selfcal.precise._arb`), redoing a trial, chain and all, at
a higher precision until its interval is tight.

At exact scales A(s) and B(1) have an exact null vector, so their plain condition number is
+inf exactly: the certified tier reports ``[inf, inf]`` (after checking that the enclosure of
the smallest eigenvalue contains 0) and such comparisons as undecided.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._simulate import Simulation
from selfcal.precise._arb import (
    CERTIFY_MAX_PREC,
    CERTIFY_PREC,
    CERTIFY_RTOL,
    ConditionEnclosure,
    _enclose,
    _next_prec,
)
from selfcal.precise._chain import (
    METHODS,
    _arb_precision,
    _bits,
    _inputs,
    _matrices,
    _Plan,
    _planned_run,
    _precisions,
    _simulation,
)
from selfcal.precise._screen import ball_bounds, screened_condition_bounds

__all__ = [
    "simulate_certified",
    "monte_carlo_certified",
    "monte_carlo_screened",
]


def monte_carlo_certified(
    n_images: int,
    trials: int,
    seed: int,
    *,
    experiment: str = "monte_carlo",
    scale_noise: float = 0.0,
    noise_law: str = "std",
    normalize: bool = True,
    kinds: Sequence[str] = ("plain", "effective"),
    methods: Sequence[str] = METHODS,
    first_trial: int = 0,
    prec: int = CERTIFY_PREC,
    max_prec: int = CERTIFY_MAX_PREC,
    rtol: float = CERTIFY_RTOL,
    only: Sequence[int] | NDArray[np.integer[Any]] | None = None,
    **motion: Any,
) -> dict[str, Any]:
    """Certified intervals of :func:`selfcal.monte_carlo`'s condition numbers, same trials.

    Same arguments and keys as :func:`selfcal.monte_carlo`. The whole chain runs in arb ball
    arithmetic on the exact float64 draws, so each interval contains the exact condition
    number of that trial's matrix (the one the double run approximates). Trials whose
    interval is not yet finite and tight (relative width ``rtol``) are recomputed, chain and
    all, at a higher precision (at least 1.25-fold, or the estimate of the bits their
    eigenvalue ratio needs), up to ``max_prec`` bits.

    With exact scales (``scale_noise == 0``) A(s) and B(1) have the exact null vectors
    vech(K K^T) and vech(Omega*) (the exact tier proves it, :mod:`selfcal.exact._rational`), so the
    smallest singular value is 0 and the plain condition number is +inf: its interval is
    ``[inf, inf]``, after checking that the certified enclosure of that eigenvalue contains 0
    (a ``RuntimeError`` if not, which would mean the chain is wrong).

    ``only`` (trial offsets into the run) encloses just those trials; the others are left NaN
    with ``prec`` -1 (a caller that decided them otherwise, :func:`monte_carlo_screened`).

    Returns
    -------
    dict
        ``"{method}_{kind}"`` -> :class:`ConditionEnclosure` (trials,), plus ``"seed"`` and
        ``"settings"`` (with ``"certified": True`` and the precision bounds).
    """
    prec, max_prec = _precisions(prec, max_prec)
    plan, inputs = _planned_run(
        n_images, trials, seed, experiment, first_trial, scale_noise, noise_law, normalize,
        kinds, methods, motion,
    )
    keys = [(m, k) for m in plan.methods for k in plan.kinds]
    out_lo = {key: np.full(plan.trials, np.nan) for key in keys}
    out_hi = {key: np.full(plan.trials, np.nan) for key in keys}
    out_p = {key: np.full(plan.trials, -1, dtype=np.int64) for key in keys}
    wanted_trials = np.ones(plan.trials, dtype=bool)
    if only is not None:
        index = np.asarray(only, dtype=np.int64).ravel()
        if index.size and (index.min() < 0 or index.max() >= plan.trials):
            raise ValueError(
                f"only: expected trial offsets in [0, {plan.trials}) but got {index.tolist()}"
            )
        wanted_trials = np.zeros(plan.trials, dtype=bool)
        wanted_trials[index] = True
    pending = {key: wanted_trials.copy() for key in keys}
    exact_scales = plan.scale_noise == 0
    p = prec
    while any(v.any() for v in pending.values()):
        todo = np.flatnonzero(np.logical_or.reduce([pending[key] for key in keys]))
        last = p >= max_prec
        wanted = 0
        with _arb_precision(p):
            mats = _matrices(plan, inputs, todo, "arb")
            for method in plan.methods:
                for row, trial in enumerate(todo):
                    kinds_here = [k for k in plan.kinds if pending[(method, k)][trial]]
                    if not kinds_here:
                        continue
                    found = _enclose(mats[method][row], kinds_here, {}, p, last, rtol)
                    for kind in kinds_here:
                        key = (method, kind)
                        lo, hi, tight, bits = found[kind]
                        out_p[key][trial] = p
                        if kind == "plain" and exact_scales and np.isfinite(lo):
                            _check_null_vector(
                                found["_plain_lambda_min_lower"][0], method, plan, int(trial)
                            )
                            lo, hi, tight = np.inf, np.inf, True
                        out_lo[key][trial], out_hi[key][trial] = lo, hi
                        if tight:
                            pending[key][trial] = False
                        else:
                            wanted = max(wanted, bits)
        if last:
            break
        p = _next_prec(p, wanted, max_prec)
    out: dict[str, Any] = {
        f"{m}_{k}": ConditionEnclosure(out_lo[(m, k)], out_hi[(m, k)], out_p[(m, k)])
        for m, k in keys
    }
    out["seed"] = plan.seed
    out["settings"] = {
        **plan.settings(),
        "certified": True,
        "prec": prec,
        "max_prec": max_prec,
        "rtol": rtol,
    }
    return out


def _check_null_vector(lower: float, method: str, plan: _Plan, trial: int) -> None:
    """At exact scales M has an exact null vector: a certified lower bound of its smallest
    singular value (or eigenvalue of M^T M) above 0 means the chain is wrong."""
    if lower > 0:
        raise RuntimeError(
            f"{method} trial {plan.first_trial + trial}: the certified smallest singular value"
            " excludes 0, but at exact scales M has an exact null vector; the chain is wrong"
        )


def monte_carlo_screened(
    n_images: int,
    trials: int,
    seed: int,
    *,
    experiment: str = "monte_carlo",
    scale_noise: float = 0.0,
    noise_law: str = "std",
    normalize: bool = True,
    kinds: Sequence[str] = ("plain", "effective"),
    methods: Sequence[str] = METHODS,
    first_trial: int = 0,
    prec: int = CERTIFY_PREC,
    **motion: Any,
) -> dict[str, Any]:
    """Rigorous intervals of :func:`selfcal.monte_carlo`'s condition numbers from one float64
    SVD per matrix: the matrices are the arb chain's balls (``prec`` bits, as
    :func:`monte_carlo_certified` builds them), their singular values are bounded by Weyl's
    inequality around a float64 SVD (:mod:`selfcal.precise._screen`), with no arb eigenvalue
    enclosure. Each interval contains the exact value, as the certified one does, but is wider
    (relative width about ``u sqrt(r c) kappa``); :func:`confirm_monte_carlo` sends to
    :func:`monte_carlo_certified` only the trials whose comparisons these cannot decide.

    Same arguments and keys as :func:`monte_carlo_certified` (every interval's ``prec`` is
    :data:`~selfcal.precise._screen.SCREEN_PREC`); at exact scales the plain condition
    number is ``[inf, inf]`` after the same check of the null vector.
    """
    prec = _bits(prec)
    plan, inputs = _planned_run(
        n_images, trials, seed, experiment, first_trial, scale_noise, noise_law, normalize,
        kinds, methods, motion,
    )
    with _arb_precision(prec):
        mats = _matrices(plan, inputs, np.arange(plan.trials), "arb")
    out: dict[str, Any] = {}
    for method in plan.methods:
        Mc, Mr = ball_bounds(mats[method])
        found = screened_condition_bounds(Mc, Mr, plan.kinds)
        for kind in plan.kinds:
            enc = found[kind]
            if kind == "plain" and plan.scale_noise == 0:
                for trial, lower in enumerate(found["_plain_sigma_min_lower"]):
                    _check_null_vector(float(lower), method, plan, trial)
                enc = ConditionEnclosure(
                    np.full(plan.trials, np.inf), np.full(plan.trials, np.inf), enc.prec
                )
            out[f"{method}_{kind}"] = enc
    out["seed"] = plan.seed
    out["settings"] = {**plan.settings(), "certified": True, "screened": True, "prec": prec}
    return out


# --------------------------------------------------------------------------------------------
# the chain in ball arithmetic
# --------------------------------------------------------------------------------------------


def simulate_certified(
    n_images: int,
    trials: int,
    seed: int,
    *,
    prec: int = CERTIFY_PREC,
    experiment: str = "simulate",
    first_trial: int = 0,
    **motion: Any,
) -> Simulation:
    """:func:`selfcal.simulate`'s trials in python-flint ``arb`` ball arithmetic at ``prec`` bits.

    As :func:`simulate_precise`, but every entry is a ball certified to contain the exact
    value of the chain on the (exact) float64 draws. Balls carry their own error bounds, so
    later arithmetic at a lower ``flint.ctx.prec`` only widens them.
    """
    prec = _bits(prec)
    inputs = _inputs(n_images, trials, seed, experiment, first_trial, motion)
    with _arb_precision(prec):
        return _simulation(inputs, "arb", {**inputs.settings, "precision_bits": prec})
