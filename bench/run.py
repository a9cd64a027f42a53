"""``make bench``: selfcal's Monte Carlo against a per-trial loop and against bare SVD.

Prints one JSON line. Times are microseconds per trial (``*_us``), each the best of ``rounds``
interleaved repetitions: the machine is shared, and the best repetition is the one least
disturbed by other work. Ratios are taken within one run, on the same trials.

(a) ``a``: :func:`selfcal.monte_carlo` end to end (simulate -> kernels -> assemble ->
    row-normalise -> SVD -> plain and effective condition numbers) with its default workers
    (threads over chunks, all CPUs) and its default backend (``backend`` in the report: the
    fused C chain where it builds, see bench/chain.py); ``a1``: the same on one thread.
(b) ``b``: :func:`plain_loop.plain_loop`, the per-trial NumPy loop a user would write, doing the
    same work on the same trials (it takes the same random inputs).
(c) ``c``: bare ``np.linalg.svd(compute_uv=False)`` on the already-built row-normalised stacks,
    one call per stack (what a user would call); ``c_threads``: the same SVDs cut into
    monte_carlo's chunks on a pool of all CPUs, the floor of (a)'s own design.

for 3 and 6 images, each method alone and both together (the work of one monte_carlo call);
``stages`` splits the NumPy backend's one-thread time into its steps on one chunk. ``b_over_c`` bounds what
any implementation can gain over (b): (a) does at least (c)'s work, so b / a <= b / c.

First, in a fresh interpreter (started before this process holds any large array), 10^6 trials
of 3 images (both methods, plain + effective): wall time and peak RSS, as ``ru_maxrss`` of
``getrusage(RUSAGE_SELF)`` and as the kernel's high-water mark ``VmHWM`` (which, unlike
``ru_maxrss``, does not carry over the parent's size across exec).

``python bench/run.py --quick`` is a smoke run: the same keys, tiny sizes, meaningless times.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from plain_loop import plain_loop  # noqa: E402

import selfcal  # noqa: E402
from selfcal import _montecarlo  # noqa: E402
from selfcal._montecarlo import DEFAULT_CHUNK_TRIALS  # noqa: E402
from selfcal._random import trial_draws  # noqa: E402

SEED = 20060104
EXPERIMENT = "monte_carlo"
KINDS = ("plain", "effective")
METHOD_SETS = {"kruppa": ("kruppa",), "quadric": ("quadric",), "both": ("kruppa", "quadric")}

#: Performance targets on the 2-core machine.
TARGETS = {
    "speedup_b_over_a_min": 50.0,
    "a_over_c_max": 1.3,
    "million_seconds_max": 30.0,
    "million_peak_rss_gib_max": 1.0,
}

#: (b) and (a) must agree on the effective condition numbers of the same trials. Both are
#: backward-stable computations of the same matrices that round differently (F, e', P as
#: products in another order; Kronecker products instead of the generated kernels), so
#: cond = sigma_1 / sigma_(c-1) may differ relatively by about (rounded operations, ~1e2) x eps x
#: cond. 1e3 eps cond leaves a margin of ten; a wrong coefficient (an O(1) difference) fails.
SAME_WORK_TOL_EPS_COND = 1e3

EPS = float(np.finfo(np.float64).eps)

FULL = {"trials_a": {3: 2**15, 6: 2**14}, "trials_b": {3: 400, 6: 200}, "rounds": 3}
QUICK = {"trials_a": {3: 2048, 6: 1024}, "trials_b": {3: 10, 6: 5}, "rounds": 1}
MILLION = {"full": 10**6, "quick": 20_000}


def _best(fn: Callable[[], Any], store: dict[str, float], key: str) -> Any:
    """Run ``fn``; keep the best wall time under ``key`` and the best CPU time (all threads of
    this process, which waiting for a busy core does not inflate) under ``key + "_cpu"``."""
    start, cpu = time.perf_counter(), time.process_time()
    out = fn()
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    store[key] = min(store.get(key, np.inf), wall)
    store[key + "_cpu"] = min(store.get(key + "_cpu", np.inf), cpu)
    return out


def _draws(n_images: int, trials: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The random inputs of :func:`selfcal.simulate`'s first trials (default angle range)."""
    images = range(2, n_images + 1)
    axes = np.stack([trial_draws(SEED, EXPERIMENT, "axis", k, (3,), 0, trials) for k in images], 1)
    u = np.stack(
        [trial_draws(SEED, EXPERIMENT, "angle", k, (), 0, trials, "uniform") for k in images], 1
    )
    t = np.stack(
        [trial_draws(SEED, EXPERIMENT, "translation", k, (3,), 0, trials) for k in images], 1
    )
    return axes, np.pi * u, t


def _stacks(n_images: int, trials: int) -> dict[str, np.ndarray]:
    sim = selfcal.simulate(n_images, trials, SEED, experiment=EXPERIMENT)
    return {
        "kruppa": selfcal.row_normalize(selfcal.kruppa_matrix(sim.F, sim.e, sim.s)),
        "quadric": selfcal.row_normalize(selfcal.quadric_matrix(sim.P, sim.s_quadric)),
    }


def _svd_threads(stack: np.ndarray, pool: ThreadPoolExecutor) -> None:
    step = DEFAULT_CHUNK_TRIALS
    chunks = [stack[i : i + step] for i in range(0, len(stack), step)]
    list(pool.map(lambda M: np.linalg.svd(M, compute_uv=False), chunks))


def _same_work(a: dict[str, Any], b: dict[str, Any], trials: int) -> float:
    """Largest |a - b| / a / (eps a) over the effective condition numbers of both methods: the
    relative difference in units of eps cond."""
    worst = 0.0
    for method in ("kruppa", "quadric"):
        x = a[f"{method}_effective"][:trials]
        y = b[f"{method}_effective"]
        worst = max(worst, float(np.max(np.abs(x - y) / (EPS * x * x))))
    return worst


def stages(n_images: int, rounds: int) -> dict[str, float]:
    """(a)'s steps on one chunk, one thread, microseconds per trial."""
    trials = DEFAULT_CHUNK_TRIALS
    plan = _montecarlo._plan(
        n_images, SEED, EXPERIMENT, 0.0, "std", True, KINDS, ("kruppa", "quadric"), 0, {},
        "numpy",
    )
    times: dict[str, float] = {}
    for _ in range(max(rounds, 5)):
        data = _best(lambda: _montecarlo._motion(plan, 0, trials), times, "motion")
        A = _best(
            lambda d=data: selfcal.kruppa_matrix(d["F"], d["e"], d["s"]), times, "kruppa_matrix"
        )
        B = _best(
            lambda d=data: selfcal.quadric_matrix(d["P"], d["s_quadric"]), times, "quadric_matrix"
        )
        An = _best(lambda M=A: selfcal.row_normalize(M), times, "row_normalize_A")
        Bn = _best(lambda M=B: selfcal.row_normalize(M), times, "row_normalize_B")
        _best(lambda M=An: np.linalg.svd(M, compute_uv=False), times, "svd_A")
        _best(lambda M=Bn: np.linalg.svd(M, compute_uv=False), times, "svd_B")
        _best(lambda M=An: _montecarlo._conditions(M, KINDS), times, "svd_and_ratios_A")
        _best(lambda M=Bn: _montecarlo._conditions(M, KINDS), times, "svd_and_ratios_B")
        _best(lambda: _montecarlo._chunks([plan], 0, trials), times, "chunk")
    out = {key: value / trials * 1e6 for key, value in times.items() if not key.endswith("_cpu")}
    steps = ("motion", "kruppa_matrix", "quadric_matrix", "row_normalize_A", "row_normalize_B")
    out["not_svd"] = sum(out[k] for k in steps)
    out["svd"] = out["svd_A"] + out["svd_B"]
    out["chunk_over_svd"] = out["chunk"] / out["svd"]
    return out


def measure(n_images: int, sizes: dict[str, Any], pool: ThreadPoolExecutor) -> dict[str, Any]:
    trials_a, trials_b = sizes["trials_a"][n_images], sizes["trials_b"][n_images]
    rounds = sizes["rounds"]
    times: dict[str, float] = {}
    stacks = _stacks(n_images, trials_a)
    axes, angles, translations = _draws(n_images, trials_b)
    scene = (selfcal.PAPER_K, selfcal.PAPER_A, selfcal.PAPER_D)
    # warm-up: first calls pay for imports, caches and allocator growth, not for the work
    for methods in METHOD_SETS.values():
        selfcal.monte_carlo(n_images, 64, SEED, kinds=KINDS, methods=methods)
        plain_loop(axes[:2], angles[:2], translations[:2], *scene, methods)
    full: dict[str, Any] = {}
    loop: dict[str, Any] = {}
    for _ in range(rounds):
        for label, methods in METHOD_SETS.items():
            full = _best(
                lambda m=methods: selfcal.monte_carlo(
                    n_images, trials_a, SEED, experiment=EXPERIMENT, kinds=KINDS, methods=m
                ),
                times,
                f"a_{label}",
            )
            _best(
                lambda m=methods: selfcal.monte_carlo(
                    n_images,
                    trials_a,
                    SEED,
                    experiment=EXPERIMENT,
                    kinds=KINDS,
                    methods=m,
                    workers=1,
                ),
                times,
                f"a1_{label}",
            )
            loop = _best(
                lambda m=methods: plain_loop(axes, angles, translations, *scene, m),
                times,
                f"b_{label}",
            )
        for method in ("kruppa", "quadric"):
            _best(lambda m=method: np.linalg.svd(stacks[m], compute_uv=False), times, f"c_{method}")
            _best(lambda m=method: _svd_threads(stacks[m], pool), times, f"c_threads_{method}")
    for prefix in ("c", "c_threads", "c_cpu", "c_threads_cpu"):
        base = prefix.removesuffix("_cpu")
        suffix = "_cpu" if prefix.endswith("_cpu") else ""
        times[f"{base}_both{suffix}"] = (
            times[f"{base}_kruppa{suffix}"] + times[f"{base}_quadric{suffix}"]
        )
    out: dict[str, Any] = {
        "n_images": n_images,
        "trials_a_c": trials_a,
        "trials_b": trials_b,
        "same_work_max_rel_diff_in_eps_cond": _same_work(full, loop, trials_b),
        "stages_us": stages(n_images, rounds),
    }
    for label in METHOD_SETS:
        a = times[f"a_{label}"] / trials_a
        a1 = times[f"a1_{label}"] / trials_a
        b = times[f"b_{label}"] / trials_b
        c = times[f"c_{label}"] / trials_a
        ct = times[f"c_threads_{label}"] / trials_a
        out[label] = {
            "a_us": a * 1e6,
            "a1_us": a1 * 1e6,
            "b_us": b * 1e6,
            "c_us": c * 1e6,
            "c_threads_us": ct * 1e6,
            "speedup_b_over_a": b / a,
            "speedup_b_over_a1": b / a1,
            "b_over_c": b / c,
            "a_over_c": a / c,
            "a1_over_c": a1 / c,
            "a_over_c_threads": a / ct,
            # CPU time per trial summed over threads: the work, whatever the other load
            "a_cpu_us": times[f"a_{label}_cpu"] / trials_a * 1e6,
            "c_cpu_us": times[f"c_{label}_cpu"] / trials_a * 1e6,
            "a_cpu_over_c_cpu": times[f"a_{label}_cpu"] / times[f"c_{label}_cpu"],
            # a1 / a: 2 on two free cores, 1 when the other core is taken
            "thread_speedup": a1 / a,
        }
    return out


def _proc_status_mib(field: str) -> float | None:
    """A memory field of /proc/self/status (Linux) in MiB, None elsewhere."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024  # kB
    except OSError:
        return None
    return None


def million(trials: int) -> dict[str, Any]:
    """In the fresh interpreter: time and peak memory of one long 3-image run."""
    rss_before = _proc_status_mib("VmRSS")
    start = time.perf_counter()
    result = selfcal.monte_carlo(3, trials, SEED, experiment=EXPERIMENT, kinds=KINDS)
    seconds = time.perf_counter() - start
    maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    finite = all(bool(np.all(np.isfinite(result[f"{m}_effective"]))) for m in ("kruppa", "quadric"))
    return {
        "trials": trials,
        "seconds": seconds,
        "us_per_trial": seconds / trials * 1e6,
        "peak_rss_mib": maxrss / 1024,
        "vm_hwm_mib": _proc_status_mib("VmHWM"),
        "rss_before_run_mib": rss_before,
        "effective_all_finite": finite,
    }


def _million_subprocess(trials: int) -> dict[str, Any]:
    done = subprocess.run(
        [sys.executable, __file__, "--million-child", str(trials)],
        capture_output=True,
        text=True,
        check=True,
    )
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def _environment() -> dict[str, Any]:
    blas = np.__config__.CONFIG.get("Build Dependencies", {}).get("blas", {})
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "blas": f"{blas.get('name', '?')} {blas.get('version', '?')}",
        "cpus": os.cpu_count(),
        "machine": platform.machine(),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bench/run.py", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny sizes (smoke run)")
    parser.add_argument("--million-child", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.million_child is not None:
        print(json.dumps(million(args.million_child), sort_keys=True))
        return 0
    sizes = QUICK if args.quick else FULL
    load_before = os.getloadavg()
    started = time.perf_counter()
    big = _million_subprocess(MILLION["quick" if args.quick else "full"])
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        images = {str(n): measure(n, sizes, pool) for n in (3, 6)}
    peak_gib = max(big["peak_rss_mib"], big["vm_hwm_mib"] or 0.0) / 1024
    met = {
        "speedup_b_over_a": all(
            images[n][m]["speedup_b_over_a"] >= TARGETS["speedup_b_over_a_min"]
            for n in images
            for m in METHOD_SETS
        ),
        "a_over_c": all(
            images[n][m]["a_over_c"] <= TARGETS["a_over_c_max"] for n in images for m in METHOD_SETS
        ),
        "million_seconds": big["seconds"] <= TARGETS["million_seconds_max"],
        "million_peak_rss": peak_gib <= TARGETS["million_peak_rss_gib_max"],
        "same_work": all(
            images[n]["same_work_max_rel_diff_in_eps_cond"] <= SAME_WORK_TOL_EPS_COND
            for n in images
        ),
    }
    report = {
        "bench": "selfcal monte_carlo",
        "quick": bool(args.quick),
        "seed": SEED,
        "workers": os.cpu_count() or 1,
        "backend": selfcal.monte_carlo(3, 1, SEED)["settings"]["backend"],
        "chunk_trials": DEFAULT_CHUNK_TRIALS,
        "images": images,
        "million_3_images": big,
        "targets": TARGETS,
        "same_work_tol_rel_diff_in_eps_cond": SAME_WORK_TOL_EPS_COND,
        "met": met,
        "environment": _environment(),
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
        "bench_seconds": time.perf_counter() - started,
    }
    print(json.dumps(report, sort_keys=True, allow_nan=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
