"""Finding B7 and the C14 re-judgement: the verdicts (selfcal/audit/_covariance_findings.py)."""

from __future__ import annotations

import json

import numpy as np

from selfcal.audit import _covariance_findings as cf
from selfcal.audit._decisions import VERDICTS
from tests.covariance_cases import (
    quick_data,
    ranking_data,
    ranking_row,
)


def test_quick_stage_produces_b7_of_the_finding_shape() -> None:
    data, summary = quick_data()
    b7 = summary["B7"]
    assert set(b7) == {"id", "title", "statement", "verdict", "summary", "evidence", "figures"}
    assert b7["id"] == "B7" and b7["statement"].startswith("Per geometry")
    assert b7["verdict"] in VERDICTS and summary["c14_verdict"] in VERDICTS
    json.dumps({"data": data, "summary": summary}, allow_nan=False)


def test_a_rig_shows_b7_when_every_geometry_names_the_better_method() -> None:
    rows = [ranking_row((1.0, 1.0), (2.0, 2.0), 0),  # predicted Kruppa, observed Kruppa
            ranking_row((3.0, 3.0), (2.0, 2.0), 1)]  # predicted quadric, observed quadric
    summary = cf.covariance_findings(ranking_data(rows))
    rig = summary["agreement"]["by_rig"]["other"]
    assert (rig["better_named"], rig["worse_named"], rig["unresolved"]) == (2, 0, 0)
    assert summary["B7"]["verdict"] == "confirmed"
    # control: one geometry whose prediction names the worse method refutes the rig
    rows.append(ranking_row((1.0, 3.0), (2.0, 2.0), 2))
    summary = cf.covariance_findings(ranking_data(rows))
    assert summary["agreement"]["by_rig"]["other"]["worse_named"] == 1
    assert summary["B7"]["verdict"] == "refuted"
    assert summary["agreement"]["agree"] == 2 and summary["agreement"]["trials"] == 3


def test_a_failure_is_the_largest_error_of_the_method_that_fails() -> None:
    """Kruppa is predicted better and is better on its draws with an estimate, but fails in 10
    of 40: counted as the largest error, its RMS is the larger, so the geometry names the worse
    method (dropping the failures would have called it the better)."""
    rows = [ranking_row((1.0, 1.0), (2.0, 2.0), 0, failures=(10, 0))]
    rig = cf.covariance_findings(ranking_data(rows))["agreement"]["by_rig"]["other"]
    assert rig["worse_named"] == 1 and rig["better_named"] == 0
    clean = cf.covariance_findings(ranking_data([ranking_row((1.0, 1.0), (2.0, 2.0), 0)]))
    assert clean["agreement"]["by_rig"]["other"]["better_named"] == 1  # control


def test_first_order_fits_by_an_equivalence_test_on_the_bootstrap_interval() -> None:
    rng = np.random.default_rng(0)
    e = rng.standard_normal(2000).tolist()
    fits = cf.ratio_record(1.0, e, 1, "t/fits")
    assert fits["decision"] == "shown" and fits["low"] < 1.0 < fits["high"]
    assert cf.ratio_record(2.0, e, 1, "t/misses")["decision"] == "refuted"
    # 30 draws cannot tell 1.15 from the band's edge 1.25: neither shown nor refuted
    assert cf.ratio_record(1.15, e[:30], 1, "t/few")["decision"] == "tie"
    # five failures in 2000 make the RMS infinite (largest error): first order misses it,
    # while the robust spread, to which a few failures are the largest deviations, still fits
    failed: list[float | None] = [*e[:-5], None, None, None, None, None]
    assert cf.ratio_record(1.0, failed, 1, "t/failed")["decision"] == "refuted"
    assert cf.ratio_record(1.0, failed, 1, "t/failed", "robust")["decision"] == "shown"
    assert cf.ratio_record(None, e, 1, "t/none")["decision"] is None


def test_a_share_whose_interval_holds_one_half_is_a_tie_and_a_clear_one_is_not() -> None:
    tie = [ranking_row((1.0, 1.0), (2.0, 2.0), g) if g % 2 else ranking_row((2.0, 2.0), (1.0, 1.0), g)
           for g in range(10)]
    assert cf.covariance_findings(ranking_data(tie))["c14_verdict"] == "inconclusive"
    kruppa = [ranking_row((1.0, 1.0), (2.0, 2.0), g) for g in range(20)]
    assert cf.covariance_findings(ranking_data(kruppa))["c14_verdict"] == "confirmed"  # control
    quadric = [ranking_row((None, 1.0), (2.0, 2.0), g) for g in range(20)]
    # a route without a prediction is the worse: the quadric is lower in every geometry
    assert cf.covariance_findings(ranking_data(quadric))["c14_verdict"] == "refuted"


def test_rho_meets_its_target_only_when_the_ranking_holds() -> None:
    good = [ranking_row((1.0 + g, 1.0 + g), (2.0, 2.0), g) for g in range(8)]
    bad = [ranking_row((1.0 + g, 8.0 - g), (2.0, 2.0), g) for g in range(8)]
    assert cf.covariance_findings(ranking_data(good))["ranking"]["other_kruppa"]["meets_target"] is True
    assert cf.covariance_findings(ranking_data(bad))["ranking"]["other_kruppa"]["meets_target"] is False
