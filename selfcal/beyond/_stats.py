"""Rank correlation with a stratified bootstrap confidence interval."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.stats import rankdata

from selfcal._random import generator_for

__all__ = ["stratified_spearman", "BOOTSTRAP_RESAMPLES", "CONFIDENCE"]

#: Bootstrap resamples: the Monte Carlo error of a 95% percentile bound from 1000 resamples is
#: about 0.01 in rho for the sample sizes here, below the third digit the report shows.
BOOTSTRAP_RESAMPLES = 1000

#: Two-sided level of the confidence intervals.
CONFIDENCE = 0.95


def _pooled_rank_correlation(xs: list[NDArray[Any]], ys: list[NDArray[Any]]) -> NDArray[Any]:
    """Pearson correlation of within-stratum ranks, pooled; arrays (..., n_s) per stratum."""
    num = 0.0
    sxx = 0.0
    syy = 0.0
    for x, y in zip(xs, ys, strict=True):
        rx = rankdata(x, axis=-1)
        ry = rankdata(y, axis=-1)
        rx = rx - rx.mean(axis=-1, keepdims=True)
        ry = ry - ry.mean(axis=-1, keepdims=True)
        num = num + (rx * ry).sum(axis=-1)
        sxx = sxx + (rx * rx).sum(axis=-1)
        syy = syy + (ry * ry).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(num / np.sqrt(sxx * syy))


def stratified_spearman(
    x: Any, y: Any, strata: Any, *, seed: int, key: str, clusters: Any = None
) -> dict[str, float | int | None]:
    """Spearman's rho of x and y computed within strata and pooled, with a bootstrap CI.

    Ranks are taken within each stratum (a noise level), so a predictor is not credited for
    tracking the stratum (the plain condition number rises as the noise falls); the pooled
    statistic is the Pearson correlation of the centred within-stratum ranks. +inf values
    (failures) rank last. The bootstrap resamples trials within each stratum
    (:data:`BOOTSTRAP_RESAMPLES` times, generator keyed by (seed, "beyond-bootstrap", key)).

    ``clusters`` (optional, one id per row): rows that share an id are one geometry seen in
    several strata (the same rig at every noise level). The bootstrap then resamples the
    geometries, and each resampled geometry brings its row of every stratum, so the interval
    accounts for the dependence between the strata. Every stratum must hold each id once.

    Returns
    -------
    dict
        ``rho``, ``low``, ``high`` (None where undefined: a constant variable), ``n``.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    strata = np.asarray(strata)
    if x.shape != y.shape or x.shape != strata.shape or x.ndim != 1:
        raise ValueError(
            f"x, y, strata: expected equal 1-D shapes but got {x.shape}, {y.shape}, {strata.shape}"
        )
    if np.isnan(x).any() or np.isnan(y).any():
        raise ValueError("x, y: expected no NaN (encode failures as +inf) but got NaN")
    groups = [np.flatnonzero(strata == s) for s in np.unique(strata)]
    groups = [g for g in groups if g.size >= 2]
    if not groups:
        return {"rho": None, "low": None, "high": None, "n": 0}
    rho = float(_pooled_rank_correlation([x[g] for g in groups], [y[g] for g in groups]))
    g = generator_for(seed, "beyond-bootstrap", key, 0, 0)
    bx, by = [], []
    if clusters is not None:
        ids = np.asarray(clusters)
        if ids.shape != x.shape:
            raise ValueError(f"clusters: expected shape {x.shape} but got {ids.shape}")
        # each stratum's rows in the order of its cluster ids: one row per geometry
        groups = [idx[np.argsort(ids[idx], kind="stable")] for idx in groups]
        first = np.sort(ids[groups[0]])
        if any(not np.array_equal(np.sort(ids[idx]), first) for idx in groups) or np.unique(
            first
        ).size != first.size:
            raise ValueError("clusters: expected every stratum to hold each cluster id once")
        pick = g.integers(0, first.size, size=(BOOTSTRAP_RESAMPLES, first.size))
        for idx in groups:
            bx.append(x[idx[pick]])
            by.append(y[idx[pick]])
    else:
        for idx in groups:
            pick = idx[g.integers(0, idx.size, size=(BOOTSTRAP_RESAMPLES, idx.size))]
            bx.append(x[pick])
            by.append(y[pick])
    boot = _pooled_rank_correlation(bx, by)
    boot = boot[np.isfinite(boot)]
    alpha = (1 - CONFIDENCE) / 2
    n = int(sum(idx.size for idx in groups))
    if not np.isfinite(rho) or boot.size == 0:
        return {"rho": None, "low": None, "high": None, "n": n}
    low, high = np.quantile(boot, [alpha, 1 - alpha])
    return {"rho": rho, "low": float(low), "high": float(high), "n": n}
