"""Finding B7 and the C14 re-judgement (selfcal/audit/_covariance_report.py)."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from selfcal.audit import _covariance as ac
from selfcal.audit import _covariance_report as cr
from selfcal.audit._decisions import VERDICTS

DRAWS = 40


@cache
def _quick() -> tuple[dict[str, Any], dict[str, Any]]:
    data = ac.covariance_data(20060104, quick=True)
    return data, cr.covariance_findings(data)


def _errors(rms: float, failures: int = 0, draws: int = DRAWS) -> list[float | None]:
    """Draws of RMS ``rms`` exactly (+-rms alternating), the last ``failures`` without an estimate."""
    e: list[float | None] = [rms if i % 2 else -rms for i in range(draws)]
    for i in range(failures):
        e[draws - 1 - i] = None
    return e


def _geometry(kruppa: tuple[float | None, float], quadric: tuple[float | None, float], g: int,
              failures: tuple[int, int] = (0, 0)) -> dict[str, Any]:
    """A ranking row: (predicted, observed RMS) of each method."""
    row: dict[str, Any] = {"rig": "other", "geometry": g, "aim_spread": 0.1 * g, "draws": DRAWS}
    for (m, (p, o)), f in zip((("kruppa", kruppa), ("quadric", quadric)), failures, strict=True):
        row[f"predicted_{m}_normalised"] = row[f"predicted_{m}_pixels"] = p
        row[f"observed_{m}"] = o
        row.update({f"errors_fx_{m}": _errors(o, f), f"failed_draws_{m}": f, f"draws_{m}": DRAWS,
                    f"valid_draws_{m}": DRAWS - f, f"ratio_{m}": None if p is None else p / o,
                    f"zero_noise_error_{m}": 0.0, f"zero_noise_{m}": "exact"})
    return row


def _data(rows: list[dict[str, Any]]) -> dict[str, Any]:
    return {"size": {"rigs": ["other"], "validation_draws": DRAWS, "geometries": len(rows),
                     "ranking_draws": DRAWS}, "seed": 1, "cells": [], "geometries": rows,
            "ranking_sigma": 0.5}


def test_quick_stage_produces_b7_of_the_finding_shape() -> None:
    data, summary = _quick()
    b7 = summary["B7"]
    assert set(b7) == {"id", "title", "statement", "verdict", "summary", "evidence", "figures"}
    assert b7["id"] == "B7" and b7["statement"].startswith("Per geometry")
    assert b7["verdict"] in VERDICTS and summary["c14_verdict"] in VERDICTS
    json.dumps({"data": data, "summary": summary}, allow_nan=False)


def test_every_cell_reports_its_failures_and_the_report_reads_the_data() -> None:
    data, summary = _quick()
    a = summary["agreement"]
    assert a["low"] <= a["share"] <= a["high"]
    for row in summary["c14"].values():
        if row["share"] is not None:
            assert row["low"] <= row["share"] <= row["high"]
    for cell, raw in zip(summary["validation"]["cells"], data["cells"], strict=True):
        f = cell["failures"]
        assert (f["failures"], f["trials"]) == (raw["failed_draws"], raw["draws"])
        assert f["interval"][0] <= f["rate"] <= f["interval"][1]
        assert raw["valid_draws"] + raw["failed_draws"] == raw["draws"] == len(raw["errors_fx"])
    for row in summary["zero_noise"].values():
        if row["judged"]:
            assert row["wrong_low"] <= row["wrong"] / row["judged"] <= row["wrong_high"]
    text = cr.covariance_markdown(summary, data, "rho 0.47")
    assert f"Point estimates agree in {a['agree']} of {a['trials']} geometries" in text
    assert "B1's condition-number rho: rho 0.47" in text
    assert text.strip().splitlines()[-1].startswith("**C14 re-judged")
    for c in data["cells"]:
        assert f"| {c['rig']} | {c['aim_spread']:.2f} | {c['method']} | {c['sigma']} |" in text


def test_a_rig_shows_b7_when_every_geometry_names_the_better_method() -> None:
    rows = [_geometry((1.0, 1.0), (2.0, 2.0), 0),  # predicted Kruppa, observed Kruppa
            _geometry((3.0, 3.0), (2.0, 2.0), 1)]  # predicted quadric, observed quadric
    summary = cr.covariance_findings(_data(rows))
    rig = summary["agreement"]["by_rig"]["other"]
    assert (rig["better_named"], rig["worse_named"], rig["unresolved"]) == (2, 0, 0)
    assert summary["B7"]["verdict"] == "confirmed"
    # control: one geometry whose prediction names the worse method refutes the rig
    rows.append(_geometry((1.0, 3.0), (2.0, 2.0), 2))
    summary = cr.covariance_findings(_data(rows))
    assert summary["agreement"]["by_rig"]["other"]["worse_named"] == 1
    assert summary["B7"]["verdict"] == "refuted"
    assert summary["agreement"]["agree"] == 2 and summary["agreement"]["trials"] == 3


def test_a_failure_is_the_largest_error_of_the_method_that_fails() -> None:
    """Kruppa is predicted better and is better on its draws with an estimate, but fails in 10
    of 40: counted as the largest error, its RMS is the larger, so the geometry names the worse
    method (dropping the failures would have called it the better)."""
    rows = [_geometry((1.0, 1.0), (2.0, 2.0), 0, failures=(10, 0))]
    rig = cr.covariance_findings(_data(rows))["agreement"]["by_rig"]["other"]
    assert rig["worse_named"] == 1 and rig["better_named"] == 0
    clean = cr.covariance_findings(_data([_geometry((1.0, 1.0), (2.0, 2.0), 0)]))
    assert clean["agreement"]["by_rig"]["other"]["better_named"] == 1  # control


def test_first_order_fits_by_an_equivalence_test_on_the_bootstrap_interval() -> None:
    rng = np.random.default_rng(0)
    e = rng.standard_normal(2000).tolist()
    fits = cr.ratio_record(1.0, e, 1, "t/fits")
    assert fits["decision"] == "shown" and fits["low"] < 1.0 < fits["high"]
    assert cr.ratio_record(2.0, e, 1, "t/misses")["decision"] == "refuted"
    # 30 draws cannot tell 1.15 from the band's edge 1.25: neither shown nor refuted
    assert cr.ratio_record(1.15, e[:30], 1, "t/few")["decision"] == "tie"
    # five failures in 2000 make the RMS infinite (largest error): first order misses it,
    # while the robust spread, to which a few failures are the largest deviations, still fits
    failed: list[float | None] = [*e[:-5], None, None, None, None, None]
    assert cr.ratio_record(1.0, failed, 1, "t/failed")["decision"] == "refuted"
    assert cr.ratio_record(1.0, failed, 1, "t/failed", "robust")["decision"] == "shown"
    assert cr.ratio_record(None, e, 1, "t/none")["decision"] is None


def test_a_share_whose_interval_holds_one_half_is_a_tie_and_a_clear_one_is_not() -> None:
    tie = [_geometry((1.0, 1.0), (2.0, 2.0), g) if g % 2 else _geometry((2.0, 2.0), (1.0, 1.0), g)
           for g in range(10)]
    assert cr.covariance_findings(_data(tie))["c14_verdict"] == "inconclusive"
    kruppa = [_geometry((1.0, 1.0), (2.0, 2.0), g) for g in range(20)]
    assert cr.covariance_findings(_data(kruppa))["c14_verdict"] == "confirmed"  # control
    quadric = [_geometry((None, 1.0), (2.0, 2.0), g) for g in range(20)]
    # a route without a prediction is the worse: the quadric is lower in every geometry
    assert cr.covariance_findings(_data(quadric))["c14_verdict"] == "refuted"


def test_a_miss_at_zero_noise_is_counted_and_named() -> None:
    rows = [_geometry((1.0, 1.0), (2.0, 2.0), g) for g in range(3)]
    rows[1]["zero_noise_error_kruppa"], rows[1]["zero_noise_kruppa"] = 383.0, "wrong"
    rows[2]["zero_noise_error_kruppa"], rows[2]["zero_noise_kruppa"] = None, None
    summary = cr.covariance_findings(_data(rows))
    z = summary["zero_noise"]["other_kruppa"]
    assert (z["exact"], z["wrong"], z["refused"], z["judged"], z["largest_wrong_miss"]) == (1, 1, 1, 2, 383.0)
    assert z["wrong_low"] <= 1 / 2 <= z["wrong_high"]
    text = cr._breakdown(_data(rows), summary["validation"], summary["spread"], summary["zero_noise"])
    assert "other, kruppa: 1 of 3 exact, 1 wrong, 1 without a K (largest miss 383.0 px)" in text


def test_rho_meets_its_target_only_when_the_ranking_holds() -> None:
    good = [_geometry((1.0 + g, 1.0 + g), (2.0, 2.0), g) for g in range(8)]
    bad = [_geometry((1.0 + g, 8.0 - g), (2.0, 2.0), g) for g in range(8)]
    assert cr.covariance_findings(_data(good))["ranking"]["other_kruppa"]["meets_target"] is True
    assert cr.covariance_findings(_data(bad))["ranking"]["other_kruppa"]["meets_target"] is False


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
    summary = cr.covariance_findings(data)
    ml = summary["ml"]["other"]
    assert ml["same_minimum"]["same"] == 4 and ml["same_minimum"]["both_converged"] == 5
    assert ml["same_minimum"]["draws"] == 6
    assert ml["starts"]["kruppa"]["converged"] == 5 and ml["starts"]["quadric"]["converged"] == 6
    assert ml["starts"]["kruppa"]["failures"]["failures"] == 1
    assert ml["prediction_rel_difference"] == 0.0
    assert ml["excess_kruppa"]["median"] == 2.0 and ml["excess_quadric"]["median"] == 4.0
    total = summary["same_minimum_total"]
    assert total["fewest_converged"] == {"rig": "other", "start": "kruppa", "converged": 5, "draws": 6}
    text = cr.covariance_markdown(summary, data)
    assert "in 4 of the 5 draws where both converged, of 6" in text
    # every denominator is stated: the draws where both converged, of all draws, and the fewest
    assert text.strip().splitlines()[-1].endswith(
        "4 of the 5 draws in which both adjustments converged (of 6 draws; the fewest converged"
        " from the kruppa start on the other rig, 5 of 6)."
    )
