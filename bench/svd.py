"""``make bench``: the image routes' thin SVDs, the fused chain's Jacobi against LAPACK.

For the stacks the routes factor in one of B7's validation cells (the other rig's five views,
1,000 noise draws: the triangulation's 10 x 4 systems, the resection's 100 x 12, the
eight-point F's 50 x 9, the scale-free Levenberg-Marquardt's 24 x 9 and 60 x 5 Jacobians
with U): microseconds per matrix of :func:`selfcal._svd.thin_svd` on the chain and of
``np.linalg.svd(..., full_matrices=False)``, each the best of ``rounds`` calls in this run,
their ratio, and the largest backward error of the chain's factorisation in units of
sqrt(r c) eps sigma_1 (tests/test_svd.py bounds it by 4); the scale-free residuals and their
Jacobian that the same Levenberg-Marquardt evaluates, on the chain and on NumPy. Then one
validation cell of B7 (both methods, the linear step on every draw) with each backend: its
time, and how many draws give the same fx (within :data:`SAME_FX_RTOL`), a different one, or
a K from one backend only. Prints one JSON line.

``python bench/svd.py --quick`` is a smoke run: the same keys, small sizes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench._timing import best  # noqa: E402
from selfcal._fused import BACKEND_ENV  # noqa: E402
from selfcal._random import generator_for  # noqa: E402
from selfcal._svd import thin_svd  # noqa: E402
from selfcal.audit._covariance import COVARIANCE_SIZES, RIGS, covariance_part  # noqa: E402
from selfcal.images._scales import scale_free_residuals  # noqa: E402

SEED = 20060104
EPS = float(np.finfo(np.float64).eps)
#: (name, rows, cols, with U): the stacks of one validation cell.
SHAPES = (
    ("triangulation", 10, 4, False),
    ("resection", 100, 12, False),
    ("eight_point", 50, 9, False),
    ("levenberg_marquardt_24x9", 24, 9, True),
    ("levenberg_marquardt_60x5", 60, 5, True),
)
#: Two backends agree on a cell's fx when within this share of it: the routes' K is a
#: rounding-level function of the factorisations, times the conditioning of the linear
#: step (tests/test_images.py bounds the zero-noise error of fx by 1e-9 relative).
SAME_FX_RTOL = 1e-6


def _backward(M: np.ndarray) -> float:
    U, s, Vt = thin_svd(M)
    assert U is not None
    rows, cols = M.shape[-2:]
    error = np.linalg.norm(U * s[..., None, :] @ Vt - M, ord=2, axis=(-2, -1))
    return float(np.max(error / (np.sqrt(rows * cols) * EPS * np.linalg.norm(M, ord=2, axis=(-2, -1)))))


@contextmanager
def _backend(name: str) -> Iterator[None]:
    """:data:`selfcal._fused.BACKEND_ENV` set to ``name`` inside the block, as it was after."""
    previous = os.environ.get(BACKEND_ENV)
    os.environ[BACKEND_ENV] = name
    try:
        yield
    finally:
        if previous is None:
            del os.environ[BACKEND_ENV]
        else:
            os.environ[BACKEND_ENV] = previous


def _scale_free(count: int, rounds: int) -> dict[str, float]:
    """The Levenberg-Marquardt's other kernel, the scale-free residuals and their Jacobian
    (10 equations in 6 unknowns: the Kruppa route of five views), on each backend."""
    g = generator_for(SEED, "bench/svd", "scale-free", 0, 0)
    v, L, R = g.standard_normal((count, 6)), g.standard_normal((count, 10, 6, 6)), g.standard_normal((count, 10, 6, 6))
    times = {}
    for name in ("c", "numpy"):
        with _backend(name):
            scale_free_residuals(v[:1], L[:1], R[:1])
            times[name] = best(lambda: scale_free_residuals(v, L, R), rounds)
    return {"chain_us": round(times["c"] / count * 1e6, 3), "numpy_us": round(times["numpy"] / count * 1e6, 3),
            "numpy_over_chain": round(times["numpy"] / times["c"], 2)}


def _cell(quick: bool, backend: str) -> tuple[float, list[float | None]]:
    with _backend(backend):
        size = COVARIANCE_SIZES["quick" if quick else "default"]
        part = ("validation", "other", float(size["sigmas"][0]))
        seconds = best(lambda: covariance_part(SEED, quick, part), 1)
        cells = covariance_part(SEED, quick, part)["cells"]
    return seconds, [e for c in cells for e in c["errors_fx"]]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/svd.py")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    rounds = 1 if args.quick else 5
    count = 200 if args.quick else 20_000
    out: dict[str, object] = {"quick": args.quick, "rounds": rounds, "matrices": count}
    g = generator_for(SEED, "bench/svd", "stacks", 0, 0)
    for name, rows, cols, with_u in SHAPES:
        M = g.standard_normal((count, rows, cols))
        thin_svd(M[:1])  # the chain is built (or read from the cache) before the clock
        chain_s = best(lambda: thin_svd(M, compute_u=with_u), rounds)  # noqa: B023
        lapack_s = best(lambda: np.linalg.svd(M, full_matrices=False), rounds)  # noqa: B023
        out[name] = {
            "rows": rows, "cols": cols, "with_u": with_u,
            "chain_us": round(chain_s / count * 1e6, 3),
            "lapack_us": round(lapack_s / count * 1e6, 3),
            "lapack_over_chain": round(lapack_s / chain_s, 2),
            "backward_error": round(_backward(M[: min(count, 2000)]), 3),
        }
    out["scale_free_residuals"] = _scale_free(count, rounds)
    c_s, c_fx = _cell(args.quick, "c")
    numpy_s, numpy_fx = _cell(args.quick, "numpy")
    fx_true = float(RIGS["other"].K[0][0])
    pairs = list(zip(c_fx, numpy_fx, strict=True))
    both = [(a, b) for a, b in pairs if a is not None and b is not None]
    out["validation_cell"] = {
        "c_s": round(c_s, 3), "numpy_s": round(numpy_s, 3),
        "numpy_over_c": round(numpy_s / c_s, 2), "draws": len(pairs),
        "same_fx": sum(abs(a - b) <= SAME_FX_RTOL * fx_true for a, b in both),
        "different_fx": sum(abs(a - b) > SAME_FX_RTOL * fx_true for a, b in both),
        "k_from_one_backend_only": sum((a is None) != (b is None) for a, b in pairs),
        "largest_relative_difference": max((abs(a - b) / fx_true for a, b in both), default=None),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
