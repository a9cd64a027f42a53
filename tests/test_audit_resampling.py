"""Bootstrap statistics from resample counts (selfcal.audit._resampling) against the gathered
statistics they replace: medians bit for bit, means and spreads to the rounding the module's
error bound leaves."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import selfcal.audit._resampling as resampling
from selfcal._validation import EPS
from selfcal.audit._intervals import bootstrap_indices
from selfcal.audit._resampling import (
    CANCELLATION_LIMIT,
    resample_counts,
    resampled_means_and_spreads,
    resampled_medians,
)

#: Resamples per test case (enough rows for every path; the audit's 1000 add no new path).
ROWS = 40


def _gathered_medians(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.stack([np.median(x[idx, j], axis=-1) for j in range(x.shape[1])], axis=1)


def _mean_tolerance(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """|counts @ x / m - mean(x[idx])|: each sum of the same m terms in another order (the
    product's over n trials, the gathered pairwise over m draws), each within its term count
    times eps of the sum of magnitudes (Higham 2002, sec. 4.2), plus the products and the
    division: (n + m + 2) eps mean(|x|) of every resample."""
    n = x.shape[0]
    m = idx.shape[1]
    return (n + m + 2) * EPS * np.abs(x)[idx].mean(axis=1)


def _spread_tolerance(n: int, m: int) -> float:
    """Relative: the centred sum of squares within (n + 3) eps, the subtracted n (m_r - mu)^2
    within 2 (n + 2) eps of it (Cauchy-Schwarz), over 1 - rho >= 1 - CANCELLATION_LIMIT of
    digits kept, halved by the square root; plus the gathered two-pass spread's own
    (m + 3) eps."""
    return (1.5 * 3 * (n + 3) / (1 - CANCELLATION_LIMIT) + 2 * (m + 3)) * EPS


def _samples(draw: st.DrawFn, n: int, k: int) -> np.ndarray:
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    columns = []
    for _ in range(k):
        kind = draw(st.sampled_from(["lognormal", "shifted", "ties", "signed"]))
        if kind == "lognormal":  # errors: positive, heavy-tailed
            c = rng.lognormal(sigma=2.0, size=n)
        elif kind == "shifted":  # a large offset: the spread is a small part of every value
            c = 1e6 + rng.standard_normal(n)
        elif kind == "ties":  # few distinct values: many equal order statistics
            c = rng.integers(0, 3, size=n).astype(float)
        else:
            c = rng.standard_normal(n) * 10.0 ** rng.integers(-3, 4)
        columns.append(c)
    return np.stack(columns, axis=1)


@st.composite
def _cases(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    n = draw(st.integers(2, 400))
    m = draw(st.sampled_from([n, max(2, n // 3), 2 * n]))
    k = draw(st.integers(1, 4))
    x = _samples(draw, n, k)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    idx = rng.integers(0, n, size=(ROWS, m))
    return x, idx


@given(_cases(), st.sampled_from(["none", "inf", "nan", "negative zero"]))
@settings(deadline=None)
def test_medians_are_np_median_bits(case: tuple[np.ndarray, np.ndarray], special: str) -> None:
    x, idx = case
    if special != "none":
        value = {"inf": np.inf, "nan": np.nan, "negative zero": -0.0}[special]
        x[:: max(1, x.shape[0] // 5), 0] = value
    got = resampled_medians(x, idx)
    want = _gathered_medians(x, idx)
    assert got.shape == want.shape
    assert np.array_equal(got, want, equal_nan=True)
    assert np.array_equal(np.signbit(got), np.signbit(want))


@given(_cases())
@settings(deadline=None)
def test_means_and_spreads_agree_with_the_gathered_to_their_bound(
    case: tuple[np.ndarray, np.ndarray],
) -> None:
    x, idx = case
    n, m = x.shape[0], idx.shape[1]
    mean, std = resampled_means_and_spreads(x, idx)
    q = x[idx]  # (rows, m, k)
    want_mean, want_std = q.mean(axis=1), q.std(axis=1, ddof=1)
    assert np.all(np.abs(mean - want_mean) <= _mean_tolerance(x, idx))
    assert np.all(np.abs(std - want_std) <= _spread_tolerance(n, m) * want_std)


def test_the_bounds_are_tight_enough_to_fail() -> None:
    """Control: a spread off by a relative 1e-9 (far above the bound at these sizes) fails."""
    rng = np.random.default_rng(3)
    x = rng.lognormal(size=(200, 1))
    idx = rng.integers(0, 200, size=(ROWS, 200))
    _, std = resampled_means_and_spreads(x, idx)
    want = x[idx].std(axis=1, ddof=1)
    assert np.all(np.abs(std - want) <= _spread_tolerance(200, 200) * want)
    assert not np.all(np.abs(std * (1 + 1e-9) - want) <= _spread_tolerance(200, 200) * want)


def test_a_resample_that_cancels_is_gathered(monkeypatch: pytest.MonkeyPatch) -> None:
    """A resample that draws the outlier in most of its draws keeps few digits of its spread
    about the sample's median: it is recomputed from its gathered values, bit for bit."""
    n = 50
    x = np.zeros((n, 1))
    x[7, 0] = 1.0
    rng = np.random.default_rng(5)
    idx = rng.integers(0, n, size=(ROWS, n))
    idx[3, : 3 * n // 4] = 7  # rho = 3/4 > CANCELLATION_LIMIT
    idx[4] = 0  # every draw equal: no spread about the median at all (rho = 0 / 0)
    gathered: list[np.ndarray] = []
    original = resampling._gathered

    def spy(col: np.ndarray, rows_idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        gathered.append(rows_idx)
        return original(col, rows_idx)

    monkeypatch.setattr(resampling, "_gathered", spy)
    _, std = resampled_means_and_spreads(x, idx)
    for row in (3, 4):
        assert any(np.any(np.all(g == idx[row], axis=1)) for g in gathered)
    assert sum(g.shape[0] for g in gathered) < ROWS  # the others came from the product
    want = x[idx].std(axis=1, ddof=1)
    assert std[3, 0] == want[3, 0] and std[4, 0] == 0.0


@pytest.mark.parametrize("value", [np.inf, np.nan, 1e200])
def test_a_sample_with_non_finite_or_huge_values_is_gathered(value: float) -> None:
    rng = np.random.default_rng(2)
    x = rng.lognormal(size=(60, 2))
    x[4, 1] = value
    idx = rng.integers(0, 60, size=(ROWS, 60))
    mean, std = resampled_means_and_spreads(x, idx)
    with np.errstate(invalid="ignore", over="ignore"):
        q = x[idx, 1]
        want_mean, want_std = q.mean(axis=1), q.std(axis=1, ddof=1)
    assert np.array_equal(mean[:, 1], want_mean, equal_nan=True)
    assert np.array_equal(std[:, 1], want_std, equal_nan=True)


@pytest.fixture
def gathered_calls(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The resamples of every call to the gathered median (a spy on the fallback)."""
    calls: list[int] = []
    original = resampling._median_of_gathered

    def spy(col: np.ndarray, rows_idx: np.ndarray) -> np.ndarray:
        calls.append(rows_idx.shape[0])
        return original(col, rows_idx)

    monkeypatch.setattr(resampling, "_median_of_gathered", spy)
    return calls


def test_a_median_outside_the_window_is_gathered(gathered_calls: list[int]) -> None:
    """The window of ranks serves nearly every resample; one drawn from the smallest trials
    only has its median far below it and is recomputed, with np.median's bits either way."""
    n = 2000
    rng = np.random.default_rng(11)
    x = rng.lognormal(size=(n, 2))
    idx = rng.integers(0, n, size=(ROWS, n))
    idx[5] = np.argsort(x[:, 0])[rng.integers(0, 10, size=n)]
    got = resampled_medians(x, idx)
    assert gathered_calls and sum(gathered_calls) < ROWS  # the other resamples came from the window
    assert np.array_equal(got, _gathered_medians(x, idx))


def test_a_small_sample_is_gathered_whole(gathered_calls: list[int]) -> None:
    x = np.arange(20.0)[:, None]
    idx = np.random.default_rng(0).integers(0, 20, size=(ROWS, 20))
    assert np.array_equal(resampled_medians(x, idx), _gathered_medians(x, idx))
    assert gathered_calls == [ROWS]


def test_resample_counts_count_every_draw() -> None:
    idx = bootstrap_indices(1, "counts", 30, 25)
    counts = resample_counts(idx, 30)
    assert counts.shape == (25, 30)
    assert np.all(counts.sum(axis=1) == 30)
    for r in range(25):
        assert np.array_equal(counts[r], np.bincount(idx[r], minlength=30))


def test_counts_are_kept_only_for_a_read_only_index_array() -> None:
    rng = np.random.default_rng(4)
    x = rng.lognormal(size=(300, 1))
    idx = rng.integers(0, 300, size=(ROWS, 300))
    first = resampled_medians(x, idx)
    idx[:] = idx[::-1]  # a writeable array may change between calls: its counts are not kept
    assert np.array_equal(resampled_medians(x, idx), _gathered_medians(x, idx))
    assert np.array_equal(first[::-1], resampled_medians(x, idx))
    frozen = bootstrap_indices(1, "frozen", 300, ROWS)
    assert not frozen.flags.writeable
    assert np.array_equal(resampled_medians(x, frozen), _gathered_medians(x, frozen))
    assert resampling._LAST_COUNTS[0][0] is frozen
    assert np.array_equal(resampled_medians(x, frozen), _gathered_medians(x, frozen))
