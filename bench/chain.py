"""``make bench``: the fused C chain against batched ``np.linalg.svd`` alone, side by side.

Prints one JSON line. 10^6 trials of the paper's setting (section 3.3: 3 images, exact scales,
plain and effective condition numbers), as passes over one simulated set of trials:

* ``chain``: the fused chain (selfcal._fused) from F, e', s and P, s' -- both blocks, the row
  normalisation and the singular values of A(s) 12 x 6 and B(1) 12 x 10 -- in monte_carlo's
  chunks (1024 trials) on a pool of all CPUs (``chain_s``) and on one thread
  (``chain_1_s``);
* ``svd``: ``np.linalg.svd(compute_uv=False)`` alone on the already built, row-normalised
  stacks of the same shapes, in the same chunks on the same pool (``svd_s``), and on one
  thread in one call per stack (``svd_1_s``);
* ``monte_carlo``: :func:`selfcal.monte_carlo` end to end (the motion simulation in NumPy
  included) with ``backend="c"`` and ``backend="numpy"`` on the same trials.

Times are seconds for 10^6 trials, each the best of ``rounds`` interleaved repetitions (the
machine is shared; the best one is the least disturbed), with the CPU time of the process
beside it (``*_cpu_s``, which waiting for a busy core does not inflate). Ratios are taken
within this run. ``agree`` checks that the chain's condition numbers are the SVD's to their
conditioning (one assertion on numbers, not on time).

``python bench/chain.py --quick`` is a smoke run: the same keys, tiny sizes, meaningless times.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import selfcal  # noqa: E402
from selfcal._fused import fused_chain  # noqa: E402
from selfcal._matrices import PURE_TRANSLATION_TOL  # noqa: E402
from selfcal._montecarlo import DEFAULT_CHUNK_TRIALS  # noqa: E402

SEED = 20060104
EXPERIMENT = "monte_carlo"
EPS = float(np.finfo(np.float64).eps)
#: Trials timed, as passes over one simulated set of ``set`` trials.
SIZES = {
    "full": {"trials": 10**6, "set": 125_000, "monte_carlo": 2**17, "rounds": 3},
    "quick": {"trials": 8192, "set": 4096, "monte_carlo": 2048, "rounds": 1},
}
#: Targets on the 2-core machine, for 10^6 trials: the chain within a second on all CPUs (two
#: on the slowest machine of this kind), and below batched SVD alone.
TARGETS = {"chain_s_max": 1.0, "chain_s_max_slowest_machine": 2.0, "chain_over_svd_max": 1.0}
#: The chain's 1 / cond against LAPACK's on the same trials: both within sqrt(m n) eps sigma_1
#: of the exact singular values and the normalisations within sqrt(n) (n / 2 + 3) eps sigma_1
#: of each other, so 1 / cond differs by at most twice the sum (tests/test_montecarlo.py).
AGREE_EPS = float(2 * (2 * np.sqrt(12 * 10) + np.sqrt(10) * (10 / 2 + 3)))


def _timed(fn: Callable[[], Any], store: dict[str, float], key: str) -> Any:
    """Run ``fn``; keep the best wall time under ``key`` and the best CPU time of the process
    (all threads) under the matching ``_cpu`` key."""
    start, cpu = time.perf_counter(), time.process_time()
    out = fn()
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    store[key] = min(store.get(key, np.inf), wall)
    cpu_key = key.replace("_s", "_cpu_s") if key.endswith("_s") else key + "_cpu"
    store[cpu_key] = min(store.get(cpu_key, np.inf), cpu)
    return out


def _chunks(n: int) -> list[tuple[int, int]]:
    return [(lo, min(lo + DEFAULT_CHUNK_TRIALS, n)) for lo in range(0, n, DEFAULT_CHUNK_TRIALS)]


def bench(mode: str) -> dict[str, Any]:
    sizes = SIZES[mode]
    trials, size, rounds = sizes["trials"], sizes["set"], sizes["rounds"]
    passes = trials // size
    chain = fused_chain()
    sim = selfcal.simulate(3, size, SEED, experiment=EXPERIMENT)
    F, e, s = (np.ascontiguousarray(x) for x in (sim.F, sim.e, sim.s))
    P, sq = np.ascontiguousarray(sim.P), np.ascontiguousarray(sim.s_quadric)
    A = selfcal.row_normalize(selfcal.kruppa_matrix(F, e, s))
    B = selfcal.row_normalize(selfcal.quadric_matrix(P, sq))
    chunks = _chunks(size)
    workers = os.cpu_count() or 1

    def chain_chunk(lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
        sv_a, _, status_a = chain.kruppa(
            F[lo:hi], e[lo:hi], s[lo:hi], normalize=True, full=True, fixed=None,
            pure_translation_tol=PURE_TRANSLATION_TOL,
        )
        sv_b, _, status_b = chain.quadric(P[lo:hi], sq[lo:hi], normalize=True, full=True, fixed=None)
        assert not status_a.any() and not status_b.any() and sv_a is not None and sv_b is not None
        return sv_a, sv_b

    def svd_chunk(lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
        return (
            np.linalg.svd(A[lo:hi], compute_uv=False),
            np.linalg.svd(B[lo:hi], compute_uv=False),
        )

    def on_pool(pool: ThreadPoolExecutor, work: Callable[[int, int], Any]) -> list[Any]:
        out: list[Any] = []
        for _ in range(passes):
            out = list(pool.map(lambda bounds: work(*bounds), chunks))
        return out

    def one_thread(work: Callable[[int, int], Any]) -> Any:
        out = None
        for _ in range(passes):
            out = work(0, size)
        return out

    times: dict[str, float] = {}
    with ThreadPoolExecutor(max_workers=workers) as pool:
        on_pool(pool, chain_chunk)  # warm-up (pages, caches, the pool's threads)
        for _ in range(rounds):
            fused = _timed(lambda: on_pool(pool, chain_chunk), times, "chain_s")
            _timed(lambda: on_pool(pool, svd_chunk), times, "svd_s")
            _timed(lambda: one_thread(chain_chunk), times, "chain_1_s")
            lapack = _timed(lambda: one_thread(svd_chunk), times, "svd_1_s")
    sv_a = np.concatenate([a for a, _ in fused])
    sv_b = np.concatenate([b for _, b in fused])
    agree = 0.0
    for got, want in ((sv_a, lapack[0]), (sv_b, lapack[1])):
        for k in (-1, -2):  # plain and effective: 1 / cond = sigma_k / sigma_1
            diff = np.abs(got[:, k] / got[:, 0] - want[:, k] / want[:, 0])
            agree = max(agree, float(np.max(diff)) / EPS)
    mc_trials = sizes["monte_carlo"]
    scale = trials / mc_trials
    for _ in range(rounds):
        for backend in ("c", "numpy"):
            _timed(
                lambda b=backend: selfcal.monte_carlo(
                    3, mc_trials, SEED, experiment=EXPERIMENT, backend=b
                ),
                times,
                f"monte_carlo_{backend}_s",
            )
    for key in [k for k in times if k.startswith("monte_carlo_")]:
        times[key] *= scale  # per 10^6 trials
    return {
        "bench": "selfcal fused chain",
        "quick": mode == "quick",
        "trials": trials,
        "set": size,
        "monte_carlo_trials_timed": mc_trials,
        "rounds": rounds,
        "workers": workers,
        "chunk_trials": DEFAULT_CHUNK_TRIALS,
        "level": chain.level,
        "lanes": chain.lanes,
        **{k: times[k] for k in sorted(times)},
        "chain_over_svd": times["chain_s"] / times["svd_s"],
        "chain_1_over_svd_1": times["chain_1_s"] / times["svd_1_s"],
        "thread_speedup_chain": times["chain_1_s"] / times["chain_s"],
        "monte_carlo_numpy_over_c": times["monte_carlo_numpy_s"] / times["monte_carlo_c_s"],
        "chain_us_per_trial_per_core": times["chain_1_cpu_s"] / trials * 1e6,
        "agree_max_reciprocal_cond_diff_eps": agree,
        "agree_tol_eps": AGREE_EPS,
        "targets": TARGETS,
        "met": {
            "chain_s": bool(times["chain_s"] <= TARGETS["chain_s_max"]),
            "chain_s_slowest_machine": bool(
                times["chain_s"] <= TARGETS["chain_s_max_slowest_machine"]
            ),
            "chain_over_svd": bool(
                times["chain_s"] / times["svd_s"] <= TARGETS["chain_over_svd_max"]
            ),
            "agree": bool(agree <= AGREE_EPS),
        },
        "environment": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "cpus": os.cpu_count(),
            "machine": platform.machine(),
        },
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bench/chain.py", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: tiny sizes, one round")
    args = parser.parse_args(argv)
    load_before = os.getloadavg()
    started = time.perf_counter()
    report = bench("quick" if args.quick else "full")
    report["load_average_before"] = list(load_before)
    report["load_average_after"] = list(os.getloadavg())
    report["bench_seconds"] = time.perf_counter() - started
    print(json.dumps(report, sort_keys=True, allow_nan=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
