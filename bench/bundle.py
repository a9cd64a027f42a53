"""``make bench``: the cost of the maximum-likelihood K and covariance: the reduced camera system
against the dense bundle adjustment it replaced, the draws of a cell in one batch, and a capture
of the size of a real one.

Prints one JSON line. Every time is the best of ``rounds`` interleaved repetitions (wall
seconds, the machine is shared: the best repetition is the least disturbed), on one BLAS thread
(as the audit runs); ratios are taken within this run, on the same inputs.

* per rig (one geometry, 0.5 px, the Kruppa start, normalised coordinates): the time of
  :func:`selfcal.calibrate_images` with ``sigma`` (the linear step and its first-order
  covariance) and with ``sigma`` and ``bundle=True`` (the linear step, the bundle adjustment and
  the ML covariance), microseconds per trial, and the ratio bundled / linear;
* ``draws``, per rig: 200 noisy draws of one geometry (the size of finding B7's cells) from
  their metric starts, adjusted all at once (:func:`selfcal.images._bundle.bundle_adjust_batch`,
  best of ``rounds``), one by one by the reduced camera system
  (:func:`selfcal.images._bundle.bundle_adjust`) and one by one by the dense reference
  (:mod:`selfcal.images._bundle_reference`) (one round each: they take the longest):
  microseconds per draw, the ratios, and whether all three reach the same minima (fx within
  twice the stop floor);
* ``points``: 10 views on an arc, every point seen, 50 .. 400 points, from the perturbed truth:
  the dense reference against the reduced camera system, seconds and peak traced memory
  (``tracemalloc``: NumPy's allocations) of one adjustment, and the ratios (the dense cost grows
  as the cube of the points);
* ``capture``, first and in a fresh interpreter: 10 views, 10,000 points, 0.5 px, 70 % of the
  observations seen (:func:`selfcal.testing._arc.arc_capture`): seconds of the adjustment,
  of the ML covariance and of ``d params / d x`` (one round each), the peak traced memory of
  each and that interpreter's peak resident size (``ru_maxrss``, all three done); beside them
  the size the dense Jacobian alone would take (computed from its shape, not run: the dense
  route cannot hold it).

``python bench/bundle.py --quick`` is a smoke run: the same keys, small sizes, meaningless times.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from threadpoolctl import threadpool_limits  # noqa: E402

import selfcal  # noqa: E402
from bench._timing import best  # noqa: E402
from selfcal._validation import EPS  # noqa: E402
from selfcal.beyond._scene import OTHER_RIG, PAPER_RIG, pixels_with_noise, scene_from_config  # noqa: E402
from selfcal.images._bundle import (  # noqa: E402
    STEP_FLOOR_FACTOR,
    BundleAdjustment,
    bundle_adjust,
    bundle_adjust_batch,
)
from selfcal.images._bundle_covariance import ml_covariance, ml_jacobian  # noqa: E402
from selfcal.images._bundle_reference import dense_bundle_adjust  # noqa: E402
from selfcal.images._metric import metric_reconstruction  # noqa: E402
from selfcal.testing._arc import arc_capture  # noqa: E402

SEED = 20060104
MIB = 2.0**20

SIZES: dict[str, dict[str, Any]] = {
    "full": {"rounds": 3, "draws": 200, "points": (50, 100, 200, 400), "capture": (10, 10_000)},
    "quick": {"rounds": 1, "draws": 4, "points": (20, 40), "capture": (4, 200)},
}


def _peak(fn: Callable[[], Any]) -> tuple[Any, float]:
    """``fn()`` and the peak of NumPy's traced allocations during it, MiB."""
    tracemalloc.start()
    tracemalloc.reset_peak()
    out = fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return out, peak / MIB


def _same_minimum(a: BundleAdjustment, b: BundleAdjustment, x: np.ndarray) -> bool:
    """Both valid with fx within the two stop floors, relative to fx (a generous reading of the
    floor: ``STEP_FLOOR_FACTOR eps kappa max|x|`` over fx's column norm, here bounded by fx)."""
    if not (a.valid and b.valid):
        return a.valid == b.valid
    floor = STEP_FLOOR_FACTOR * EPS * max(a.kappa, b.kappa) * float(np.nanmax(np.abs(x)))
    return bool(abs(a.params[0] - b.params[0]) <= 2 * floor)


def _rigs(rounds: int) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for config in (PAPER_RIG, OTHER_RIG):
        scene = scene_from_config(config, 1, SEED)
        x = pixels_with_noise(scene, 0.5, SEED)[0]
        size = (config.width, config.height)
        try:
            start = selfcal.calibrate_images(x, "kruppa", image_size=size)
            selfcal.calibrate_images(x, "kruppa", sigma=0.5, image_size=size, bundle=True)
        except ValueError as exc:
            out[config.name] = {"skipped": str(exc)}
            continue
        linear = best(lambda: selfcal.calibrate_images(x, "kruppa", sigma=0.5, image_size=size), rounds)  # noqa: B023
        bundled = best(
            lambda: selfcal.calibrate_images(x, "kruppa", sigma=0.5, image_size=size, bundle=True),  # noqa: B023
            rounds,
        )
        out[config.name] = {
            "linear_with_covariance_us": round(linear * 1e6, 1),
            "bundled_with_covariance_us": round(bundled * 1e6, 1),
            "iterations": bundle_adjust(x, start.K).iterations,
            "ratio": round(bundled / linear, 2),
        }
    return out


def _timed(fn: Callable[[], Any], rounds: int) -> tuple[Any, float]:
    """The result of ``fn()`` and its best wall time over ``rounds`` calls."""
    result: list[Any] = []
    seconds = best(lambda: result.append(fn()), rounds)
    return result[-1], seconds


def _draws(draws: int, rounds: int) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for config in (PAPER_RIG, OTHER_RIG):
        scene = scene_from_config(config, 1, SEED)
        x = np.stack([pixels_with_noise(scene, 0.5, SEED, experiment=f"bench/bundle/{r}")[0] for r in range(draws)])
        K = np.asarray(config.K)
        starts = [metric_reconstruction(xi, K) for xi in x]
        batch, t_batch = _timed(lambda: bundle_adjust_batch(x, K, starts=starts), rounds)  # noqa: B023
        single, t_single = _timed(
            lambda: [bundle_adjust(xi, K, start=s) for xi, s in zip(x, starts, strict=True)], 1  # noqa: B023
        )
        dense, t_dense = _timed(
            lambda: [dense_bundle_adjust(xi, K, start=s) for xi, s in zip(x, starts, strict=True)], 1  # noqa: B023
        )
        same = all(
            _same_minimum(a, b, xi) and _same_minimum(a, c, xi)
            for a, b, c, xi in zip(batch, single, dense, x, strict=True)
        )
        out[config.name] = {
            "draws": draws,
            "valid": sum(f.valid for f in batch),
            "batch_us_per_draw": round(t_batch / draws * 1e6, 1),
            "single_us_per_draw": round(t_single / draws * 1e6, 1),
            "dense_us_per_draw": round(t_dense / draws * 1e6, 1),
            "dense_over_single": round(t_dense / t_single, 2),
            "dense_over_batch": round(t_dense / t_batch, 2),
            "single_over_batch": round(t_single / t_batch, 2),
            "same_minima": same,
        }
    return out


def _points(counts: tuple[int, ...], rounds: int) -> list[dict[str, Any]]:
    out = []
    for N in counts:
        capture = arc_capture(10, N, sigma=0.5, visibility=1.0, seed=SEED)
        x, K0, start = capture.x, capture.K_start, capture.start
        schur, schur_mib = _peak(lambda: bundle_adjust(x, K0, start=start))  # noqa: B023
        dense, dense_mib = _peak(lambda: dense_bundle_adjust(x, K0, start=start))  # noqa: B023
        reps = rounds if N <= 100 else 1
        t_schur = best(lambda: bundle_adjust(x, K0, start=start), reps)  # noqa: B023
        t_dense = best(lambda: dense_bundle_adjust(x, K0, start=start), reps)  # noqa: B023
        out.append({
            "views": 10, "points": N, "iterations": [schur.iterations, dense.iterations],
            "schur_s": round(t_schur, 4), "dense_s": round(t_dense, 4),
            "dense_over_schur": round(t_dense / t_schur, 1),
            "schur_peak_mib": round(schur_mib, 1), "dense_peak_mib": round(dense_mib, 1),
            "same_minimum": _same_minimum(schur, dense, x),
        })
    return out


def _capture(views: int, points: int) -> dict[str, Any]:
    """In a fresh interpreter (so that its peak resident size is the capture's own)."""
    capture = arc_capture(views, points, sigma=0.5, visibility=0.7, seed=SEED)
    x = capture.x
    with threadpool_limits(1):
        fit, fit_mib = _peak(lambda: bundle_adjust(x, capture.K_start, start=capture.start))
        _, cov_mib = _peak(lambda: ml_covariance(fit, 0.5))
        _, jac_mib = _peak(lambda: ml_jacobian(fit))
        rss_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        t_fit = best(lambda: bundle_adjust(x, capture.K_start, start=capture.start), 1)
        t_cov = best(lambda: ml_covariance(fit, 0.5), 1)
        t_jac = best(lambda: ml_jacobian(fit), 1)
    seen = ~np.isnan(x[..., 0])
    P = 5 + 6 * views + 3 * points - 7
    return {
        "views": views, "points": points, "seen_share": round(float(seen.mean()), 4),
        "dropped": fit.dropped, "valid": fit.valid, "iterations": fit.iterations,
        "rms_px": round(fit.rms, 4), "kappa": round(fit.kappa, 1),
        "adjust_s": round(t_fit, 3), "covariance_s": round(t_cov, 3), "jacobian_s": round(t_jac, 3),
        "adjust_peak_mib": round(fit_mib, 1), "covariance_peak_mib": round(cov_mib, 1),
        "jacobian_peak_mib": round(jac_mib, 1), "max_rss_mib": round(rss_mib, 1),
        "dense_jacobian_gib_not_run": round(2 * views * points * P * 8 / 2.0**30, 1),
    }


def _capture_subprocess(views: int, points: int) -> dict[str, Any]:
    done = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--capture", str(views), str(points)],
        capture_output=True, text=True, check=True,
    )
    return dict(json.loads(done.stdout))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/bundle.py")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--capture", nargs=2, type=int, metavar=("VIEWS", "POINTS"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.capture:
        print(json.dumps(_capture(*args.capture)))
        return 0
    size = SIZES["quick" if args.quick else "full"]
    rounds = size["rounds"]
    out: dict[str, Any] = {"rounds": rounds, "blas_threads": 1}
    out["capture"] = _capture_subprocess(*size["capture"])
    with threadpool_limits(1):
        out.update(_rigs(rounds))
        out["draws"] = _draws(size["draws"], rounds)
        out["points"] = _points(size["points"], rounds)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
