"""Batched, chunked, threaded Monte Carlo of both condition numbers (paper sections 4 and 5)."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._linalg import CONDITION_KINDS, condition_number, row_normalize
from selfcal._matrices import kruppa_matrix, quadric_matrix
from selfcal._random import BLOCK_TRIALS
from selfcal._simulate import perturb_scales, simulate
from selfcal._validation import positive_int

__all__ = ["monte_carlo", "DEFAULT_CHUNK_TRIALS", "METHODS"]

#: Trials per chunk: a multiple of the random-block size; 8 blocks of 3-image trials keep a
#: chunk's arrays near 10 MB, so memory stays bounded whatever the number of trials.
DEFAULT_CHUNK_TRIALS = 8 * BLOCK_TRIALS

METHODS = ("kruppa", "quadric")

Progress = Callable[[int, int], None]


def _chunk(
    n_images: int,
    seed: int,
    start: int,
    stop: int,
    experiment: str,
    scale_noise: float,
    noise_law: str,
    normalize: bool,
    kinds: Sequence[str],
    motion: dict[str, Any],
) -> dict[str, NDArray[np.float64]]:
    sim = simulate(
        n_images, stop - start, seed, experiment=experiment, first_trial=start, **motion
    )
    s, s_quadric = sim.s, sim.s_quadric
    if scale_noise > 0:
        # pair (1, k) and camera k share the relative error z_k: the same perturbation for both
        kw = dict(seed=seed, experiment=experiment, law=noise_law, first_trial=start)
        s = perturb_scales(s, scale_noise, **kw)  # type: ignore[arg-type]
        s_quadric = perturb_scales(s_quadric, scale_noise, **kw)  # type: ignore[arg-type]
    A = kruppa_matrix(sim.F, sim.e, s)
    B = quadric_matrix(sim.P, s_quadric)
    if normalize:
        A, B = row_normalize(A), row_normalize(B)
    out: dict[str, NDArray[np.float64]] = {}
    for name, M in (("kruppa", A), ("quadric", B)):
        for kind in kinds:
            out[f"{name}_{kind}"] = condition_number(M, kind)  # type: ignore[arg-type]
    return out


def monte_carlo(
    n_images: int,
    trials: int,
    seed: int,
    *,
    experiment: str = "monte_carlo",
    scale_noise: float = 0.0,
    noise_law: str = "std",
    normalize: bool = True,
    kinds: Sequence[str] = ("plain", "effective"),
    chunk_trials: int = DEFAULT_CHUNK_TRIALS,
    workers: int | None = None,
    progress: Progress | None = None,
    **motion: Any,
) -> dict[str, Any]:
    """Per-trial condition numbers of the row-normalised A(s) and B(s') (sections 4, 5).

    Parameters
    ----------
    n_images : int >= 3
        Images per trial.
    trials : int >= 1
        Trials; trial j's motion and noise depend only on (seed, experiment, j).
    seed : int
        Root seed.
    experiment : str
        Name keying the random streams.
    scale_noise : float
        Relative noise level of the scales (0: exact scales, C1/C3); see
        :func:`selfcal.perturb_scales`.
    noise_law : {"std", "variance"}
        How the level is read: standard deviation, or variance, of the relative error.
    normalize : bool
        Row-normalise both matrices first (the paper does, remark 3).
    kinds : sequence of str
        Condition-number kinds to compute (see :data:`selfcal.CONDITION_KINDS`).
    chunk_trials : int
        Trials per chunk (memory bound); results do not depend on it.
    workers : int, optional
        Threads over chunks (default: the number of CPUs); results do not depend on it.
    progress : callable(done, total), optional
        Called after each chunk.
    **motion
        Passed to :func:`selfcal.simulate` (K, a, d, angle_range, translation_scale, ...).

    Returns
    -------
    dict
        ``"{method}_{kind}"`` -> float64 array (trials,) for method in ("kruppa", "quadric") and
        each kind, plus ``"settings"`` (every parameter) and ``"seed"``.
    """
    n_images = positive_int(n_images, "n_images", 3)
    trials = positive_int(trials, "trials", 1)
    chunk_trials = positive_int(chunk_trials, "chunk_trials", 1)
    for kind in kinds:
        if kind not in CONDITION_KINDS:
            raise ValueError(f"kinds: expected kinds from {sorted(CONDITION_KINDS)} but got {kind!r}")
    if not (np.isfinite(scale_noise) and scale_noise >= 0):
        raise ValueError(f"scale_noise: expected a non-negative level but got {scale_noise!r}")
    bounds = [(lo, min(lo + chunk_trials, trials)) for lo in range(0, trials, chunk_trials)]
    args = (experiment, float(scale_noise), noise_law, bool(normalize), tuple(kinds), motion)
    workers = workers or os.cpu_count() or 1
    results: list[dict[str, NDArray[np.float64]]] = [{} for _ in bounds]
    done = 0
    if workers == 1 or len(bounds) == 1:
        for i, (lo, hi) in enumerate(bounds):
            results[i] = _chunk(n_images, seed, lo, hi, *args)
            done += hi - lo
            if progress:
                progress(done, trials)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(_chunk, n_images, seed, lo, hi, *args) for lo, hi in bounds]
            for i, future in enumerate(futures):
                results[i] = future.result()
                done += bounds[i][1] - bounds[i][0]
                if progress:
                    progress(done, trials)
    out: dict[str, Any] = {
        key: np.concatenate([r[key] for r in results]) for key in results[0]
    }
    out["seed"] = int(seed)
    out["settings"] = {
        "n_images": n_images,
        "trials": trials,
        "experiment": experiment,
        "scale_noise": float(scale_noise),
        "noise_law": noise_law,
        "normalize": bool(normalize),
        "kinds": list(kinds),
        **{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in motion.items()},
    }
    return out
