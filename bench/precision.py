"""Per-matrix cost of each precision tier (and its targets). Prints one JSON line.

All on the paper's setting (section 3.3, 3 images, row-normalised A(s) 12 x 6 and B(1) 12 x 10),
milliseconds per matrix (``*_ms``) unless the key says otherwise, each the best of ``rounds``
repetitions (the machine is shared; the best one is the least disturbed):

* ``double``: :func:`selfcal.monte_carlo` (one thread), plain + effective, per matrix.
* ``mpmath``: the high-precision tier at 50 digits -- ``chain`` (simulate -> kernels -> row
  normalisation, per matrix), ``svd_r`` of A and of B (mpmath's ``svd_r``, values only), and
  ``monte_carlo_precise`` end to end.
* ``flint``: the certified tier -- ``eig`` of A and of B (certified eigenvalue enclosures of
  M^T M, the cost of one certification of a given matrix, at 128 bits), ``chain`` in arb, and
  ``monte_carlo_certified`` end to end, with exact scales and with 50 % scale noise (all
  three kinds: two enclosures per matrix).
* ``flint_over_mpmath_svd_r_50``: time of the certified plain + effective condition numbers
  of the *same* 50-digit matrices (flint, at the precision that resolves their rounding-level
  smallest singular value) over mpmath ``svd_r`` of them at 50 digits, for A, B and both.
* ``exact``: the rational tier per trial (both matrices built exactly, ranks, null spaces).
* ``seconds``: whole jobs the audit runs -- the precision ladder (C1, 100 trials, 30/50/100
  digits, certified limit) and the confirmation of fig. 2 (15 levels x 100 trials, all three
  kinds: double runs + certified recomputation + counting).
* ``targets``: certification <= 3 ms per matrix.

``python bench/precision.py --quick`` is a smoke run: the same keys, tiny sizes.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import selfcal  # noqa: E402
from bench._timing import best  # noqa: E402
from selfcal.precise import _arb, _chain, _mp  # noqa: E402

SEED = 20060104
KINDS = ("plain", "effective", "dehomogenised")
#: Target: the high-precision certification costs at most this per matrix.
CERTIFY_TARGET_MS = 3.0


def per_matrix_ms(seconds: float, matrices: int) -> float:
    return round(1e3 * seconds / matrices, 4)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny sizes (smoke run)")
    parser.add_argument("--trials", type=int, default=None, help="trials per timing")
    parser.add_argument("--rounds", type=int, default=None, help="repetitions (best is kept)")
    args = parser.parse_args(argv)
    trials = args.trials or (4 if args.quick else 40)
    rounds = args.rounds or (1 if args.quick else 3)
    out: dict[str, Any] = {
        "seed": SEED,
        "trials": trials,
        "rounds": rounds,
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
    }

    # double
    t = best(lambda: selfcal.monte_carlo(3, trials, SEED, workers=1), rounds)
    out["double"] = {"monte_carlo_ms": per_matrix_ms(t, 2 * trials)}

    # mpmath, 50 digits
    digits = 50
    plan = _chain._plan(
        3, trials, SEED, "monte_carlo", 0, 0.0, "std", True, ("plain",), _chain.METHODS, {}
    )
    inputs = _chain._inputs(3, trials, SEED, "monte_carlo", 0, {})
    index = np.arange(trials)

    def mp_chain() -> dict[str, Any]:
        with selfcal.precise.working_precision(digits):
            return _chain._matrices(plan, inputs, index, "mpmath")

    t_chain = best(mp_chain, rounds)
    mats = mp_chain()
    svd = {
        m: best(lambda m=m: selfcal.precise.singular_values_precise(mats[m], digits), rounds) for m in mats
    }
    t_mc = best(lambda: selfcal.precise.monte_carlo_precise(3, trials, SEED, digits=digits), rounds)
    out["mpmath"] = {
        "digits": digits,
        "chain_ms": per_matrix_ms(t_chain, 2 * trials),
        "svd_r_A_ms": per_matrix_ms(svd["kruppa"], trials),
        "svd_r_B_ms": per_matrix_ms(svd["quadric"], trials),
        "monte_carlo_precise_ms": per_matrix_ms(t_mc, 2 * trials),
    }

    # flint (certified)
    double_sim = selfcal.simulate(3, trials, SEED, experiment="monte_carlo")
    A = selfcal.row_normalize(selfcal.kruppa_matrix(double_sim.F, double_sim.e, double_sim.s))
    B = selfcal.row_normalize(selfcal.quadric_matrix(double_sim.P, double_sim.s_quadric))
    eig = {
        name: best(lambda M=M: selfcal.precise.gram_eigenvalue_enclosures(M), rounds)
        for name, M in (("A", A), ("B", B))
    }

    def arb_chain() -> dict[str, Any]:
        with _chain._arb_precision(_arb.CERTIFY_PREC):
            return _chain._matrices(plan, inputs, index, "arb")

    t_arb_chain = best(arb_chain, rounds)
    certified = {}
    for label, noise in (("exact_scales", 0.0), ("noise_0.5", 0.5)):
        t = best(
            lambda noise=noise: selfcal.precise.monte_carlo_certified(
                3, trials, SEED, scale_noise=noise, kinds=KINDS
            ),
            rounds,
        )
        certified[f"monte_carlo_certified_{label}_ms"] = per_matrix_ms(t, 2 * trials)
    out["flint"] = {
        "prec_bits": _arb.CERTIFY_PREC,
        "eig_A_ms": per_matrix_ms(eig["A"], trials),
        "eig_B_ms": per_matrix_ms(eig["B"], trials),
        "chain_ms": per_matrix_ms(t_arb_chain, 2 * trials),
        **certified,
    }

    # flint vs mpmath svd_r on the same 50-digit matrices: the certified plain and effective
    # condition numbers (to 12 digits; the plain one needs the rounding-level sigma_min, hence
    # _flint_bits) against svd_r's singular values at 50 digits
    bits = _mp._flint_bits(digits)
    flint_50 = {
        m: best(
            lambda m=m: selfcal.precise.condition_enclosures(
                mats[m], ("plain", "effective"), prec=bits, max_prec=4 * bits
            ),
            rounds,
        )
        for m in mats
    }
    out["flint_over_mpmath_svd_r_50"] = {
        "prec_bits": bits,
        "flint_A_ms": per_matrix_ms(flint_50["kruppa"], trials),
        "flint_B_ms": per_matrix_ms(flint_50["quadric"], trials),
        "A": round(flint_50["kruppa"] / svd["kruppa"], 4),
        "B": round(flint_50["quadric"] / svd["quadric"], 4),
        "both": round(
            (flint_50["kruppa"] + flint_50["quadric"]) / (svd["kruppa"] + svd["quadric"]), 4
        ),
    }

    # exact tier
    rng_w = [[[1, 2, 3], [-1, 0.5, 2]]] * trials
    rng_t = [[[1, 0, 0.5], [0, 1, 2]]] * trials

    def exact() -> None:
        sim = selfcal.exact.simulation_from_rationals(w=rng_w, t=rng_t)
        Ae = selfcal.kruppa_matrix(sim.F, sim.e, sim.s)
        Be = selfcal.quadric_matrix(sim.P, sim.s_quadric)
        selfcal.exact.rank_exact(Ae), selfcal.exact.rank_exact(Be)
        for i in range(trials):
            selfcal.exact.null_space_exact(Ae[i]), selfcal.exact.null_space_exact(Be[i])

    out["exact"] = {"per_trial_ms": round(1e3 * best(exact, rounds) / trials, 4)}

    # whole jobs of the audit (one round: they are long)
    ladder_trials = 10 if args.quick else 100
    start = time.perf_counter()
    selfcal.precise.precision_ladder(3, ladder_trials, SEED)
    ladder_s = time.perf_counter() - start
    levels = [0.5, 1.5] if args.quick else [round(0.1 * i, 10) for i in range(1, 16)]
    fig2_trials = 10 if args.quick else 100
    start = time.perf_counter()
    runs = [
        selfcal.monte_carlo(3, fig2_trials, SEED, experiment="C2", scale_noise=level, kinds=KINDS)
        for level in levels
    ]
    double_s = time.perf_counter() - start
    confirmation = selfcal.precise.confirm_monte_carlo(runs)
    confirm_s = time.perf_counter() - start - double_s
    out["seconds"] = {
        "precision_ladder": round(ladder_s, 3),
        "ladder_trials": ladder_trials,
        "fig2_double": round(double_s, 3),
        "fig2_confirmation": round(confirm_s, 3),
        "fig2_matrices": 2 * len(levels) * fig2_trials,
        "fig2_certified_per_trial": {
            kind: confirmation[kind]["per_trial"].certified for kind in KINDS
        },
    }
    worst = max(v for k, v in out["flint"].items() if k.startswith("monte_carlo_certified"))
    out["targets"] = {
        "certify_per_matrix_ms": worst,
        "certify_target_ms": CERTIFY_TARGET_MS,
        "certify_met": worst <= CERTIFY_TARGET_MS,
    }
    print(json.dumps(out, sort_keys=True))
    return out


if __name__ == "__main__":
    main()
