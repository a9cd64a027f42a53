"""Intervals, ties and multiplicity of the audit's verdicts (selfcal.audit._intervals)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from selfcal.audit._intervals import (
    bootstrap_indices,
    bootstrap_interval,
    changes_hands,
    failure_upper_bound,
    holm_adjusted,
    holm_sides,
    median_rows,
    paired_bootstrap_interval,
    share_record,
    share_test,
    shares_differ,
    side_of_interval,
    wilson_interval,
)
from selfcal.audit._synthesis import gauge_comparison


def test_half_of_the_trials_is_a_tie() -> None:
    side, p = share_test(50, 100)
    assert side == "tie" and p == pytest.approx(1.0)
    low, high = wilson_interval(50, 100)
    assert low < 0.5 < high
    # control: the decision flips once the interval clears 1/2 (60/100: 0.502 to 0.691)
    assert share_test(60, 100)[0] == "above"
    assert share_test(40, 100)[0] == "below"
    assert share_test(59, 100)[0] == "tie"


def test_wilson_interval_of_48_in_100() -> None:
    low, high = wilson_interval(48, 100)
    assert low == pytest.approx(0.3846, abs=1e-4)
    assert high == pytest.approx(0.5768, abs=1e-4)


def test_a_tie_and_a_win_is_not_a_change_of_hands() -> None:
    sides = [share_test(48, 100)[0], share_test(100, 100)[0]]
    assert sides == ["tie", "above"]
    assert not changes_hands(sides)
    assert shares_differ((48, 100), (100, 100))  # the share does move between the cells
    # control: a cell below 1/2 against the same win does change hands
    assert changes_hands([share_test(38, 100)[0], share_test(100, 100)[0]])


def test_30_against_90_changes_hands() -> None:
    assert changes_hands([share_test(30, 100)[0], share_test(90, 100)[0]])
    # control: 45/100 is a tie, so against 90/100 nothing changes hands
    assert not changes_hands([share_test(45, 100)[0], share_test(90, 100)[0]])


def test_no_failure_in_100_trials_gives_the_rule_of_three() -> None:
    bound = failure_upper_bound(0, 100)
    assert bound == pytest.approx(1 - 0.05 ** (1 / 100), rel=1e-12)
    assert 2.9 / 100 < bound <= 3 / 100
    # control: one failure lifts the bound past 3 % (about 4.7 %), so "below 3 %" flips
    assert failure_upper_bound(1, 100) > 3 / 100
    assert failure_upper_bound(0, 50) > 3 / 100
    assert failure_upper_bound(100, 100) == 1.0


def test_holm_adjusts_step_down() -> None:
    assert holm_adjusted([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm_adjusted([]) == []
    sides = holm_sides(["above", "below", "tie"], [0.01, 0.04, 0.9])
    # 0.01 * 3 = 0.03 survives; 0.04 * 2 = 0.08 does not (raw it would: control)
    assert sides == ["above", "tie", "tie"]
    assert holm_sides(["below"], [0.04]) == ["below"]


def test_share_record_is_json_ready() -> None:
    record = share_record(99, 100)
    assert record["count"] == 99 and record["share"] == 0.99 and record["side"] == "above"
    assert record["interval"][0] < 0.99 < record["interval"][1] <= 1.0


@pytest.mark.parametrize(
    ("count", "trials", "error"),
    [(101, 100, ValueError), (-1, 100, ValueError), (1, 0, ValueError), (0.5, 100, TypeError)],
)
def test_bad_counts_are_refused(count: object, trials: object, error: type) -> None:
    with pytest.raises(error, match="count, trials: expected"):
        wilson_interval(count, trials)  # type: ignore[arg-type]


def test_bad_p_values_are_refused() -> None:
    with pytest.raises(ValueError, match="p_values: expected probabilities"):
        holm_adjusted([0.1, 1.5])


@given(st.integers(1, 400).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
@example((50, 100))
@example((48, 100))
@example((60, 100))
def test_decisions_mirror_when_the_labels_are_swapped(pair: tuple[int, int]) -> None:
    count, trials = pair
    low, high = wilson_interval(count, trials)
    m_low, m_high = wilson_interval(trials - count, trials)
    assert (m_low, m_high) == pytest.approx((1.0 - high, 1.0 - low), abs=4 * np.finfo(float).eps)
    side, p = share_test(count, trials)
    m_side, m_p = share_test(trials - count, trials)
    assert m_side == {"above": "below", "below": "above", "tie": "tie"}[side]
    assert m_p == p
    assert (side == "tie") == (low <= 0.5 <= high)


@given(
    st.integers(1, 300).flatmap(
        lambda n: st.lists(st.tuples(st.integers(0, n), st.just(n)), min_size=1, max_size=8)
    )
)
@example([(50, 100), (48, 100), (100, 100)])
@example([(30, 100), (90, 100)])
def test_gauge_verdict_is_symmetric_in_the_methods(cells: list[tuple[int, int]]) -> None:
    """Swapping Kruppa and the quadric (each share -> one minus itself) mirrors the decision."""
    forward = gauge_comparison(cells)
    swapped = gauge_comparison([(n - k, n) for k, n in cells])
    mirror = {
        "kruppa": "quadric",
        "quadric": "kruppa",
        "tie": "tie",
        "changes hands": "changes hands",
    }
    assert swapped["lower"] == mirror[forward["lower"]]
    assert swapped["changes_hands"] == forward["changes_hands"]
    assert swapped["share_moves"] == forward["share_moves"]


def test_paired_bootstrap_interval_resolves_a_shift() -> None:
    rng = np.random.default_rng(0)
    a = rng.lognormal(0.0, 1.0, 100)
    b = a * 3.0 * rng.lognormal(0.0, 0.1, 100)
    idx = bootstrap_indices(7, "test-intervals", 100, 400)
    assert np.array_equal(idx, bootstrap_indices(7, "test-intervals", 100, 400))
    med = lambda x: np.median(x, axis=-1)  # noqa: E731
    est, low, high = paired_bootstrap_interval(a, b, med, idx)
    assert low <= est <= high and side_of_interval(low, high) == "above"
    # control: swapping the methods mirrors the side; equal samples are a tie
    _, s_low, s_high = paired_bootstrap_interval(b, a, med, idx)
    assert side_of_interval(s_low, s_high) == "below"
    assert side_of_interval(*paired_bootstrap_interval(a, a, med, idx)[1:]) == "tie"


def test_bootstrap_skips_resamples_whose_difference_is_undefined() -> None:
    """Few trials, most of them failed (the largest error, +inf): a resample in which both
    medians are +inf has no difference; the interval is that of the defined resamples, never
    NaN (which no JSON report can hold), and a failure keeps its trial's pair."""
    from selfcal.audit._intervals import bootstrap_indices, paired_median_difference

    a = np.array([np.nan, np.nan, np.nan, np.nan, 1.0, 2.0])
    b = np.array([np.nan, np.nan, np.nan, np.nan, 2.0, 4.0])
    idx = bootstrap_indices(1, "undefined-median", a.size, 400)
    est, low, high = paired_median_difference(a, b, idx)
    assert np.isnan(est)  # both medians are failures: no difference
    assert not np.isnan(low) and not np.isnan(high) and low <= high
    none = np.full(6, np.nan)
    _, low, high = paired_median_difference(none, none, idx)
    assert (low, high) == (-np.inf, np.inf)  # control: nothing defined, nothing decided


def test_clopper_pearson_interval_is_the_exact_binomial_one() -> None:
    from selfcal.audit._intervals import clopper_pearson_interval

    low, high = clopper_pearson_interval(5, 10)
    assert low == pytest.approx(0.187, abs=1e-3) and high == pytest.approx(0.813, abs=1e-3)
    assert clopper_pearson_interval(0, 10)[0] == 0.0 and clopper_pearson_interval(10, 10)[1] == 1.0
    # the one-sided bound at level 1 - alpha / 2 is the two-sided interval's top
    assert clopper_pearson_interval(3, 40)[1] == pytest.approx(failure_upper_bound(3, 40, 0.975))
    with pytest.raises(ValueError, match="trials >= 1"):
        clopper_pearson_interval(0, 0)


def test_median_rows_resamples_as_the_gathered_median() -> None:
    """The median's resamples are taken from the counts (selfcal.audit._resampling): the
    interval is the gathered median's to the bit, failures (+inf) included."""
    rng = np.random.default_rng(8)
    a, b = rng.lognormal(size=300), rng.lognormal(size=300)
    a[::17] = np.inf
    idx = bootstrap_indices(2, "median-rows", 300, 200)

    def gathered(x: np.ndarray) -> np.ndarray:
        return np.asarray(np.median(x, axis=-1), dtype=float)

    assert paired_bootstrap_interval(a, b, median_rows, idx) == paired_bootstrap_interval(
        a, b, gathered, idx
    )
    assert bootstrap_interval(a, median_rows, idx) == bootstrap_interval(a, gathered, idx)
