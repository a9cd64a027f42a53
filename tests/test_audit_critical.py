"""The critical-motions stage of the audit (selfcal.audit._critical; finding B6)."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest

from selfcal._io import dumps_json
from selfcal.audit._critical import critical_data, critical_finding
from selfcal.audit._critical_report import _returned_markdown, critical_section

TABLE_KEYS = {
    "motion",
    "method",
    "n_images",
    "pairs",
    "rank",
    "needed_rank",
    "solution_dim",
    "critical",
}


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    folder = tmp_path_factory.mktemp("report") / "critical"
    return folder, critical_section(folder, 7, quick=True)


def test_b6_has_the_finding_shape_and_its_table(quick):
    folder, result = quick
    (finding,) = result["findings"]
    assert finding["id"] == "B6" and finding["verdict"] in ("confirmed", "refuted")
    assert {"id", "title", "statement", "verdict", "summary", "evidence", "figures"} <= set(finding)
    assert finding["statement"].startswith("The Kruppa equations are critical for every motion")
    rows = finding["evidence"]["table"]
    assert rows and all(set(r) == TABLE_KEYS for r in rows)
    assert {r["n_images"] for r in rows} == {3, 4, 5, 6} and {r["pairs"] for r in rows} == {
        "first",
        "all",
    }
    assert (folder / "critical_motions.png").is_file() and (folder / "critical.json").is_file()
    assert finding["figures"] == ["critical/critical_motions.png"]
    dumps_json(finding)  # JSON-safe


def test_b6_verdict_follows_the_exact_table(quick):
    _, result = quick
    finding = result["findings"][0]
    # measured: fixating is critical for Kruppa and not for the rank-3 quadric
    assert finding["verdict"] == "confirmed"
    assert finding["evidence"]["kruppa_only_families"]["kruppa"] == ["fixating"]


def test_b6_is_refuted_when_a_rank3_critical_motion_is_not_critical_for_kruppa(quick):
    # control: the same data with one rank-3-critical row made non-critical for Kruppa
    folder, _ = quick
    data = json.loads((folder / "critical.json").read_text())
    changed = copy.deepcopy(data)
    for row in changed["table"]:
        if row["motion"] == "orbital" and row["method"] == "kruppa":
            row["critical"] = False
    assert critical_finding(data, [])["verdict"] == "confirmed"
    assert critical_finding(changed, [])["verdict"] == "refuted"
    # and when no family is critical for Kruppa only
    only = copy.deepcopy(data)
    for row in only["table"]:
        if row["motion"] == "fixating" and row["method"] == "quadric_rank3":
            row["critical"] = True
    assert critical_finding(only, [])["verdict"] == "refuted"


def test_critical_data_is_reproducible(quick):
    folder, _ = quick
    assert dumps_json(critical_data(7, quick=True)) == (folder / "critical.json").read_text()


def test_section_numbers_come_from_the_data(quick):
    folder, result = quick
    data = json.loads((folder / "critical.json").read_text())
    slopes = result["findings"][0]["evidence"]["slopes"]
    md = result["markdown"]
    assert md.startswith('<a id="b6"></a>\n\n## Critical motions')
    for per in slopes.values():
        v = per["quadric"]["effective"]
        if v is not None:
            assert f"{v:.2f}" in md
    for number in re.findall(r"with (\d+) images, all pairs", md):
        assert int(number) == max(data["size"]["table_images"])
    assert "](critical/critical_motions.png)" in md


def test_c14_note_names_b6(quick):
    _, result = quick
    assert "B6" in result["c14_note"] and "fixating" in result["c14_note"]


def test_a_curve_blind_to_its_critical_family_is_stated_and_marked(quick):
    """Toward pure translation Kruppa's row-normalised condition number does not grow although
    the exact rank is 0: the section says so in words, from the data."""
    from selfcal.audit._critical import BLIND_SLOPE, blind_curves

    folder, result = quick
    data = json.loads((folder / "critical.json").read_text())
    blind = {(b["motion"], b["method"]): b for b in blind_curves(data)}
    assert set(blind) == {("pure_translation", "kruppa")}
    b = blind["pure_translation", "kruppa"]
    assert b["rank"] == 0 and b["slope_effective"] > BLIND_SLOPE
    # the unnormalised blocks vanish with the departure (slope about 1) while cond stays flat
    assert b["slope_block_size"] > 0.5
    assert all(s <= BLIND_SLOPE for s in b["other_slopes"])
    md = result["markdown"]
    assert "**The paper's measure is blind to pure_translation for kruppa.**" in md
    assert f"log-log slope {b['slope_effective']:.2f}" in md
    assert "A(s) = (lambda^2 - s) R(e')" in md
    # control: half_turns is flat too but critical for no method, so it is no blind curve
    assert not any(m == "half_turns" for m, _ in blind)
    # control: made steep, the curve is no longer blind
    steep = copy.deepcopy(data)
    steep["curves"]["families"]["pure_translation"]["kruppa"]["slope_effective"] = -1.0
    assert blind_curves(steep) == []


def test_ks_returned_on_flagged_captures_are_counted_and_named(quick):
    folder, result = quick
    data = json.loads((folder / "critical.json").read_text())
    images = data["images"]
    named = []
    for motion, family in images["families"].items():
        for method, curve in family.items():
            for d, flagged, returned, valid in zip(
                images["departures"], curve["flagged"], curve["returned_flagged"], curve["valid"],
                strict=True,
            ):
                assert 0 <= returned <= flagged <= data["size"]["image_trials"]
                assert returned <= round(valid * data["size"]["image_trials"])
                if returned:
                    named.append(f"{motion}, {method} at {d:g} rad: {returned} of the {flagged}")
    md = result["markdown"]
    heading = "**Ks that should not have been returned.**"
    none = "No linear step returned a K on a capture `selfcal diagnose` flags for it."
    # whether the linear step or diagnose calls a borderline capture first is the draw's: the
    # section says which it was, either way
    assert (heading in md) == bool(named) and (none in md) == (not named)
    for text in named:
        assert text in md
    # control: a K returned on a flagged capture is named with its count and error
    forged = copy.deepcopy(data)
    motion, method = "fixating", "quadric_n"
    curve = forged["images"]["families"][motion][method]
    k = int(np.argmax(curve["flagged"]))
    assert curve["flagged"][k] > 0, "the quick run flags captures near the family"
    curve["returned_flagged"][k], curve["flagged_error"][k] = 1, 0.25
    text = "\n".join(_returned_markdown(forged))
    d = forged["images"]["departures"][k]
    assert heading in text and none not in text
    assert f"{motion}, {method} at {d:g} rad: 1 of the {curve['flagged'][k]} flagged captures" in text
    assert "median error 0.25" in text
    # the flag is diagnose's: far from the family (0.1 rad) no capture is flagged
    assert all(c["flagged"][0] == 0 for f in images["families"].values() for c in f.values())
