"""Finding B7 and the C14 re-judgement (selfcal/audit/_covariance_report.py)."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import pytest

from selfcal.audit import _covariance as ac
from selfcal.audit import _covariance_report as cr


@cache
def _quick() -> tuple[dict[str, Any], dict[str, Any]]:
    data = ac.covariance_data(20060104, quick=True)
    return data, cr.covariance_findings(data)


def _geometry(kruppa: tuple[float, float], quadric: tuple[float, float], g: int) -> dict[str, Any]:
    """A ranking row: (predicted, observed) of each method."""
    row: dict[str, Any] = {"rig": "other", "geometry": g, "aim_spread": 0.1 * g, "draws": 10}
    for m, (p, o) in (("kruppa", kruppa), ("quadric", quadric)):
        row[f"predicted_{m}_normalised"] = row[f"predicted_{m}_pixels"] = p
        row[f"observed_{m}"] = o
        ratio = p / o
        row.update({f"ratio_{m}": ratio, f"ratio_low_{m}": ratio * 0.9, f"ratio_high_{m}": ratio * 1.1,
                    f"within_band_{m}": 0.8 <= ratio <= 1.25, f"valid_draws_{m}": 10,
                    f"zero_noise_error_{m}": 0.0, f"zero_noise_{m}": "exact"})
    return row


def _data(rows: list[dict[str, Any]]) -> dict[str, Any]:
    return {"size": {"rigs": ["other"], "validation_draws": 10, "geometries": len(rows),
                     "ranking_draws": 10}, "seed": 1, "cells": [], "geometries": rows,
            "ranking_sigma": 0.5}


def test_quick_stage_produces_b7_of_the_finding_shape() -> None:
    data, summary = _quick()
    b7 = summary["B7"]
    assert set(b7) == {"id", "title", "statement", "verdict", "summary", "evidence", "figures"}
    assert b7["id"] == "B7"
    assert b7["verdict"] in ("confirmed", "conditional", "refuted", "inconclusive")
    assert summary["c14_verdict"] in ("confirmed", "conditional", "refuted", "inconclusive")
    json.dumps({"data": data, "summary": summary}, allow_nan=False)


def test_every_share_carries_its_interval_and_the_report_reads_the_data() -> None:
    data, summary = _quick()
    a = summary["agreement"]
    assert a["low"] <= a["share"] <= a["high"]
    for row in summary["c14"].values():
        if row["share"] is not None:
            assert row["low"] <= row["share"] <= row["high"]
    for row in summary["spread"].values():
        if row["judged"]:
            assert row["low"] <= row["within"] / row["judged"] <= row["high"]
    for row in summary["zero_noise"].values():
        if row["judged"]:
            assert row["wrong_low"] <= row["wrong"] / row["judged"] <= row["wrong_high"]
    text = cr.covariance_markdown(summary, data, "rho 0.47")
    assert f"{a['agree']} of {a['trials']} geometries" in text
    assert "B1's condition-number rho: rho 0.47" in text
    assert text.strip().splitlines()[-1].startswith("**C14 re-judged")
    for c in data["cells"]:
        assert f"| {c['rig']} | {c['aim_spread']:.2f} | {c['method']} | {c['sigma']} |" in text


def test_agreement_counts_geometries_whose_orderings_match() -> None:
    rows = [
        _geometry((1.0, 1.0), (2.0, 2.0), 0),  # both say Kruppa: agree
        _geometry((1.0, 3.0), (2.0, 2.0), 1),  # predicted Kruppa, observed quadric: disagree
        _geometry((3.0, 3.0), (2.0, 2.1), 2),  # both say quadric: agree
    ]
    summary = cr.covariance_findings(_data(rows))
    assert summary["agreement"]["agree"] == 2 and summary["agreement"]["trials"] == 3
    assert summary["c14"]["other_normalised"]["kruppa_lower"] == 2


def test_a_share_whose_interval_holds_one_half_is_a_tie_and_a_clear_one_is_not() -> None:
    tie = [_geometry((1.0, 1.0), (2.0, 2.0), g) if g % 2 else _geometry((2.0, 2.0), (1.0, 1.0), g)
           for g in range(10)]
    assert cr.covariance_findings(_data(tie))["c14_verdict"] == "inconclusive"
    kruppa = [_geometry((1.0, 1.0), (2.0, 2.0), g) for g in range(20)]
    found = cr.covariance_findings(_data(kruppa))
    assert found["c14_verdict"] == "confirmed"  # control: 20 of 20 is no tie
    assert found["B7"]["verdict"] == "confirmed"


def test_a_miss_at_zero_noise_is_counted_and_named() -> None:
    rows = [_geometry((1.0, 1.0), (2.0, 2.0), g) for g in range(3)]
    rows[1]["zero_noise_error_kruppa"], rows[1]["zero_noise_kruppa"] = 383.0, "wrong"
    rows[2]["zero_noise_error_kruppa"], rows[2]["zero_noise_kruppa"] = None, None
    summary = cr.covariance_findings(_data(rows))
    z = summary["zero_noise"]["other_kruppa"]
    assert (z["exact"], z["wrong"], z["refused"], z["judged"], z["largest_wrong_miss"]) == (1, 1, 1, 2, 383.0)
    assert z["wrong_low"] <= 1 / 2 <= z["wrong_high"]
    text = cr._breakdown(_data(rows), summary["spread"], summary["zero_noise"])
    assert "other, kruppa: 1 of 3 exact, 1 wrong, 1 without a K (largest miss 383.0 px)" in text


def test_rho_meets_its_target_only_when_the_ranking_holds() -> None:
    good = [_geometry((1.0 + g, 1.0 + g), (2.0, 2.0), g) for g in range(8)]
    bad = [_geometry((1.0 + g, 8.0 - g), (2.0, 2.0), g) for g in range(8)]
    assert cr.covariance_findings(_data(good))["ranking"]["other_kruppa"]["meets_target"] is True
    assert cr.covariance_findings(_data(bad))["ranking"]["other_kruppa"]["meets_target"] is False


def test_intervals_are_exact_binomial() -> None:
    assert cr.clopper_pearson(0, 0) == (None, None)
    low, high = cr.clopper_pearson(5, 10)
    assert low == pytest.approx(0.187, abs=1e-3) and high == pytest.approx(0.813, abs=1e-3)
    assert cr.clopper_pearson(10, 10)[1] == 1.0


def test_stage_writes_the_data_and_the_figure(tmp_path: Path) -> None:
    data, _ = _quick()
    finding, section, c14_line = cr.covariance_stage(
        20060104, True, [], tmp_path / "data", data=data, figures_dir=tmp_path / "figures"
    )
    assert (tmp_path / "data" / "covariance.json").is_file()
    assert (tmp_path / "figures" / cr.FIGURE).stat().st_size > 0
    assert finding["figures"] == [f"figures/{cr.FIGURE}"]
    assert f"(figures/{cr.FIGURE})" in section
    assert c14_line.startswith("**Re-judged by the predicted error")


def _ml_record(start: str, fx: list[float | None]) -> dict[str, Any]:
    return {"rig": "other", "start": start, "sigma": 0.5, "draws": len(fx), "aim_spread": 0.4,
            "predicted_ml_std_fx": 2.0, "fx_true": 800.0, "fx": fx}


def test_the_two_starts_are_one_estimator_only_where_they_reach_one_minimum() -> None:
    rows = [_geometry((1.0, 1.0), (2.0, 2.0), g) for g in range(3)]
    for r in rows:
        r["ml_std_fx"] = 0.5
    data = _data(rows)
    shared = [800.0 + d for d in (-2.0, 1.0, 2.5, -1.5)]
    data["ml"] = [_ml_record("kruppa", [*shared, 900.0, None]),
                  _ml_record("quadric", [*shared, 801.0, 799.0])]
    ml = cr.covariance_findings(data)["ml"]["other"]
    assert ml["same_minimum"]["same"] == 4 and ml["same_minimum"]["both_converged"] == 5
    assert ml["starts"]["kruppa"]["valid_draws"] == 5 and ml["starts"]["quadric"]["valid_draws"] == 6
    assert ml["prediction_rel_difference"] == 0.0
    assert ml["excess_kruppa"]["median"] == 2.0 and ml["excess_quadric"]["median"] == 4.0
    text = cr.covariance_markdown(cr.covariance_findings(data), data)
    assert "the same minimum (fx within a relative 1e-06) in 4 of 5 draws" in text
    assert text.strip().splitlines()[-1].endswith("4 of 5 draws.")
