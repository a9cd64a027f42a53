"""The statistics every verdict of the audit signs with: intervals, ties and multiplicity.

The paper's claims compare two methods over 100 random trials (sections 4 and 5). Read as a
statistician would, a comparison is decided only where its interval says so:

- A share of trials (e.g. the share with cond(B) > cond(A)) carries a Wilson score interval; a
  method wins only if the interval lies wholly on its side of 1/2, otherwise the cell is a tie.
  "Changes hands" needs two cells with intervals on opposite sides of 1/2.
- Two shares differ only if their intervals are disjoint (a conservative comparison).
- An "in every trial" claim reports its count and the one-sided Clopper-Pearson upper bound on
  the rate of trials where it fails (0 of 100: below 3.0 % at 95 %, the rule of three).
- Many cells of one claim are corrected together with Holm's step-down procedure on the score
  tests' p-values; the adjusted decision is shown beside the raw one.
- Means, spreads and medians carry paired percentile bootstrap intervals (both methods see the
  same motions), resampled with index draws keyed by (seed, experiment) (selfcal._random). The
  percentile bounds are order statistics taken symmetrically (the k-th smallest and the k-th
  largest resample), so that negating a difference mirrors its interval exactly.
- A trial without an estimate (a failure) is the largest error, +inf, in every statistic of
  errors: medians and differences keep every trial, and the pairs stay pairs.
- Where the trials of a pooled share are not independent (the same geometry at several noise
  levels), the share's interval resamples whole geometries (:func:`clustered_share_interval`).

Every decision is symmetric in the two methods: swapping the labels and replacing each share by
one minus itself mirrors the decision exactly (computed on the smaller count and mirrored).
References: E. B. Wilson (1927), JASA 22; C. J. Clopper and E. S. Pearson (1934), Biometrika
26; S. Holm (1979), Scand. J. Statist. 6; B. Efron and R. Tibshirani, An Introduction to the
Bootstrap (1993), ch. 13.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from selfcal._random import trial_draws
from selfcal.audit._resampling import resampled_medians

__all__ = [
    "CONFIDENCE",
    "FAMILY_LEVEL",
    "MEDIAN_RESAMPLES",
    "bootstrap_interval",
    "Side",
    "wilson_interval",
    "share_test",
    "share_record",
    "changes_hands",
    "shares_differ",
    "failure_upper_bound",
    "clopper_pearson_interval",
    "failure_record",
    "MIRROR_SIDE",
    "holm_adjusted",
    "holm_sides",
    "bootstrap_indices",
    "percentile_bounds",
    "errors_with_failures",
    "paired_bootstrap_interval",
    "paired_median_difference",
    "median_rows",
    "clustered_share_interval",
    "side_of_interval",
    "bootstrap_z_p_value",
]

#: Two-sided level of every interval of the audit (one-sided for failure-rate bounds).
CONFIDENCE = 0.95
#: Family-wise error rate of Holm's procedure across the cells of one claim.
FAMILY_LEVEL = 1 - CONFIDENCE

#: Bootstrap resamples for medians: the Monte Carlo error of a 2.5 % percentile bound from 1000
#: resamples is about 0.5 % of the bootstrap spread, below the two digits the report shows.
MEDIAN_RESAMPLES = 1000

#: Which side of 1/2 a share's interval lies on: "above", "below", or "tie" (it contains 1/2).
Side = Literal["above", "below", "tie"]

#: The side of a share or difference once the two methods swap labels.
MIRROR_SIDE: dict[str, Side] = {"above": "below", "below": "above", "tie": "tie"}
_MIRROR = MIRROR_SIDE


def _check_count(count: int, trials: int) -> None:
    if isinstance(count, bool) or isinstance(trials, bool):
        raise TypeError(f"count, trials: expected integers but got {count!r}, {trials!r}")
    if int(count) != count or int(trials) != trials:
        raise TypeError(f"count, trials: expected integers but got {count!r}, {trials!r}")
    if trials < 1 or not 0 <= count <= trials:
        raise ValueError(
            f"count, trials: expected 0 <= count <= trials and trials >= 1 but got"
            f" {count}, {trials}"
        )


def _z(confidence: float) -> float:
    if not 0 < confidence < 1:
        raise ValueError(f"confidence: expected a level in (0, 1) but got {confidence!r}")
    return float(stats.norm.ppf(1 - (1 - confidence) / 2))


def _wilson_low_half(count: int, trials: int, z: float) -> tuple[float, float]:
    p = count / trials
    z2 = z * z / trials
    centre = (p + z2 / 2) / (1 + z2)
    half = z * np.sqrt(p * (1 - p) / trials + z2 / (4 * trials)) / (1 + z2)
    return max(0.0, float(centre - half)), min(1.0, float(centre + half))


def wilson_interval(count: int, trials: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval of a binomial share ``count / trials``.

    Parameters
    ----------
    count, trials : int
        Successes and trials, ``0 <= count <= trials``, ``trials >= 1``.
    confidence : float
        Two-sided level (default :data:`CONFIDENCE`).

    Returns
    -------
    (low, high) : floats in [0, 1]
        Computed on the smaller of ``count`` and ``trials - count`` and mirrored, so that
        ``wilson_interval(n - k, n) == (1 - high, 1 - low)`` exactly.
    """
    _check_count(count, trials)
    z = _z(confidence)
    if 2 * count > trials:
        low, high = _wilson_low_half(trials - count, trials, z)
        return 1.0 - high, 1.0 - low
    return _wilson_low_half(count, trials, z)


def share_test(count: int, trials: int, confidence: float = CONFIDENCE) -> tuple[Side, float]:
    """Side of 1/2 of the share's Wilson interval, and the two-sided score-test p-value.

    The Wilson interval is the inversion of the score test of p = 1/2, so the interval excludes
    1/2 exactly when the p-value is below ``1 - confidence``; the side is decided from the
    smaller count and mirrored (no asymmetry such as ``>`` against ``>=``).
    """
    _check_count(count, trials)
    small = min(count, trials - count)
    z = abs(small - trials / 2) / np.sqrt(trials / 4)
    p_value = float(2 * stats.norm.sf(z))
    _, high = _wilson_low_half(small, trials, _z(confidence))
    side: Side = "below" if high < 0.5 else "tie"
    return (_MIRROR[side] if 2 * count > trials else side), p_value


def share_record(count: int, trials: int, confidence: float = CONFIDENCE) -> dict[str, Any]:
    """JSON record of a share: count, trials, share, Wilson interval, side of 1/2, p-value."""
    low, high = wilson_interval(count, trials, confidence)
    side, p_value = share_test(count, trials, confidence)
    return {
        "count": int(count),
        "trials": int(trials),
        "share": count / trials,
        "interval": [low, high],
        "side": side,
        "p_value": p_value,
    }


def changes_hands(sides: Sequence[str]) -> bool:
    """True if some cell's interval lies above 1/2 and another's below (a tie is neither)."""
    return "above" in sides and "below" in sides


def shares_differ(a: tuple[int, int], b: tuple[int, int], confidence: float = CONFIDENCE) -> bool:
    """True if the Wilson intervals of two shares ``(count, trials)`` are disjoint."""
    lo_a, hi_a = wilson_interval(*a, confidence)
    lo_b, hi_b = wilson_interval(*b, confidence)
    return bool(hi_a < lo_b or hi_b < lo_a)


def clopper_pearson_interval(
    count: int, trials: int, confidence: float = CONFIDENCE
) -> tuple[float, float]:
    """Two-sided exact binomial (Clopper-Pearson) interval of the share ``count / trials``."""
    _check_count(count, trials)
    alpha = 1 - confidence
    low = 0.0 if count == 0 else float(stats.beta.ppf(alpha / 2, count, trials - count + 1))
    high = 1.0 if count == trials else float(stats.beta.ppf(1 - alpha / 2, count + 1, trials - count))
    return low, high


def failure_upper_bound(failures: int, trials: int, confidence: float = CONFIDENCE) -> float:
    """One-sided Clopper-Pearson upper bound on a failure rate from ``failures`` of ``trials``.

    For 0 failures it is ``1 - (1 - confidence)^(1/trials)``, about 3 / trials at 95 % (the rule
    of three): 0 failures in 100 trials support a failure rate below 3.0 %, no less.
    """
    _check_count(failures, trials)
    if not 0 < confidence < 1:
        raise ValueError(f"confidence: expected a level in (0, 1) but got {confidence!r}")
    if failures == trials:
        return 1.0
    return float(stats.beta.ppf(confidence, failures + 1, trials - failures))


def failure_record(failures: int, trials: int, confidence: float = CONFIDENCE) -> dict[str, Any]:
    """JSON record of a cell's failures (trials without an estimate): the count, the trials,
    the rate and its Wilson interval, printed beside the cell's error statistic."""
    low, high = wilson_interval(failures, trials, confidence)
    return {
        "failures": int(failures),
        "trials": int(trials),
        "rate": failures / trials,
        "interval": [low, high],
    }


def holm_adjusted(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (family-wise error control), in the input order."""
    p = np.asarray(p_values, dtype=float)
    if p.size == 0:
        return []
    if np.any(~np.isfinite(p)) or np.any((p < 0) | (p > 1)):
        raise ValueError(f"p_values: expected probabilities in [0, 1] but got {p.tolist()}")
    order = np.argsort(p, kind="stable")
    m = p.size
    scaled = (m - np.arange(m)) * p[order]
    adjusted_sorted = np.minimum(np.maximum.accumulate(scaled), 1.0)
    out = np.empty(m)
    out[order] = adjusted_sorted
    return out.tolist()


def holm_sides(
    sides: Sequence[str], p_values: Sequence[float], level: float = FAMILY_LEVEL
) -> list[Side]:
    """The sides that survive Holm's correction at family-wise ``level``; the rest are ties."""
    adjusted = holm_adjusted(p_values)
    return [
        (s if s != "tie" and q < level else "tie")  # type: ignore[misc]
        for s, q in zip(sides, adjusted, strict=True)
    ]


def bootstrap_indices(seed: int, experiment: str, trials: int, resamples: int) -> NDArray[np.intp]:
    """Resampled trial indices (resamples, trials), keyed by (seed, experiment) and reproducible.

    Row r resamples the trials with replacement; the draws come from selfcal._random under the
    stream "indices", so reruns with the same seed are identical. The array is read-only (the
    resampled statistics may keep its counts, :mod:`selfcal.audit._resampling`).
    """
    draws = trial_draws(seed, experiment, "indices", 0, (trials,), 0, resamples, "uniform")
    idx = np.minimum((draws * trials).astype(np.intp), trials - 1)
    idx.flags.writeable = False
    return idx


Statistic = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def percentile_bounds(
    values: NDArray[np.float64], confidence: float = CONFIDENCE
) -> tuple[float, float]:
    """Percentile bounds of resampled ``values`` at two-sided ``confidence``, symmetric.

    The bounds are the k-th smallest and the k-th largest value with k = floor((R - 1) alpha / 2)
    of R values (order statistics, no interpolation: infinite values stay infinite and never
    make a NaN), so that ``percentile_bounds(-v) == (-high, -low)`` exactly. NaN values (an
    undefined resample) are left out; (-inf, inf) if none is defined.
    """
    v = np.asarray(values, dtype=float).ravel()
    v = np.sort(v[~np.isnan(v)])
    if v.size == 0:
        return -np.inf, np.inf
    alpha = 1 - confidence
    if not 0 < alpha < 1:
        raise ValueError(f"confidence: expected a level in (0, 1) but got {confidence!r}")
    k = int(np.floor((v.size - 1) * alpha / 2))
    return float(v[k]), float(v[v.size - 1 - k])


def errors_with_failures(errors: NDArray[np.float64]) -> NDArray[np.float64]:
    """Errors with every failure (NaN, +-inf: no estimate) as +inf, the largest error."""
    e = np.asarray(errors, dtype=float)
    return np.where(np.isfinite(e), e, np.inf)


def paired_bootstrap_interval(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    statistic: Statistic,
    idx: NDArray[np.intp],
    confidence: float = CONFIDENCE,
) -> tuple[float, float, float]:
    """Estimate and percentile interval of ``statistic(b) - statistic(a)`` over paired trials.

    ``statistic`` maps an array (..., trials) to (...) (e.g. a median over the last axis); both
    methods are resampled with the same rows of ``idx`` (the same motions and scale errors).
    A resample whose difference is undefined (NaN: both statistics infinite) has none; the
    bounds are :func:`percentile_bounds` of the others ((-inf, inf) if none is defined).
    Returns (estimate, low, high).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(
            f"a, b: expected two 1-d arrays of one length but got {a.shape}, {b.shape}"
        )
    with np.errstate(invalid="ignore"):
        estimate = float(statistic(b[None, :])[0] - statistic(a[None, :])[0])
        if statistic is median_rows:
            medians = resampled_medians(np.stack([a, b], axis=1), idx)
            d = medians[:, 1] - medians[:, 0]
        else:
            d = statistic(b[idx]) - statistic(a[idx])
    low, high = percentile_bounds(d, confidence)
    return estimate, low, high


def median_rows(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The median over the last axis; as the statistic of :func:`bootstrap_interval` or
    :func:`paired_bootstrap_interval`, its resamples are taken in one pass
    (:func:`selfcal.audit._resampling.resampled_medians`, the same bits)."""
    return np.asarray(np.median(x, axis=-1), dtype=float)


def paired_median_difference(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    idx: NDArray[np.intp],
    confidence: float = CONFIDENCE,
) -> tuple[float, float, float]:
    """``median(b) - median(a)`` of paired errors, a failure counted as the largest error.

    Failures (NaN or infinite) become +inf in both arrays (:func:`errors_with_failures`), so a
    method that fails in more trials has the larger median, every trial stays in, and the pairs
    stay pairs. A resample in which both medians are +inf has no difference. Returns (estimate,
    low, high); the estimate is NaN when both medians are +inf, and a bound may be infinite.
    """
    return paired_bootstrap_interval(
        errors_with_failures(a), errors_with_failures(b), median_rows, idx, confidence
    )


def clustered_share_interval(
    hits: NDArray[np.float64],
    rows: NDArray[np.float64],
    idx: NDArray[np.intp],
    confidence: float = CONFIDENCE,
) -> tuple[float, float, float]:
    """Share ``sum(hits) / sum(rows)`` pooled over clusters, with a cluster bootstrap interval.

    Parameters
    ----------
    hits, rows : arrays (clusters,)
        Per cluster (a geometry, seen at several noise levels), the rows that count and the
        rows judged. The rows of one cluster are not independent of each other, the clusters
        are: the interval resamples whole clusters (rows of ``idx``, (resamples, clusters)).

    Returns
    -------
    (share, low, high)
    """
    h = np.asarray(hits, dtype=float)
    n = np.asarray(rows, dtype=float)
    if h.shape != n.shape or h.ndim != 1 or np.any(h < 0) or np.any(h > n):
        raise ValueError(
            f"hits, rows: expected two 1-d arrays with 0 <= hits <= rows but got {h.tolist()},"
            f" {n.tolist()}"
        )
    if n.sum() <= 0:
        raise ValueError("rows: expected at least one judged row but got none")
    with np.errstate(invalid="ignore", divide="ignore"):
        shares = h[idx].sum(axis=-1) / n[idx].sum(axis=-1)
    low, high = percentile_bounds(shares, confidence)
    return float(h.sum() / n.sum()), low, high


def side_of_interval(low: float, high: float, reference: float = 0.0) -> Side:
    """ "above" / "below" if the interval lies wholly above / below ``reference``, else "tie"."""
    if low > reference:
        return "above"
    if high < reference:
        return "below"
    return "tie"


def bootstrap_interval(
    x: NDArray[np.float64],
    statistic: Statistic,
    idx: NDArray[np.intp],
    confidence: float = CONFIDENCE,
) -> tuple[float, float, float]:
    """Estimate and percentile bootstrap interval (:func:`percentile_bounds`) of ``statistic``
    over the trials ``x``; (NaN, NaN) bounds if no resample defines the statistic."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"x: expected a 1-d array of trials but got shape {x.shape}")
    with np.errstate(invalid="ignore", divide="ignore"):
        estimate = float(statistic(x[None, :])[0])
        if statistic is median_rows:
            values = resampled_medians(x[:, None], idx)[:, 0]
        else:
            values = np.asarray(statistic(x[idx]), dtype=float)
    if np.all(np.isnan(values)):
        return estimate, float("nan"), float("nan")
    low, high = percentile_bounds(values, confidence)
    return estimate, low, high


def bootstrap_z_p_value(estimate: float, replicates: NDArray[np.float64]) -> float:
    """Two-sided p-value of ``estimate = 0`` from its bootstrap standard error (z-test).

    Used for multiplicity corrections, which need p-values far below what the percentile tails
    of a few hundred resamples resolve; the decisions themselves keep the percentile intervals.
    """
    se = float(np.std(replicates, ddof=1))
    if se == 0.0:
        return 1.0 if estimate == 0 else 0.0
    return float(2 * stats.norm.sf(abs(estimate) / se))
