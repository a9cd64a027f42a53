"""The one decision table (selfcal.audit._decisions): pinned rows, and the two symmetries
(swapping the methods, negating the claim) for every cell test and every claim's rule."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from selfcal.audit._config import BEYOND_IDS, CLAIM_IDS, COVARIANCE_IDS, CRITICAL_IDS, REAL_IDS
from selfcal.audit._decisions import (
    DECISIONS,
    MIRROR_DECISION,
    MIRROR_VERDICT,
    RULES,
    VERDICT_TABLE,
    decision_exact,
    decision_from_effect,
    decision_from_side,
    decision_from_subtests,
    negated_quantifier,
    sides_of_differences,
    tally,
    verdict_from_decisions,
    verdict_from_tally,
)
from selfcal.audit._intervals import (
    MIRROR_SIDE,
    bootstrap_indices,
    clustered_share_interval,
    paired_median_difference,
    percentile_bounds,
    share_test,
)

decisions_st = st.lists(st.sampled_from(DECISIONS), max_size=12)
sides_st = st.sampled_from(("above", "below", "tie"))


# --- the table, row by row ----------------------------------------------------------------
PINNED = {
    "no meaningful cell, or cells differing by a change of gauge alone decide both ways": [
        ([], False),
        (["shown", "shown"], True),
    ],
    "every cell shown": [(["shown"] * 4, False)],
    "every cell refuted": [(["refuted"] * 3, False)],
    "some cells shown and some refuted (ties or not)": [
        (["shown", "refuted"], False),
        (["shown", "refuted", "tie", "tie"], False),
    ],
    "shown in some cells, ties in the others": [(["shown"] * 4 + ["tie"] * 7, False)],
    # B2 before: 4 refuted cells and 7 ties were "refuted"; by the table they are not
    "refuted in some cells, ties in the others": [(["refuted"] * 4 + ["tie"] * 7, False)],
    "every cell a tie": [(["tie"] * 5, False)],
}


@pytest.mark.parametrize(("condition", "verdict"), VERDICT_TABLE)
def test_every_row_of_the_table_has_a_pinned_example(condition: str, verdict: str) -> None:
    examples = PINNED[condition]
    assert examples
    for decisions, split in examples:
        assert verdict_from_decisions(decisions, split_by_gauge=split) == verdict, decisions


def test_the_pinned_examples_cover_the_table_and_nothing_else() -> None:
    assert set(PINNED) == {row for row, _ in VERDICT_TABLE}


@given(decisions_st, st.booleans())
@example(["refuted"] * 4 + ["tie"] * 7, False)
@example(["shown"] * 4 + ["tie"] * 7, False)
def test_negating_the_claim_mirrors_the_verdict(decisions: list[str], split: bool) -> None:
    mirrored = [MIRROR_DECISION[d] for d in decisions]
    assert verdict_from_decisions(mirrored, split) == MIRROR_VERDICT[
        verdict_from_decisions(decisions, split)
    ]


@given(decisions_st, st.randoms(use_true_random=False))
def test_the_verdict_does_not_depend_on_the_order_of_the_cells(decisions, rnd) -> None:
    shuffled = list(decisions)
    rnd.shuffle(shuffled)
    assert verdict_from_decisions(shuffled) == verdict_from_decisions(decisions)
    assert verdict_from_tally(tally(decisions)) == verdict_from_decisions(decisions)


def test_bad_decisions_and_counts_are_refused() -> None:
    with pytest.raises(ValueError, match="expected one of shown, refuted, tie"):
        tally(["shown", "won"])
    with pytest.raises(ValueError, match="non-negative"):
        verdict_from_tally({"shown": -1})


# --- the cell tests ---------------------------------------------------------------------------
@given(sides_st, st.sampled_from(("above", "below")))
def test_side_test_is_symmetric(side: str, claim: str) -> None:
    d = decision_from_side(side, claim)
    # the methods swap labels: every side and the claim's side mirror, the decision stays
    assert decision_from_side(MIRROR_SIDE[side], MIRROR_SIDE[claim]) == d
    # the negated claim puts the interval on the other side: the decision mirrors
    assert decision_from_side(side, MIRROR_SIDE[claim]) == MIRROR_DECISION[d]


@st.composite
def subtests(draw: st.DrawFn) -> tuple[list[str], list[str]]:
    raw = draw(st.lists(sides_st, min_size=1, max_size=10))
    keep = draw(st.lists(st.booleans(), min_size=len(raw), max_size=len(raw)))
    return raw, [s if k else "tie" for s, k in zip(raw, keep, strict=True)]


@given(subtests(), st.sampled_from(("above", "below")), st.sampled_from(("every", "some")))
@example((["above"] * 3, ["above", "tie", "above"]), "above", "every")
@example((["above", "below"], ["tie", "below"]), "above", "every")
def test_subtest_test_is_symmetric(pair, claim: str, quantifier: str) -> None:
    raw, corrected = pair
    d = decision_from_subtests(raw, corrected, claim, quantifier)  # type: ignore[arg-type]
    flip = [MIRROR_SIDE[s] for s in raw], [MIRROR_SIDE[s] for s in corrected]
    assert decision_from_subtests(*flip, MIRROR_SIDE[claim], quantifier) == d  # type: ignore[arg-type]
    negated = decision_from_subtests(
        raw, corrected, MIRROR_SIDE[claim], negated_quantifier(quantifier)  # type: ignore[arg-type]
    )
    assert negated == MIRROR_DECISION[d]


def test_every_needs_each_raw_side_and_a_refutation_needs_the_corrected_one() -> None:
    assert decision_from_subtests(["above"] * 3, ["above", "tie", "tie"], "above") == "shown"
    # a raw "below" that does not survive the correction is no refutation (a tie) ...
    assert decision_from_subtests(["above", "below"], ["above", "tie"], "above") == "tie"
    # ... one that survives it is (control)
    assert decision_from_subtests(["above", "below"], ["above", "below"], "above") == "refuted"
    with pytest.raises(ValueError, match="equal to the raw one or a tie"):
        decision_from_subtests(["above"], ["below"], "above")
    with pytest.raises(ValueError, match="non-empty"):
        decision_from_subtests([], [], "above")


intervals_st = st.tuples(
    st.floats(-5, 5, allow_nan=False), st.floats(0, 5, allow_nan=False)
).map(lambda t: (t[0], t[0] + t[1]))


@given(intervals_st, st.floats(0.01, 3), st.sampled_from(("effect", "no effect")))
@example((-0.1, 0.1), 0.5, "no effect")
@example((-3.0, 3.0), 0.5, "no effect")
def test_effect_test_is_symmetric(interval, margin: float, claim: str) -> None:
    low, high = interval
    d = decision_from_effect(low, high, margin, claim)  # type: ignore[arg-type]
    # the methods swap: a signed effect changes sign, its interval mirrors
    assert decision_from_effect(-high, -low, margin, claim) == d  # type: ignore[arg-type]
    other = "no effect" if claim == "effect" else "effect"
    assert decision_from_effect(low, high, margin, other) == MIRROR_DECISION[d]  # type: ignore[arg-type]


def test_no_effect_needs_an_equivalence_test_not_the_absence_of_an_effect() -> None:
    margin = np.log(2.0)
    # a narrow interval inside the margin shows "no effect" (TOST) ...
    assert decision_from_effect(-0.1, 0.2, margin, "no effect") == "shown"
    # ... a wide one that finds no effect does not: a tie (absence of evidence)
    assert decision_from_effect(-1.5, 1.5, margin, "no effect") == "tie"
    assert verdict_from_decisions([decision_from_effect(-1.5, 1.5, margin, "no effect")]) == (
        "inconclusive"
    )
    assert decision_from_effect(1.0, 2.0, margin, "no effect") == "refuted"
    assert decision_from_effect(float("nan"), float("nan"), margin) == "tie"
    with pytest.raises(ValueError, match="positive margin"):
        decision_from_effect(0.0, 1.0, 0.0)


def test_exact_cells_have_no_tie() -> None:
    assert decision_exact(True) == "shown" and decision_exact(False) == "refuted"


def test_every_claim_and_finding_has_a_rule() -> None:
    assert list(RULES) == list(CLAIM_IDS + BEYOND_IDS + CRITICAL_IDS + COVARIANCE_IDS + REAL_IDS)
    for rule in RULES.values():
        assert rule.cells and rule.test


# --- the statistics the rules read: swapping the methods mirrors them exactly -------------------
@given(st.integers(1, 400).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))),
       st.sampled_from(("above", "below")))
def test_share_rule_is_symmetric(pair: tuple[int, int], claim: str) -> None:
    """C14's and B7's share cells: count / trials against its swap trials - count."""
    k, n = pair
    d = decision_from_side(share_test(k, n)[0], claim)
    assert decision_from_side(share_test(n - k, n)[0], MIRROR_SIDE[claim]) == d
    assert decision_from_side(share_test(k, n)[0], MIRROR_SIDE[claim]) == MIRROR_DECISION[d]


@given(st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=1, max_size=50))
def test_every_trial_rule_is_symmetric(differences: list[float]) -> None:
    """C1, C3, C8: per-trial sides of b - a, "every trial" on the claim's side."""
    d = np.array(differences)
    sides = sides_of_differences(d)
    forward = decision_from_subtests(sides, sides, "above")
    swapped = sides_of_differences(-d)
    assert decision_from_subtests(swapped, swapped, "below") == forward
    assert decision_from_subtests(sides, sides, "below", "some") == MIRROR_DECISION[forward]


@st.composite
def paired_errors(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    n = draw(st.integers(3, 30))
    values = st.one_of(st.floats(0, 10, allow_nan=False), st.just(float("nan")))
    a = np.array(draw(st.lists(values, min_size=n, max_size=n)))
    b = np.array(draw(st.lists(values, min_size=n, max_size=n)))
    return a, b


@given(paired_errors(), st.integers(0, 2**16))
@example((np.array([1.0, 2.0, np.nan, 3.0]), np.array([np.nan, np.nan, np.nan, 0.5])), 1)
def test_paired_median_rule_is_symmetric(pair, seed: int) -> None:
    """B2, B5, C9 and C14's calibration cell: the paired median difference, a failure the
    largest error; swapping the methods negates the estimate and mirrors the interval."""
    a, b = pair
    idx = bootstrap_indices(seed, "test-decisions", a.size, 200)
    est, low, high = paired_median_difference(a, b, idx)
    s_est, s_low, s_high = paired_median_difference(b, a, idx)
    assert (s_low, s_high) == (-high, -low)
    assert (np.isnan(est) and np.isnan(s_est)) or s_est == -est
    side = "above" if low > 0 else ("below" if high < 0 else "tie")
    s_side = "above" if s_low > 0 else ("below" if s_high < 0 else "tie")
    assert s_side == MIRROR_SIDE[side]


def test_a_failure_is_the_largest_error_and_keeps_the_pairs() -> None:
    a = np.array([1.0, 1.0, 1.0, 1.0, 1.0])
    b = np.array([0.5, 0.5, np.nan, np.nan, np.nan])  # b fails in 3 of 5: its median is +inf
    idx = bootstrap_indices(3, "test-failures", 5, 400)
    est, low, high = paired_median_difference(a, b, idx)
    assert est == np.inf and high == np.inf
    # control: dropping the failures (the old nan-median) would have made b the better method
    assert np.median(b[np.isfinite(b)]) < np.median(a)


def test_percentile_bounds_mirror_and_keep_infinities() -> None:
    v = np.array([3.0, -1.0, np.inf, 2.0, np.nan, 0.5, 7.0, -np.inf])
    low, high = percentile_bounds(v, 0.5)
    assert percentile_bounds(-v, 0.5) == (-high, -low)
    assert percentile_bounds(np.array([np.nan])) == (-np.inf, np.inf)
    assert percentile_bounds(np.array([np.inf] * 4)) == (np.inf, np.inf)


def test_a_pooled_share_is_resampled_by_geometry() -> None:
    """A geometry seen at four noise levels counts once in the resampling: its four rows move
    together, so the interval is wider than the one of 4 x 20 independent rows."""
    rng = np.random.default_rng(5)
    per_geometry = rng.integers(0, 2, 20).astype(float)  # each geometry: all rows hit or none
    hits, rows = 4 * per_geometry, np.full(20, 4.0)
    idx = bootstrap_indices(5, "test-clusters", 20, 1000)
    share, low, high = clustered_share_interval(hits, rows, idx)
    assert low <= share <= high
    from selfcal.audit._intervals import wilson_interval

    w_low, w_high = wilson_interval(int(hits.sum()), int(rows.sum()))
    assert high - low > 1.5 * (w_high - w_low)  # control: the independent interval is narrower
    with pytest.raises(ValueError, match="0 <= hits <= rows"):
        clustered_share_interval(np.array([3.0]), np.array([2.0]), idx[:, :1])


@given(st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=1, max_size=50))
def test_every_trial_counts_are_the_every_test(differences: list[float]) -> None:
    from selfcal.audit._decisions import decision_every_trial

    sides = sides_of_differences(np.array(differences))
    counts = int(np.sum(sides == "above")), int(np.sum(sides == "below")), len(differences)
    assert decision_every_trial(*counts) == decision_from_subtests(sides, sides, "above")


def test_every_committed_verdict_is_the_table_of_its_cells() -> None:
    """Every claim and finding of the committed report records its cells' decisions, and its
    verdict is the one table's verdict of them (C14 also records its gauge split)."""
    import json
    from pathlib import Path

    claims = Path(__file__).resolve().parent.parent / "audit_reports" / "claims.json"
    findings = json.loads(claims.read_text(encoding="utf-8"))["claims"]
    assert [f["id"] for f in findings] == list(RULES)
    for f in findings:
        ev = f["evidence"]
        assert set(ev["decisions"]) == set(DECISIONS), f["id"]
        split = bool(ev.get("split_by_gauge", False))
        assert verdict_from_tally(ev["decisions"], split) == f["verdict"], f["id"]


def _check_side(data: st.DataObject) -> None:
    side, claim = data.draw(sides_st), data.draw(st.sampled_from(("above", "below")))
    d = decision_from_side(side, claim)
    assert decision_from_side(MIRROR_SIDE[side], MIRROR_SIDE[claim]) == d
    assert decision_from_side(side, MIRROR_SIDE[claim]) == MIRROR_DECISION[d]


def _check_every(data: st.DataObject) -> None:
    raw, corrected = data.draw(subtests())
    claim = data.draw(st.sampled_from(("above", "below")))
    quantifier = data.draw(st.sampled_from(("every", "some")))
    d = decision_from_subtests(raw, corrected, claim, quantifier)  # type: ignore[arg-type]
    flip = [MIRROR_SIDE[s] for s in raw], [MIRROR_SIDE[s] for s in corrected]
    assert decision_from_subtests(*flip, MIRROR_SIDE[claim], quantifier) == d  # type: ignore[arg-type]
    negated = negated_quantifier(quantifier)  # type: ignore[arg-type]
    assert decision_from_subtests(raw, corrected, MIRROR_SIDE[claim], negated) == MIRROR_DECISION[d]


def _check_effect(data: st.DataObject) -> None:
    low, high = data.draw(intervals_st)
    margin = data.draw(st.floats(0.01, 3))
    claim = data.draw(st.sampled_from(("effect", "no effect")))
    d = decision_from_effect(low, high, margin, claim)  # type: ignore[arg-type]
    assert decision_from_effect(-high, -low, margin, claim) == d  # type: ignore[arg-type]
    other = "no effect" if claim == "effect" else "effect"
    assert decision_from_effect(low, high, margin, other) == MIRROR_DECISION[d]  # type: ignore[arg-type]


def _check_exact(data: st.DataObject) -> None:
    holds = data.draw(st.booleans())
    assert decision_exact(not holds) == MIRROR_DECISION[decision_exact(holds)]


CHECKS = {"side": _check_side, "every": _check_every, "effect": _check_effect, "exact": _check_exact}


@pytest.mark.parametrize("cid", list(RULES))
@given(data=st.data())
def test_every_claims_rule_is_symmetric(cid: str, data: st.DataObject) -> None:
    """For every claim's rule: each cell test it uses is symmetric under swapping the methods
    and negating the claim, and so is the table that makes its verdict (with its gauge split)."""
    from selfcal.audit._decisions import TESTS

    rule = RULES[cid]
    assert rule.tests and set(rule.tests) <= set(TESTS), cid
    for name in rule.tests:
        CHECKS[name](data)
    decisions = data.draw(decisions_st)
    split = rule.gauge_split and data.draw(st.booleans())
    mirrored = [MIRROR_DECISION[d] for d in decisions]
    assert verdict_from_decisions(mirrored, split) == MIRROR_VERDICT[verdict_from_decisions(decisions, split)]
