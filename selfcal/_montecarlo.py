"""Batched, chunked, threaded Monte Carlo of both condition numbers (paper sections 4 and 5).

One chunk of trials goes simulate -> coefficient matrices -> row normalisation -> singular
values -> condition numbers, with no Python loop per trial, by one of two backends:

* ``"c"``: the fused chain (:mod:`selfcal._fused`, C printed from the SymPy derivation): the
  blocks, the normalisation and the singular values (preconditioned one-sided Jacobi) per
  trial, many trials side by side in SIMD lanes;
* ``"numpy"``: the reference pipeline, the generated kernels (:func:`selfcal.kruppa_matrix`,
  :func:`selfcal.quadric_matrix`) -> :func:`selfcal.row_normalize` -> one batched LAPACK SVD
  per matrix.

``"auto"`` (the default, or the ``SELFCAL_BACKEND`` environment variable) takes C where the
chain builds (a C compiler and cffi), NumPy otherwise. Chunks bound the memory and run on a
thread pool: the C chain, numpy's elementwise loops and its batched SVD release the GIL.

With ``backend="numpy"``, trial ``j``'s numbers are bitwise those of the reference pipeline on
``sim = simulate(n_images, ..., seed, experiment=experiment)``'s trial ``j``,
``condition_number(row_normalize(kruppa_matrix(sim.F, sim.e, s)), kind)`` (and
``quadric_matrix(sim.P, s')`` for B); with ``backend="c"`` its blocks are those bits too and
its singular values agree with LAPACK's to a few ulp of sigma_1 (``tests/test_fused.py``).
Either way the numbers do not depend on the chunking or the threads
(``tests/test_montecarlo.py`` checks both). The matrices' checks (a pure translation, a zero
or non-finite row raise a ``ValueError``) are the reference functions' own; the fast path
leaves out only work that is redundant here:

* the arguments are validated once, up front (by :func:`selfcal.simulate` on one trial), not
  once per chunk;
* the motion is built with :func:`selfcal.simulate`'s own operations in the same order, less
  the absolute dual quadric (unused) and the orthonormality check of the rotations it has just
  built by Rodrigues' formula (``check_rotations``, run twice there, costs about half of the
  simulation);
* each matrix gets one singular value decomposition, shared by the ``plain`` and
  ``effective`` kinds.
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._fused import fused_chain, resolve_backend
from selfcal._generated_chain import STATUS
from selfcal._geometry import (
    cross_matrix,
    epipole_from_motion,
    homography_from_plane,
    inverse_intrinsics,
    kruppa_scale_from_intrinsics,
    rotation_from_axis_angle,
)
from selfcal._linalg import CONDITION_KINDS, FIXED_COLUMN, row_normalize
from selfcal._matrices import PURE_TRANSLATION_TOL, kruppa_matrix, quadric_matrix
from selfcal._random import BLOCK_TRIALS
from selfcal._simulate import (
    _draw_plane,
    _motion_draws,
    _perturbed,
    image_pairs,
    pair_motions,
    scale_noise_draws,
    simulate,
)
from selfcal._validation import distinct_names, positive_int

__all__ = ["monte_carlo", "monte_carlo_noise_levels", "DEFAULT_CHUNK_TRIALS", "METHODS", "MOTION_PARAMETERS"]

#: Trials per chunk: one random block (a chunk then draws exactly the numbers it uses). A chunk's
#: matrices take about 1.5 kB per 3-image trial and 3.9 kB per 6-image trial, so with the
#: temporaries a chunk stays within a core's L2 cache and memory is bounded whatever the number
#: of trials; measured on the 2-core machine, 1024 was as fast as or faster than 256..4096 for 3
#: and 6 images. The fixed cost of a chunk (about 1300 Python-level calls and six random
#: generators, ~0.8 ms measured) is ~5 % of a 3-image chunk.
DEFAULT_CHUNK_TRIALS = BLOCK_TRIALS

#: The two methods: Kruppa's A(s) (6 unknowns) and the dual quadric's B(s') (10 unknowns).
METHODS = ("kruppa", "quadric")

#: Keyword arguments of :func:`selfcal.simulate` that :func:`monte_carlo` passes through: the
#: ones the fast path (:func:`_motion`) implements. Listed, not read off simulate's signature, so
#: a parameter added to simulate is refused here until the fast path honours it
#: (``tests/test_montecarlo.py`` compares this list with the signature).
MOTION_PARAMETERS = ("K", "a", "d", "angle_range", "translation_scale", "translation_law", "pairs")
#: simulate's motion-family parameters: the fast path accepts only their defaults (general
#: motions) and refuses a critical family with a clear error.
FAMILY_PARAMETERS = ("motion", "departure")

#: simulate's defaults, for the plane parameters a and d a chunk needs.
_SIMULATE_DEFAULTS = {name: p.default for name, p in inspect.signature(simulate).parameters.items()}

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class _Plan:
    """Everything a chunk needs, validated once."""

    n_images: int
    seed: int
    experiment: str
    K: NDArray[np.float64]
    a: Any
    d: Any
    angle_low: float
    angle_high: float
    translation_scale: float
    translation_law: str
    pairs: str
    scale_noise: float
    noise_law: str
    normalize: bool
    kinds: tuple[str, ...]
    methods: tuple[str, ...]
    #: "c" (the fused chain) or "numpy" (the reference pipeline)
    backend: str
    #: per-run constants, computed once: K^-1, the Kruppa scale and (for a fixed plane) H
    K_inverse: NDArray[np.float64]
    kruppa_scale: NDArray[np.float64]
    H: NDArray[np.float64] | None


def _motion(plan: _Plan, start: int, stop: int) -> dict[str, Any]:
    """F, e, s, P, s' of trials start..stop-1: the operations of :func:`selfcal.simulate` and
    :func:`selfcal.simulation_from_motion`, in the same order (``tests/test_montecarlo.py``
    checks the results are bitwise equal), less what a Monte Carlo run does not need: the
    absolute dual quadric, the orthonormality check of the rotations just built by Rodrigues'
    formula (``check_rotations``, run twice there, costs about half of the simulation) and the
    checks that continuous random draws cannot trip (a zero translation, two images with one
    centre for ``pairs="all"``); a zero row would still be caught by the row normalisation."""
    seed, experiment = plan.seed, plan.experiment
    axes, angles, t = _motion_draws(
        plan.n_images,
        seed,
        experiment,
        plan.angle_low,
        plan.angle_high,
        plan.translation_scale,
        plan.translation_law,
        start,
        stop,
    )
    R = rotation_from_axis_angle(axes, angles)
    K = plan.K
    out: dict[str, Any] = {}
    if "kruppa" in plan.methods:
        if plan.pairs == "first":
            R_pair, t_pair = R, t
        else:
            R_pair, t_pair, *_ = pair_motions(R, t, image_pairs(plan.n_images, "all"))
        Kinv = plan.K_inverse
        out["F"] = np.swapaxes(Kinv, -1, -2) @ cross_matrix(t_pair) @ R_pair @ Kinv
        out["e"] = epipole_from_motion(K, t_pair)
        out["s"] = np.broadcast_to(plan.kruppa_scale, out["F"].shape[:-2])
    if "quadric" in plan.methods:
        if plan.H is not None:
            H = plan.H
        else:
            a = _draw_plane(plan.a, "a", seed, experiment, start, stop, (3,))
            d = _draw_plane(plan.d, "d", seed, experiment, start, stop, ())
            H = homography_from_plane(K, a, d)
        Hb = H if H.ndim == 2 else H[:, None]
        Rt = np.concatenate([R, np.broadcast_to(t[..., None], R.shape[:-1] + (1,))], axis=-1)
        out["P"] = K @ Rt @ Hb
        out["s_quadric"] = np.ones(out["P"].shape[:-2])
    return out


def _ratio(num: NDArray[Any], den: NDArray[Any]) -> NDArray[np.float64]:
    """num / den with +inf where den is 0 (as :func:`selfcal.condition_number`)."""
    out = np.full(num.shape, np.inf)
    np.divide(num, den, out=out, where=den > 0)
    return out


def _conditions_from_singular_values(
    sv: NDArray[Any] | None, sv_fixed: NDArray[Any] | None, kinds: Sequence[str]
) -> dict[str, NDArray[np.float64]]:
    """The requested condition numbers from the descending singular values ``sv`` (T, c) of
    the matrices and ``sv_fixed`` (T, c - 1) of the matrices without :data:`FIXED_COLUMN`."""
    out: dict[str, NDArray[np.float64]] = {}
    if "plain" in kinds:
        assert sv is not None
        out["plain"] = _ratio(sv[..., 0], sv[..., -1])
    if "effective" in kinds:
        assert sv is not None
        out["effective"] = _ratio(sv[..., 0], sv[..., sv.shape[-1] - 2])
    if "dehomogenised" in kinds:
        assert sv_fixed is not None
        out["dehomogenised"] = _ratio(sv_fixed[..., 0], sv_fixed[..., -1])
    return out


def _conditions(M: NDArray[np.float64], kinds: Sequence[str]) -> dict[str, NDArray[np.float64]]:
    """The requested condition numbers of matrices (T, r, c), one SVD for plain + effective."""
    sv: NDArray[Any] | None = None
    sv_fixed: NDArray[Any] | None = None
    if "plain" in kinds or "effective" in kinds:
        sv = np.linalg.svd(M, compute_uv=False)
    if "dehomogenised" in kinds:
        sv_fixed = np.linalg.svd(np.delete(M, FIXED_COLUMN, axis=-1), compute_uv=False)
    return _conditions_from_singular_values(sv, sv_fixed, kinds)


def _scales(plan: _Plan, data: dict[str, Any], key: str, start: int) -> Any:
    """The scales of ``key`` ("s" or "s_quadric"), perturbed when the run has scale noise:
    pair (1, k) and camera k share the relative error z_k (the same draws). The draws are
    :func:`selfcal.perturb_scales`'s, drawn once per chunk and kept in ``data`` for the other
    noise levels and the other method."""
    s = data[key]
    if plan.scale_noise > 0:
        draws: dict[int, NDArray[np.float64]] = data.setdefault("scale_draws", {})
        trials, m = s.shape
        if m not in draws:
            draws[m] = scale_noise_draws(plan.seed, plan.experiment, "scale-noise", m, start, trials)
        s = _perturbed(np.asarray(s, dtype=np.float64), plan.scale_noise, plan.noise_law, draws[m])
    return s


def _chunk_numpy(plan: _Plan, data: dict[str, Any], start: int) -> dict[str, NDArray[np.float64]]:
    """The chunk through the reference pipeline (generated kernels, row normalisation,
    LAPACK's SVD)."""
    out: dict[str, NDArray[np.float64]] = {}
    if "kruppa" in plan.methods:
        A = kruppa_matrix(data["F"], data["e"], _scales(plan, data, "s", start))
        if plan.normalize:
            A = row_normalize(A)
        for kind, value in _conditions(A, plan.kinds).items():
            out[f"kruppa_{kind}"] = value
    if "quadric" in plan.methods:
        B = quadric_matrix(data["P"], _scales(plan, data, "s_quadric", start))
        if plan.normalize:
            B = row_normalize(B)
        for kind, value in _conditions(B, plan.kinds).items():
            out[f"quadric_{kind}"] = value
    return out


def _chunk_fused(
    plan: _Plan, data: dict[str, Any], start: int
) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.intc]]:
    """The chunk through the fused chain, and each trial's status (0: computed)."""
    chain = fused_chain()
    full = "plain" in plan.kinds or "effective" in plan.kinds
    fixed = FIXED_COLUMN if "dehomogenised" in plan.kinds else None
    out: dict[str, NDArray[np.float64]] = {}
    flagged: NDArray[np.intc] | None = None
    if "kruppa" in plan.methods:
        sv, sv_fixed, flagged = chain.kruppa(
            data["F"],
            data["e"],
            _scales(plan, data, "s", start),
            normalize=plan.normalize,
            full=full,
            fixed=fixed,
            pure_translation_tol=PURE_TRANSLATION_TOL,
        )
        for kind, value in _conditions_from_singular_values(sv, sv_fixed, plan.kinds).items():
            out[f"kruppa_{kind}"] = value
    if "quadric" in plan.methods:
        sv, sv_fixed, status = chain.quadric(
            data["P"],
            _scales(plan, data, "s_quadric", start),
            normalize=plan.normalize,
            full=full,
            fixed=fixed,
        )
        flagged = status if flagged is None else np.where(flagged != 0, flagged, status)
        for kind, value in _conditions_from_singular_values(sv, sv_fixed, plan.kinds).items():
            out[f"quadric_{kind}"] = value
    assert flagged is not None
    return out, flagged


def _chunks(plans: Sequence[_Plan], start: int, stop: int) -> list[dict[str, NDArray[np.float64]]]:
    """Trials start..stop-1 of every plan: plans that differ only in the scale noise share the
    chunk's motions and its draws of the scales' errors (:func:`_motion`, :func:`_scales`)."""
    data = _motion(plans[0], start, stop)
    return [_chunk(plan, data, start) for plan in plans]


def _chunk(plan: _Plan, data: dict[str, Any], start: int) -> dict[str, NDArray[np.float64]]:
    if plan.backend == "numpy":
        return _chunk_numpy(plan, data, start)
    out, status = _chunk_fused(plan, data, start)
    if not np.any(status):
        return out
    # a degenerate trial: the reference pipeline raises on it, with its own message
    _chunk_numpy(plan, data, start)
    j = int(np.flatnonzero(status)[0])
    raise RuntimeError(
        f"trial {start + j}: {STATUS[int(status[j])]} in the fused chain, which the NumPy"
        " chain passes; run with backend='numpy' and report this trial"
    )


_names = distinct_names


def _plan(
    n_images: int,
    seed: int,
    experiment: str,
    scale_noise: float,
    noise_law: str,
    normalize: bool,
    kinds: tuple[str, ...],
    methods: tuple[str, ...],
    first_trial: int,
    motion: dict[str, Any],
    backend: str = "numpy",
) -> _Plan:
    """The chunks' plan; :func:`selfcal.simulate` on one trial validates the seed and every
    motion parameter (one trial costs nothing)."""
    probe = simulate(n_images, 1, seed, experiment=experiment, first_trial=first_trial, **motion)
    st = probe.settings
    a, d = motion.get("a", _SIMULATE_DEFAULTS["a"]), motion.get("d", _SIMULATE_DEFAULTS["d"])
    random_plane = isinstance(a, str) or isinstance(d, str)
    return _Plan(
        n_images=n_images,
        seed=int(seed),
        experiment=experiment,
        K=probe.K,
        a=a,
        d=d,
        angle_low=float(st["angle_range"][0]),
        angle_high=float(st["angle_range"][1]),
        translation_scale=float(st["translation_scale"]),
        translation_law=st["translation_law"],
        pairs=st["pairs"],
        scale_noise=float(scale_noise),
        noise_law=noise_law,
        normalize=bool(normalize),
        kinds=kinds,
        methods=methods,
        backend=backend,
        K_inverse=inverse_intrinsics(probe.K),
        kruppa_scale=kruppa_scale_from_intrinsics(probe.K),
        H=None if random_plane else homography_from_plane(probe.K, a, d),
    )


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
    methods: Sequence[str] = METHODS,
    first_trial: int = 0,
    chunk_trials: int = DEFAULT_CHUNK_TRIALS,
    workers: int | None = None,
    progress: Progress | None = None,
    backend: str | None = None,
    **motion: Any,
) -> dict[str, Any]:
    """Per-trial condition numbers of the row-normalised A(s) and B(s') (sections 4, 5).

    Trial ``j`` of a run is ``simulate(n_images, ..., seed, experiment=experiment)``'s trial
    ``j``. With ``backend="numpy"`` its numbers are bitwise those of the reference pipeline
    ``condition_number(row_normalize(kruppa_matrix(sim.F, sim.e, s)), kind)`` (and
    ``quadric_matrix(sim.P, s')`` for B); with ``backend="c"`` the singular values come from
    the fused chain's one-sided Jacobi SVD of the same matrices, within a few ulp of
    ``sigma_1`` of LAPACK's. Either way they do not depend on ``chunk_trials`` or ``workers``,
    and the same seed gives the same bits on one machine.

    Parameters
    ----------
    n_images : int >= 3
        Images per trial.
    trials : int >= 1
        Trials; trial j's motion and noise depend only on (seed, experiment, j).
    seed : int >= 0
        Root seed.
    experiment : str
        Name keying the random streams.
    scale_noise : float >= 0
        Relative noise level of the scales (0: exact scales, C1/C3); see
        :func:`selfcal.perturb_scales`. Pair (1, k) and camera k share the same relative error.
    noise_law : {"std", "variance"}
        How the level is read: standard deviation, or variance, of the relative error.
    normalize : bool
        Row-normalise both matrices first (the paper does, remark 3).
    kinds : sequence of str
        Condition-number kinds to compute (see :data:`selfcal.CONDITION_KINDS`).
    methods : sequence of {"kruppa", "quadric"}
        Which matrices to build (default both); the keys of the other method are absent.
    first_trial : int >= 0
        Index of the first trial: ``monte_carlo(n, k, seed, first_trial=j)`` returns trials
        ``j .. j+k-1`` of the run ``monte_carlo(n, j + k, seed)``, so one long run can be split
        into pieces (e.g. over a cluster, see :func:`selfcal.run_sweep`) and concatenated.
    chunk_trials : int >= 1
        Trials per chunk (memory bound); results do not depend on it.
    workers : int >= 1, optional
        Threads over chunks (default: the number of CPUs); results do not depend on it.
    progress : callable(done, total), optional
        Called after each chunk, in trial order.
    backend : {"auto", "c", "numpy"}, optional
        The fused C chain, the NumPy reference pipeline, or (``"auto"``) C where a C compiler
        and cffi let it build, NumPy otherwise. Default: the ``SELFCAL_BACKEND`` environment
        variable, else ``"auto"``. The one used is ``settings["backend"]``.
    **motion
        Passed to :func:`selfcal.simulate`: any of :data:`MOTION_PARAMETERS` (K, a, d,
        angle_range, translation_scale, translation_law, pairs).

    Returns
    -------
    dict
        ``"{method}_{kind}"`` -> float64 array (trials,) for each method and kind (``+inf``
        where the relevant singular value is exactly 0), plus ``"settings"`` (every parameter
        that the numbers depend on, JSON-ready) and ``"seed"``.

    Raises
    ------
    ValueError
        On bad arguments (naming what was expected; ``backend="c"`` where the chain cannot be
        built, no C compiler or cffi, is one), and on a trial whose matrix has a zero or
        non-finite row (degenerate geometry), naming the trial.
    """
    return monte_carlo_noise_levels(
        n_images, trials, seed, [(scale_noise, noise_law)], experiment=experiment,
        normalize=normalize, kinds=kinds, methods=methods, first_trial=first_trial,
        chunk_trials=chunk_trials, workers=workers, progress=progress, backend=backend, **motion,
    )[0]


def _noise_level(scale_noise: Any, noise_law: Any) -> tuple[float, str]:
    if isinstance(scale_noise, bool) or not isinstance(
        scale_noise, int | float | np.floating | np.integer
    ):
        raise ValueError(f"scale_noise: expected a non-negative level but got {scale_noise!r}")
    if not (np.isfinite(scale_noise) and scale_noise >= 0):
        raise ValueError(f"scale_noise: expected a non-negative level but got {scale_noise!r}")
    if noise_law not in ("std", "variance"):
        raise ValueError(f"noise_law: expected 'std' or 'variance' but got {noise_law!r}")
    return float(scale_noise), str(noise_law)


def monte_carlo_noise_levels(
    n_images: int,
    trials: int,
    seed: int,
    levels: Sequence[tuple[float, str]],
    *,
    experiment: str = "monte_carlo",
    normalize: bool = True,
    kinds: Sequence[str] = ("plain", "effective"),
    methods: Sequence[str] = METHODS,
    first_trial: int = 0,
    chunk_trials: int = DEFAULT_CHUNK_TRIALS,
    workers: int | None = None,
    progress: Progress | None = None,
    backend: str | None = None,
    **motion: Any,
) -> list[dict[str, Any]]:
    """:func:`monte_carlo` at several noise levels of the scales, on the same motions.

    ``monte_carlo_noise_levels(n, T, seed, levels, **kw)[i]`` is
    ``monte_carlo(n, T, seed, scale_noise=levels[i][0], noise_law=levels[i][1], **kw)``, bit
    for bit: every level of a run sees the same motions and the same draws of the relative
    errors (common random numbers, :func:`selfcal.perturb_scales`), so they are simulated and
    drawn once per chunk instead of once per level (the noise curves of section 4 (2) and 5 (2)).

    Parameters
    ----------
    levels : sequence of (float >= 0, {"std", "variance"})
        The ``(scale_noise, noise_law)`` of each run, at least one.
    n_images, trials, seed, experiment, normalize, kinds, methods, first_trial, chunk_trials, \
workers, backend, **motion
        As :func:`monte_carlo`.
    progress : callable(done, total), optional
        Called after each chunk of every level, in trial order.

    Returns
    -------
    list of dict
        One :func:`monte_carlo` result per level, in the order of ``levels``.
    """
    if isinstance(levels, str | bytes) or not isinstance(levels, Sequence) or not levels:
        raise ValueError(
            f"levels: expected a non-empty sequence of (scale_noise, noise_law) but got {levels!r}"
        )
    for pair in levels:
        if not (isinstance(pair, tuple | list) and len(pair) == 2):
            raise ValueError(f"levels: expected (scale_noise, noise_law) pairs but got {pair!r}")
    n_images = positive_int(n_images, "n_images", 3)
    trials = positive_int(trials, "trials", 1)
    first_trial = positive_int(first_trial, "first_trial", 0)
    chunk_trials = positive_int(chunk_trials, "chunk_trials", 1)
    if workers is not None:
        workers = positive_int(workers, "workers", 1)
    kinds = _names(kinds, "kinds", tuple(CONDITION_KINDS))
    methods = _names(methods, "methods", METHODS)
    noise = [_noise_level(level, law) for level, law in levels]
    if motion.get("motion", "general") != "general" or motion.get("departure", 0) != 0:
        raise ValueError(
            "motion: the batched Monte Carlo draws general motions only but got motion ="
            f" {motion.get('motion', 'general')!r}, departure = {motion.get('departure', 0)!r};"
            " use selfcal.simulate(..., motion=, departure=) for the critical families"
        )
    motion = {k: v for k, v in motion.items() if k not in FAMILY_PARAMETERS}
    unknown = sorted(set(motion) - set(MOTION_PARAMETERS))
    if unknown:
        raise ValueError(
            f"motion: expected keyword arguments from {list(MOTION_PARAMETERS)} but got {unknown}"
        )
    if progress is not None and not callable(progress):
        raise ValueError(f"progress: expected a callable(done, total) but got {progress!r}")
    backend = resolve_backend(backend)
    base = _plan(
        n_images, seed, experiment, 0.0, "std", normalize, kinds, methods, first_trial, motion, backend
    )
    plans = [replace(base, scale_noise=level, noise_law=law) for level, law in noise]
    stop = first_trial + trials
    bounds = [(lo, min(lo + chunk_trials, stop)) for lo in range(first_trial, stop, chunk_trials)]
    workers = min(workers or os.cpu_count() or 1, len(bounds))
    results = [{f"{m}_{k}": np.empty(trials) for m in methods for k in kinds} for _ in plans]

    def store(lo: int, hi: int, parts: list[dict[str, NDArray[np.float64]]], done: int) -> None:
        for result, part in zip(results, parts, strict=True):
            for key, value in part.items():
                result[key][lo - first_trial : hi - first_trial] = value
        if progress is not None:
            progress(done, trials)

    done = 0
    if workers == 1:
        for lo, hi in bounds:
            done += hi - lo
            store(lo, hi, _chunks(plans, lo, hi), done)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(_chunks, plans, lo, hi) for lo, hi in bounds]
            try:
                for (lo, hi), future in zip(bounds, futures, strict=True):
                    done += hi - lo
                    store(lo, hi, future.result(), done)
            except BaseException:
                for future in futures:
                    future.cancel()
                raise
    outs: list[dict[str, Any]] = []
    for result, (level, law) in zip(results, noise, strict=True):
        out: dict[str, Any] = dict(result)
        out["seed"] = int(seed)
        out["settings"] = {
            "n_images": n_images,
            "trials": trials,
            "first_trial": first_trial,
            "experiment": experiment,
            "scale_noise": level,
            "noise_law": law,
            "normalize": bool(normalize),
            "kinds": list(kinds),
            "methods": list(methods),
            "backend": backend,
            **{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in motion.items()},
        }
        outs.append(out)
    return outs
