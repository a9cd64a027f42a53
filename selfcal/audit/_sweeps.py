"""Shared measurement machinery of the audit: settings grids, runs, ordering statistics.

Every experiment varies one open choice at a time around the default (one-factor-at-a-time),
always on the same motions (the random streams are keyed by the experiment name and the trial,
not by the setting), so a change across a row of a table is the effect of that choice alone.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Iterator
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._montecarlo import monte_carlo, monte_carlo_noise_levels
from selfcal._validation import EPS
from selfcal.audit._config import ANGLE_RANGES, KINDS, PLANES, AuditConfig
from selfcal.audit._timings import CLOCK, timed_call

__all__ = [
    "Setting",
    "ROUNDING_FLOOR_COND",
    "settings_grid",
    "run",
    "run_point",
    "run_noise_levels_point",
    "run_points",
    "ordering_cell",
    "at_rounding_level",
    "execution",
    "local_workers",
]

#: Where runs execute: None (this process, monte_carlo's own threads), an open Dask client or a
#: local process pool (concurrent.futures.Executor).
_CLIENT: list[Any] = [None]


@contextlib.contextmanager
def execution(client: Any) -> Iterator[None]:
    """Send every sweep of :func:`run_points` to ``client``: a Dask client (through
    ``selfcal._executor.run_sweep``) or a local ``concurrent.futures`` process pool, every point
    of a sweep submitted at once and the results gathered in task order.

    Results are identical to local runs: the draws are keyed by seed, experiment and trial.
    """
    previous = _CLIENT[0]
    _CLIENT[0] = client
    try:
        yield
    finally:
        _CLIENT[0] = previous


#: Threads of each local run (None: monte_carlo's default, the CPU count).
_WORKERS: list[int | None] = [None]


@contextlib.contextmanager
def local_workers(workers: int | None) -> Iterator[None]:
    """Run every local :func:`run` on ``workers`` threads (same results, other wall time)."""
    previous = _WORKERS[0]
    _WORKERS[0] = workers
    try:
        yield
    finally:
        _WORKERS[0] = previous


#: A condition number at or above this is rounding noise: LAPACK's SVD computes each singular
#: value with an absolute error of about p(r, c) eps sigma_1 (p a modest polynomial; 16 covers
#: the 12x10 stacks here), so sigma_min below 16 eps sigma_1 cannot be told from 0 in float64,
#: and sigma_1 / sigma_min then measures the rounding, not the matrix.
ROUNDING_FLOOR_COND = 1.0 / (16.0 * EPS)


@dataclass(frozen=True)
class Setting:
    """One point of a one-factor-at-a-time grid: ``factor`` = ``label`` via ``kwargs``."""

    factor: str
    label: str
    kwargs: dict[str, Any]

    @property
    def is_default(self) -> bool:
        return self.factor == "default"

    def to_json(self) -> dict[str, Any]:
        return {"factor": self.factor, "label": self.label, "kwargs": _jsonable(self.kwargs)}


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.floating | np.integer):
        return value.item()
    return value


def settings_grid(
    cfg: AuditConfig,
    *,
    angles: bool = True,
    translations: tuple[float, ...] | None = None,
    pairs: bool = True,
    normalisation: bool = True,
    planes: bool = True,
) -> list[Setting]:
    """The default setting and one-factor-at-a-time alternatives of every open choice."""
    grid = [Setting("default", "paper setting / natural reading", {})]
    if angles:
        for label, rng in list(ANGLE_RANGES.items())[1:]:
            grid.append(Setting("rotation angle", label, {"angle_range": rng}))
    for scale in cfg.translation_scales if translations is None else translations:
        if scale != 1.0:
            grid.append(Setting("translation scale", f"{scale:g}", {"translation_scale": scale}))
    if pairs:
        grid.append(Setting("Kruppa pairs", "all pairs (i, j)", {"pairs": "all"}))
    if normalisation:
        grid.append(Setting("row normalisation", "off", {"normalize": False}))
    if planes:
        for label, plane in list(PLANES.items())[1:]:
            grid.append(Setting("frame (a, d)", label, dict(plane)))
    return grid


def run_point(
    cfg: AuditConfig,
    experiment: str,
    setting: Setting | None = None,
    *,
    n_images: int = 3,
    **extra: Any,
) -> functools.partial[dict[str, Any]]:
    """One point of a sweep: ``monte_carlo`` with all three kinds for one setting of one
    experiment, as a task for :func:`run_points`."""
    kwargs = dict(setting.kwargs if setting else {})
    kwargs.update(extra)
    return functools.partial(
        monte_carlo, n_images, cfg.trials, cfg.seed, experiment=experiment, kinds=KINDS, **kwargs
    )


def run_noise_levels_point(
    cfg: AuditConfig,
    experiment: str,
    setting: Setting | None,
    levels: list[tuple[float, str]],
    *,
    n_images: int = 3,
) -> functools.partial[list[dict[str, Any]]]:
    """The points ``run_point(cfg, experiment, setting, scale_noise=level, noise_law=law)`` of
    every ``(level, law)`` of ``levels`` as one task: their runs, in that order, on the same
    motions simulated once (:func:`selfcal._montecarlo.monte_carlo_noise_levels`, the same
    bits)."""
    return functools.partial(
        monte_carlo_noise_levels, n_images, cfg.trials, cfg.seed, levels, experiment=experiment,
        kinds=KINDS, **(setting.kwargs if setting else {}),
    )


def run_points(tasks: list[functools.partial[Any]]) -> list[Any]:
    """The results of a sweep's points, in task order: here, one after another (each run on
    the local threads), or all submitted at once to the Dask client of :func:`execution`."""
    target = _CLIENT[0]
    if target is None:
        workers = _WORKERS[0]
        return [task() if workers is None else task(workers=workers) for task in tasks]
    if isinstance(target, Executor):  # a local process pool: one thread per task
        futures = [target.submit(timed_call, functools.partial(task, workers=1)) for task in tasks]
        results = []
        for future in futures:
            result, _, cpu = future.result()
            CLOCK.add_cpu(cpu)  # the claim's CPU spent on the pool
            results.append(result)
        return results
    from selfcal._executor import run_sweep

    return run_sweep(tasks, client=target)


def run(
    cfg: AuditConfig,
    experiment: str,
    setting: Setting | None = None,
    *,
    n_images: int = 3,
    **extra: Any,
) -> dict[str, Any]:
    """``monte_carlo`` with all three kinds for one setting of one experiment."""
    return run_points([run_point(cfg, experiment, setting, n_images=n_images, **extra)])[0]


def at_rounding_level(values: NDArray[np.float64]) -> float:
    """Fraction of condition numbers at or above :data:`ROUNDING_FLOOR_COND`."""
    return float(np.mean(values >= ROUNDING_FLOOR_COND))


def ordering_cell(result: dict[str, Any], kind: str) -> dict[str, Any]:
    """Per-trial comparison of cond(B) and cond(A) for one kind."""
    a = result[f"kruppa_{kind}"]
    b = result[f"quadric_{kind}"]
    trials = int(a.size)
    larger = int(np.sum(b > a))
    noise_a, noise_b = at_rounding_level(a), at_rounding_level(b)
    return {
        "kind": kind,
        "trials": trials,
        "quadric_larger": larger,
        "kruppa_larger": int(np.sum(b < a)),
        "fraction_quadric_larger": larger / trials,
        "median_kruppa": float(np.median(a)),
        "median_quadric": float(np.median(b)),
        "median_ratio_quadric_over_kruppa": float(np.median(b / a)),
        "rounding_level_kruppa": noise_a,
        "rounding_level_quadric": noise_b,
        # a kind whose sigma_min is rounding noise in most trials measures nothing
        "meaningful": bool(max(noise_a, noise_b) < 0.5),
    }
