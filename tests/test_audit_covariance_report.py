"""The report section of finding B7 and the C14 re-judgement (selfcal/audit/_covariance_report.py)."""

from __future__ import annotations

from pathlib import Path

from selfcal.audit import _covariance_findings as cf
from selfcal.audit import _covariance_report as cr
from tests.covariance_cases import (
    ml_record,
    quick_data,
    ranking_data,
    ranking_row,
)


def test_every_cell_reports_its_failures_and_the_report_reads_the_data() -> None:
    data, summary = quick_data()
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


def test_a_miss_at_zero_noise_is_counted_and_named() -> None:
    rows = [ranking_row((1.0, 1.0), (2.0, 2.0), g) for g in range(3)]
    rows[1]["zero_noise_error_kruppa"], rows[1]["zero_noise_kruppa"] = 383.0, "wrong"
    rows[2]["zero_noise_error_kruppa"], rows[2]["zero_noise_kruppa"] = None, None
    summary = cf.covariance_findings(ranking_data(rows))
    z = summary["zero_noise"]["other_kruppa"]
    assert (z["exact"], z["wrong"], z["refused"], z["judged"], z["largest_wrong_miss"]) == (1, 1, 1, 2, 383.0)
    assert z["wrong_low"] <= 1 / 2 <= z["wrong_high"]
    text = cr._breakdown(ranking_data(rows), summary["validation"], summary["spread"], summary["zero_noise"])
    assert "other, kruppa: 1 of 3 exact, 1 wrong, 1 without a K (largest miss 383.0 px)" in text


def test_stage_writes_the_data_and_the_figure(tmp_path: Path) -> None:
    data, _ = quick_data()
    finding, section, c14_line = cr.covariance_stage(
        20060104, True, [], tmp_path / "data", data=data, figures_dir=tmp_path / "figures"
    )
    assert (tmp_path / "data" / "covariance.json").is_file()
    assert (tmp_path / "figures" / cf.FIGURE).stat().st_size > 0
    assert finding["figures"] == [f"figures/{cf.FIGURE}"]
    assert f"(figures/{cf.FIGURE})" in section
    assert c14_line.startswith("**Re-judged by the predicted error")


def test_the_two_starts_are_one_estimator_only_where_they_reach_one_minimum() -> None:
    rows = [ranking_row((1.0, 1.0), (2.0, 2.0), g) for g in range(3)]
    for r in rows:
        r["ml_std_fx"] = 0.5
    data = ranking_data(rows)
    shared = [800.0 + d for d in (-2.0, 1.0, 2.5, -1.5)]
    data["ml"] = [ml_record("kruppa", [*shared, 900.0, None]),
                  ml_record("quadric", [*shared, 801.0, 799.0])]
    summary = cf.covariance_findings(data)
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
