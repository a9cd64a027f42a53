"""Bootstrap statistics of many samples at once, from the counts of each resample.

A resample of n trials with replacement (a row of :func:`selfcal.audit._intervals.
bootstrap_indices`) is summarised by how often it draws each trial: ``counts[r, i]``. The mean
and the spread of resample r of every sample (a column of ``values``) are then sums
``counts[r] @ f(values)``, one matrix product for every resample and sample (Efron and
Tibshirani, An Introduction to the Bootstrap, 1993, ch. 6 and 23: the resampling vector),
in place of gathering ``values[idx]`` (resamples x trials) for each sample.

The spread is taken about the sample's median ``mu``: ``(n - 1) var_r = counts[r] @ (x - mu)^2
- n (m_r - mu)^2`` with ``m_r`` the resample's mean. The subtraction loses the fraction
``rho_r = n (m_r - mu)^2 / counts[r] @ (x - mu)^2`` of the digits; the resample's own mean lies
within a standard deviation of its own median, which lies near mu, so ``rho_r`` is small, and a
resample with ``rho_r`` above :data:`CANCELLATION_LIMIT` (or a sample with non-finite or
huge values) is recomputed from its gathered values. Both ways agree to rounding: the sums
are the same terms added in another order (a relative error within ``n eps`` of the sum of
their magnitudes either way, Higham, Accuracy and Stability of Numerical Algorithms, 2002,
sec. 4.2), so a mean moves by at most ``2 n eps mean(|x|)`` and a spread by about
``2 n eps / (1 - rho_r)`` of itself.

A resample's median is one of the sample's order statistics (two, averaged, for an even
count): with the sample sorted, the resample's t-th smallest draw is the sorted value at which
the resample's counts, summed in sorted order, first exceed t. The median's rank in the sample
strays from the middle by about sqrt(n) / 2 ranks (a binomial count), so only a window of
:data:`WINDOW_SPREADS` of those around the middle is summed, after one matrix product that counts
each resample's draws below the window; a resample whose median falls outside the window (or a
sample with NaN or a negative zero, whose sign a partition may or may not keep) is recomputed
from its gathered values. The medians are ``np.median``'s bits: the same order statistic, or
the same two summed and halved as ``np.mean`` does.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "CANCELLATION_LIMIT",
    "FLOAT32_EXACT_COUNT",
    "WINDOW_SPREADS",
    "resample_counts",
    "resampled_means_and_spreads",
    "resampled_medians",
]

#: A resample's spread is recomputed from its gathered values where the subtraction above loses
#: more than this fraction of its digits' worth (a relative error above ~2 n eps / (1 - rho)
#: would follow; at 1/2 that is 4 n eps, far below the two or three digits any verdict reads).
CANCELLATION_LIMIT = 0.5

#: Samples whose values exceed this in magnitude (or are not finite) are resampled by gathering:
#: their squares could overflow, and inf - inf has no spread.
LARGEST_VALUE = 1e150

#: Columns of ``values`` per matrix product (bounds the temporaries at trials x 256 doubles).
COLUMNS_PER_PRODUCT = 256

#: Half-width of the window of ranks around the middle that a resample's median is looked for
#: in, in standard deviations sqrt(n) / 2 of the median's rank: beyond 8 of them lies a share
#: of about 1e-15 of the resamples (each is then recomputed from its gathered values).
WINDOW_SPREADS = 8.0

#: Counts and their running sums are integers up to the draws per resample; float32 holds
#: every integer below 2^24 exactly, so its products and sums of counts are exact below it.
FLOAT32_EXACT_COUNT = 2**24

#: The last read-only index arrays whose counts were taken (a claim's many medians over one
#: set of resamples then count its draws once), with their counts in float32, newest first.
#: Only an array that owns its data and is not writeable is kept: it cannot change under the
#: cache.
_LAST_COUNTS: list[tuple[NDArray[np.intp], NDArray[np.float32]]] = []

#: Index arrays kept: one per run of the claims that may measure at once (the trial counts of
#: the audit's study, side by side in threads).
KEPT_COUNTS = 4


def resample_counts(idx: NDArray[np.intp], trials: int) -> NDArray[np.float64]:
    """How often each resample (row of ``idx``, (R, draws)) draws each trial: (R, trials)."""
    R = idx.shape[0]
    flat = (idx + trials * np.arange(R)[:, None]).ravel()
    return np.bincount(flat, minlength=R * trials).reshape(R, trials).astype(np.float64)


def _gathered(
    x: NDArray[np.float64], idx: NDArray[np.intp]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    q = x[idx]
    with np.errstate(invalid="ignore", over="ignore"):
        return q.mean(axis=-1), q.std(axis=-1, ddof=1)


def resampled_means_and_spreads(
    values: NDArray[np.float64], idx: NDArray[np.intp], counts: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The mean and the standard deviation (``ddof = 1``) of every resample of every sample.

    Parameters
    ----------
    values : ndarray (n, k)
        k samples of n trials (columns).
    idx : ndarray of intp (R, n)
        The resampled trial indices (rows).
    counts : ndarray (R, n), optional
        :func:`resample_counts` of ``idx`` (computed when not given).

    Returns
    -------
    mean, std : ndarray (R, k)
        ``values[idx, j].mean(-1)`` and ``values[idx, j].std(-1, ddof=1)`` for every column j,
        to rounding (module docstring).
    """
    x = np.asarray(values, dtype=np.float64)
    n, k = x.shape
    if counts is None:
        counts = resample_counts(idx, n)
    R, m = idx.shape  # m draws in each resample
    if m < 2:
        raise ValueError(f"idx: a spread needs at least 2 draws per resample, got {m}")
    mean = np.empty((R, k))
    std = np.empty((R, k))
    plain = np.all(np.isfinite(x), axis=0) & (np.max(np.abs(x), axis=0, initial=0.0) <= LARGEST_VALUE)
    for j in np.flatnonzero(~plain):
        mean[:, j], std[:, j] = _gathered(x[:, j], idx)
    columns = np.flatnonzero(plain)
    for start in range(0, columns.size, COLUMNS_PER_PRODUCT):
        cols = columns[start : start + COLUMNS_PER_PRODUCT]
        block = x[:, cols]
        mu = np.median(block, axis=0)
        y = block - mu
        sums = counts @ np.concatenate([block, y, y * y], axis=1)
        width = cols.size
        mean[:, cols] = sums[:, :width] / m
        shift = sums[:, width : 2 * width] / m
        square = sums[:, 2 * width :]
        lost = m * shift * shift
        with np.errstate(invalid="ignore", divide="ignore"):
            rho = lost / square
        std[:, cols] = np.sqrt(np.maximum(square - lost, 0.0) / (m - 1))
        # a resample with no spread about mu (every draw equal) has rho = 0 / 0: gathered too
        redo_rows, redo_cols = np.nonzero(~(rho <= CANCELLATION_LIMIT))
        for j in np.unique(redo_cols):
            rows = redo_rows[redo_cols == j]
            col = cols[j]
            _, std[rows, col] = _gathered(x[:, col], idx[rows])
    return mean, std


def _counts32(idx: NDArray[np.intp], trials: int) -> NDArray[np.float32]:
    """:func:`resample_counts` in float32, transposed (trials, R), kept for the last read-only
    ``idx`` (the same object)."""
    for kept, counts in list(_LAST_COUNTS):  # a copy: other threads may replace the entries
        if kept is idx and counts.shape[0] == trials:
            return counts
    counts = np.ascontiguousarray(resample_counts(idx, trials).T, dtype=np.float32)
    if idx.base is None and not idx.flags.writeable:
        _LAST_COUNTS[:] = [(idx, counts), *_LAST_COUNTS[: KEPT_COUNTS - 1]]
    return counts


def _median_of_gathered(x: NDArray[np.float64], idx: NDArray[np.intp]) -> NDArray[np.float64]:
    with np.errstate(invalid="ignore"):
        return np.asarray(np.median(x[idx], axis=-1), dtype=np.float64)


def resampled_medians(values: NDArray[np.float64], idx: NDArray[np.intp]) -> NDArray[np.float64]:
    """``np.median(values[idx, j], axis=-1)`` for every column j, in one pass (module docstring).

    Parameters
    ----------
    values : ndarray (n, k)
        k samples of n trials (columns).
    idx : ndarray of intp (R, m)
        The resampled trial indices (rows of m draws).

    Returns
    -------
    ndarray (R, k)
        Every resample's median of every sample, bit for bit ``np.median``'s.
    """
    x = np.asarray(values, dtype=np.float64)
    n, k = x.shape
    R, m = idx.shape
    out = np.empty((R, k))
    half = int(np.ceil(WINDOW_SPREADS * np.sqrt(m) / 2)) + 2
    if 2 * half >= n or m >= FLOAT32_EXACT_COUNT:
        for j in range(k):
            out[:, j] = _median_of_gathered(x[:, j], idx)
        return out
    counts = _counts32(idx, n)  # (n, R)
    order = np.argsort(x, axis=0, kind="stable")  # NaN last
    centre = n // 2
    a, b = centre - half, centre + half
    below_window = np.zeros((k, n), dtype=np.float32)
    np.put_along_axis(below_window, order[:a].T, 1.0, axis=1)
    below = below_window @ counts  # (k, R): each resample's draws ranked below the window
    first, second = (m - 1) // 2, m // 2  # the 0-based order statistics of the median
    for j in range(k):
        column = x[:, j]
        if np.isnan(column).any() or np.any(np.signbit(column) & (column == 0)):
            out[:, j] = _median_of_gathered(column, idx)
            continue
        window = order[a:b, j]
        cum = np.cumsum(counts[window], axis=0)
        cum += below[j]
        # the t-th smallest draw is the first window value whose running count exceeds t
        inside = (below[j] <= first) & (cum[-1] > second)
        lower = column[window[np.minimum(np.sum(cum <= first, axis=0), b - a - 1)]]
        upper = column[window[np.minimum(np.sum(cum <= second, axis=0), b - a - 1)]]
        with np.errstate(invalid="ignore", over="ignore"):
            out[:, j] = lower if first == second else (lower + upper) / 2
        rows = np.flatnonzero(~inside)
        if rows.size:
            out[rows, j] = _median_of_gathered(column, idx[rows])
    return out
