"""The confirmation of double-precision comparisons by certified numbers
(selfcal.precise._confirm)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import selfcal
from selfcal._io import dumps_json
from tests.precise_cases import (
    KINDS,
    enclosure,
    paper_runs,
)


def test_confirm_orderings_counts_confirmed_flipped_undecided_and_certified():
    first = enclosure([1.0, 1.0, np.inf, 1.0, 2.0], [1.1, 1.1, np.inf, 3.0, 2.0])
    second = enclosure([2.0, 2.0, np.inf, 2.0, 1.5], [2.1, 2.1, np.inf, 2.5, 1.5])
    # double: second larger in items 0, 2, 3, 4; first larger in item 1 (a flip: certified B > A)
    counts = selfcal.precise.confirm_orderings([1.0, 3.0, 1e20, 1.0, 1.0], [2.0, 2.0, 1e17, 2.2, 1.2], first, second)
    assert counts.double.tolist() == [1, -1, -1, 1, 1]
    assert counts.precise.tolist() == [1, 1, 0, 1, -1]
    assert counts.certified_order.tolist() == [1, 1, 0, 0, -1]
    assert (counts.compared, counts.confirmed, counts.flipped, counts.undecided) == (5, 2, 2, 1)
    assert (counts.certified, counts.certified_confirmed, counts.certified_flipped) == (3, 1, 2)
    assert (counts.second_larger_double, counts.second_larger_certified) == (3, 2)
    data = counts.to_json()
    assert data["flipped_items"] == [1, 4] and data["undecided_items"] == [2]
    json.loads(dumps_json(data))
    with pytest.raises(ValueError, match=r"double_first: expected shape \(5,\)"):
        selfcal.precise.confirm_orderings([1.0], [2.0] * 5, first, second)


def test_confirm_summaries_flags_a_flipped_mean():
    # per level: double means 2.0 vs 2.1 (second larger); certified: second's mean is smaller
    first = enclosure([[2.0, 2.2], [1.0, 1.0]], [[2.0, 2.2], [1.0, 1.0]])
    second = enclosure([[1.0, 1.2], [3.0, 3.0]], [[1.0, 1.2], [3.0, 3.0]])
    counts = selfcal.precise.confirm_summaries([[1.9, 2.1], [1.0, 1.0]], [[2.0, 2.2], [3.0, 3.0]], first, second, "mean")
    assert counts.double.tolist() == [1, 1] and counts.certified_order.tolist() == [-1, 1]
    assert (counts.confirmed, counts.flipped, counts.certified_flipped) == (1, 1, 1)


def test_confirm_monte_carlo_recomputes_the_same_trials():
    runs = [paper_runs()[0.0][0], paper_runs()[0.7][0]]
    result = selfcal.precise.confirm_monte_carlo(runs, screen=False)
    assert set(result) == {*KINDS, "certified", "screening"}
    assert result["screening"] == {"trials": 12, "sent_to_arb": 12, "screened": False}
    for kind in KINDS:
        entry = result[kind]
        per_trial = entry["per_trial"]
        assert per_trial.compared == 12
        assert per_trial.confirmed + per_trial.flipped + per_trial.undecided == 12
        assert sum(c.compared for c in entry["per_level"]) == 12
        assert entry["mean"].compared == 2 and entry["spread"].compared == 2
    # exact-scale plain numbers are both +inf: none of those 6 comparisons is decided
    assert result["plain"]["per_level"][0].undecided == 6
    assert result["plain"]["per_level"][1].certified == 6
    # the effective numbers are certified and the double orderings hold (at this seed)
    assert result["effective"]["per_trial"].certified_confirmed == 12
    # the certified runs are the fixture's (same trials): identical intervals
    same = result["certified"][1]["quadric_effective"]
    assert np.array_equal(same.lower, paper_runs()[0.7][2]["quadric_effective"].lower)
    data = selfcal.precise.json_from_confirmation(result)
    assert set(data) == {*KINDS, "screening"} and len(data["plain"]["per_level"]) == 2
    assert json.loads(dumps_json(data))["effective"]["per_trial"]["certified_confirmed"] == 12
    # reuse without recomputation, and bad input
    again = selfcal.precise.confirm_monte_carlo(runs, kinds=["effective"], certified=result["certified"])
    assert again["effective"]["per_trial"].to_json() == result["effective"]["per_trial"].to_json()
    with pytest.raises(ValueError, match="same number of trials"):
        selfcal.precise.confirm_monte_carlo([runs[0], selfcal.monte_carlo(3, 2, 0)])
    with pytest.raises(ValueError, match="second: expected a method other than first"):
        selfcal.precise.confirm_monte_carlo(runs, second="kruppa")
    with pytest.raises(ValueError, match="expected a non-empty sequence"):
        selfcal.precise.confirm_monte_carlo(runs[0])


def _counts(result):
    data = selfcal.precise.json_from_confirmation(result)
    data.pop("screening")
    return json.loads(dumps_json(data))


def test_the_screen_gives_the_counts_of_arb_on_every_trial():
    runs = [paper_runs()[0.0][0], paper_runs()[0.7][0]]
    everything = selfcal.precise.confirm_monte_carlo(runs, screen=False)
    screened = selfcal.precise.confirm_monte_carlo(runs)
    assert _counts(screened) == _counts(everything)
    # the paper's setting: every comparison is decided by the float64 bounds (the exact-scale
    # plain numbers are [inf, inf] by theorem, which arb could not narrow either)
    assert screened["screening"] == {"trials": 12, "sent_to_arb": 0, "screened": True}
    assert all(np.all(c[k].prec == 53) for c in screened["certified"] for k in c if k.endswith("_effective"))


def test_comparisons_the_screen_leaves_open_go_to_arb(monkeypatch):
    # a screen 100 times too coarse (still rigorous: each interval widened around itself)
    # decides nothing of the noisy level's per-trial orderings: those trials go to arb, and the
    # counts are arb's
    from selfcal.precise import _confirm

    real = _confirm.monte_carlo_screened

    def coarse(**kw):
        out = real(**kw)
        for key, enc in out.items():
            if isinstance(enc, selfcal.precise.ConditionEnclosure):
                finite = np.isfinite(enc.upper) & (enc.lower < enc.upper)
                lower = np.where(finite, np.maximum(enc.lower / 100, 1.0), enc.lower)
                upper = np.where(finite, enc.upper * 100, enc.upper)
                out[key] = selfcal.precise.ConditionEnclosure(lower, upper, enc.prec)
        return out

    monkeypatch.setattr(_confirm, "monte_carlo_screened", coarse)
    runs = [paper_runs()[0.0][0], paper_runs()[0.7][0]]
    screened = selfcal.precise.confirm_monte_carlo(runs)
    assert 0 < screened["screening"]["sent_to_arb"] <= 12
    assert _counts(screened) == _counts(selfcal.precise.confirm_monte_carlo(runs, screen=False))
    sent = screened["certified"][1]["quadric_effective"].prec
    assert np.any(sent >= 128)


@pytest.mark.thorough
def test_confirmation_of_fig2_thorough():
    levels = [round(0.1 * i, 10) for i in range(1, 16)]
    runs = [selfcal.monte_carlo(3, 100, 0, experiment="C2", scale_noise=lv, kinds=KINDS) for lv in levels]
    result = selfcal.precise.confirm_monte_carlo(runs)
    for kind in KINDS:
        entry = result[kind]["per_trial"]
        assert entry.confirmed + entry.flipped + entry.undecided == 1500
        assert entry.certified >= 1490  # noisy scales: every number is finite and separated
