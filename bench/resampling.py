"""``make bench``: the audit's bootstrap statistics from resample counts against gathering.

For the shapes the audit resamples (the noise sweep of one grid setting: 180 samples of the
trials, 400 resamples; a paired median difference: 2 samples, 1000 resamples) at 100, 1,000
and 10,000 trials: the best time of ``rounds`` interleaved calls of
:func:`selfcal.audit._resampling.resampled_means_and_spreads` and
:func:`selfcal.audit._resampling.resampled_medians` against the gathered ``values[idx]``
statistics, their ratios (gathered over counts), and whether the medians are the gathered
ones bit for bit and the means and spreads agree to rounding. Prints one JSON line.

``python bench/resampling.py --quick`` is a smoke run: the same keys, small sizes.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench._timing import best  # noqa: E402
from selfcal.audit._intervals import bootstrap_indices  # noqa: E402
from selfcal.audit._resampling import (  # noqa: E402
    resample_counts,
    resampled_means_and_spreads,
    resampled_medians,
)

SEED = 20060104

#: Samples of one grid setting's noise sweep (2 methods x 2 laws x 15 levels x 3 kinds).
SWEEP_SAMPLES = 180
SWEEP_RESAMPLES = 400
MEDIAN_RESAMPLES = 1000

#: Means and spreads agree with the gathered ones to this many eps per trial, relative: the
#: module's bound for positive samples is (2 n + 2) eps for a mean and about 3 (n + 3) eps /
#: (1 - rho) + (n + 3) eps for a spread with rho <= 1/2 (selfcal.audit._resampling).
AGREEMENT_EPS_PER_TRIAL = 16


def _gathered_moments(x: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mean = np.empty((idx.shape[0], x.shape[1]))
    std = np.empty_like(mean)
    for j in range(x.shape[1]):
        q = x[idx, j]
        mean[:, j], std[:, j] = q.mean(axis=-1), q.std(axis=-1, ddof=1)
    return mean, std


def _gathered_medians(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
    return np.stack([np.median(x[idx, j], axis=-1) for j in range(x.shape[1])], axis=1)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/resampling.py")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    rounds = 1 if args.quick else 3
    sizes = (50,) if args.quick else (100, 1000, 10000)
    rng = np.random.default_rng(SEED)
    out: dict[str, object] = {"quick": args.quick, "rounds": rounds}
    agree = True
    for n in sizes:
        x = rng.lognormal(sigma=2.0, size=(n, SWEEP_SAMPLES))
        idx = bootstrap_indices(SEED, "bench/sweep", n, SWEEP_RESAMPLES)

        def by_counts() -> tuple[np.ndarray, np.ndarray]:
            return resampled_means_and_spreads(x, idx, resample_counts(idx, n))  # noqa: B023

        counts_s = best(by_counts, rounds)
        gathered_s = best(lambda: _gathered_moments(x, idx), rounds)  # noqa: B023
        (mean, std), (g_mean, g_std) = by_counts(), _gathered_moments(x, idx)
        rtol = AGREEMENT_EPS_PER_TRIAL * (n + 3) * float(np.finfo(np.float64).eps)
        agree &= bool(np.allclose(mean, g_mean, rtol=rtol, atol=0))
        agree &= bool(np.allclose(std, g_std, rtol=rtol, atol=0))
        pair = rng.lognormal(size=(n, 2))
        m_idx = bootstrap_indices(SEED, "bench/median", n, MEDIAN_RESAMPLES)
        medians_s = best(lambda: resampled_medians(pair, m_idx), rounds)  # noqa: B023
        g_medians_s = best(lambda: _gathered_medians(pair, m_idx), rounds)  # noqa: B023
        same = np.array_equal(resampled_medians(pair, m_idx), _gathered_medians(pair, m_idx))
        out[f"trials_{n}"] = {
            "means_spreads_counts_s": counts_s,
            "means_spreads_gathered_s": gathered_s,
            "means_spreads_ratio": gathered_s / counts_s,
            "medians_counts_s": medians_s,
            "medians_gathered_s": g_medians_s,
            "medians_ratio": g_medians_s / medians_s,
            "medians_identical": bool(same),
        }
        agree &= bool(same)
    out["agree"] = agree
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
