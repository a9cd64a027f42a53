"""The report's "Real captures" section (selfcal/audit/_real.py computes, selfcal/audit/_real_report.py
renders): the findings' shape, every number of the Markdown read from real.json, the quick run."""

from __future__ import annotations

import copy
import json
import re
import time
from typing import Any

import numpy as np
import pytest

from selfcal._io import dumps_json
from selfcal.audit._config import REAL_IDS
from selfcal.audit._decisions import DECISIONS, RULES, verdict_from_tally
from selfcal.audit._real import (
    QUICK_CAPTURES,
    QUICK_POINTS,
    WITHIN_STD,
    _cells_r4,
    real_data,
    subsample,
)
from selfcal.audit._real_report import FIGURE, real_markdown, real_section
from selfcal.images._calibration import PRIORS_ALONE

SEED = 20060104
#: The quick run must stay a smoke test: well under the audit's budget for the section.
QUICK_SECONDS = 20.0

#: A number of the Markdown: not part of a word or an identifier (fountain-p11, R1, C14).
NUMBER = re.compile(r"(?<![\w.\-])-?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])")


@pytest.fixture(scope="module")
def section(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    folder = tmp_path_factory.mktemp("report") / "real"
    start = time.perf_counter()
    result = real_section(folder, SEED, quick=True)
    seconds = time.perf_counter() - start
    data = json.loads((folder / "real.json").read_text(encoding="utf-8"))
    return {"result": result, "data": data, "folder": folder, "seconds": seconds}


def test_quick_run_is_small_and_fast(section):
    data = section["data"]
    assert section["seconds"] < QUICK_SECONDS
    assert [c["id"] for c in data["captures"]] == list(QUICK_CAPTURES)
    assert all(c["points"] <= QUICK_POINTS for c in data["captures"])
    assert (section["folder"] / FIGURE).stat().st_size > 0


def test_findings_are_decided_by_the_decision_table(section):
    findings = section["result"]["findings"]
    assert [f["id"] for f in findings] == list(REAL_IDS) and set(REAL_IDS) <= set(RULES)
    for f in findings:
        assert {"id", "title", "statement", "claim", "verdict", "summary", "evidence", "figures"} <= set(f)
        counts = f["evidence"]["decisions"]
        assert set(counts) == set(DECISIONS)
        assert sum(counts.values()) == len(f["evidence"]["cells"])
        assert f["verdict"] == verdict_from_tally(counts)
        # the bottom line's sentence: the statement's short form and the counts, in 30 words
        text = f["evidence"]["deciding"]["text"]
        assert text.endswith(": " + f["summary"]) and len(text.split()) <= 30


def test_refusals_are_counted_not_dropped(section):
    data = section["data"]
    rows = [r for r in data["rows"] if r["shared"] is None]
    r2 = next(f for f in data["findings"] if f["id"] == "R2")
    assert len(r2["evidence"]["cells"]) == len(rows)
    refused = sum(r["params"] is None for r in rows)
    assert r2["evidence"]["decisions"]["refuted"] >= refused
    n_rows = len(data["captures"]) * 2 * 3 * 2  # priors, routes, linear or bundle
    assert len(data["rows"]) == n_rows


def test_errors_and_within_std_follow_from_the_params(section):
    data = section["data"]
    truth = {c["id"]: np.array(c["truth"]) for c in data["captures"]}
    for r in data["rows"]:
        if r["params"] is None:
            assert r["error_px"] is None and r["within_std"] is None
            continue
        error = np.array(r["params"][:2]) - truth[r["capture"]][:2]
        assert np.allclose(r["error_px"], error, rtol=1e-12, atol=0)
        if r["std"] is not None:
            assert r["within_std"] == bool(np.all(np.abs(error) <= WITHIN_STD * np.array(r["std"][:2])))


def _numbers_of(value: Any, out: set[str]) -> None:
    if isinstance(value, dict):
        for v in value.values():
            _numbers_of(v, out)
    elif isinstance(value, list):
        for v in value:
            _numbers_of(v, out)
    elif isinstance(value, bool) or value is None:
        return
    elif isinstance(value, (int, float)):
        out.update({f"{value:.3g}", f"{value:.0f}", f"{value:g}", str(value)})
        if float(value).is_integer():
            out.add(str(int(value)))
    elif isinstance(value, str):
        out.update(NUMBER.findall(value))


def test_every_number_of_the_markdown_comes_from_the_json(section):
    data = section["data"]
    markdown = real_markdown(data, "real/" + FIGURE)
    allowed: set[str] = set()
    _numbers_of(data, allowed)
    allowed |= {str(len(c["views"])) for c in data["captures"]} | {str(len(data["captures"]))}
    # how many starts from the priors alone a refused bundle adjustment tried: its reasons
    allowed |= {
        str(len(r["reason"].partition(PRIORS_ALONE)[2].split("; ")))
        for r in data["rows"] if r["reason"] and PRIORS_ALONE in r["reason"]
    }
    text = markdown.replace("real/" + FIGURE, "")
    found = NUMBER.findall(text)
    assert found, "the section prints numbers"
    assert sorted(set(found) - allowed) == []


def test_a_changed_json_changes_the_rendering(section):
    """Control: the renderer reads the data, not constants."""
    data = copy.deepcopy(section["data"])
    before = real_markdown(data, FIGURE)
    row = data["rows"][0]  # made a calibration, whatever the quick capture gave
    row["status"], row["params"] = "ok", [700.0, 700.0, 0.0, 320.0, 240.0]
    row["error_px"] = [123.456, -7.89]
    row["error_percent"] = [4.321, -0.5]
    data["findings"][0]["verdict"] = "ill-posed"
    after = real_markdown(data, FIGURE)
    assert after != before
    assert "123 (4.32 %)" in after and "-7.89 (-0.5 %)" in after
    assert "**R1** (ill-posed)" in after


def test_a_refused_bundle_adjustment_shows_its_own_reason(section):
    """A bundle adjustment that fell back on the priors alone is shown with the reason its
    starts failed, not only the linear step's."""
    data = copy.deepcopy(section["data"])
    row = next(r for r in data["rows"] if r["bundle"])
    row["status"], row["params"], row["std"] = "bundle", None, None
    row["error_px"] = row["error_percent"] = row["within_std"] = row["std_ratio"] = None
    row["reason"] = (
        "x: the capture is near-critical for the scale-free kruppa equations; nearest motion family"
        f" orbital{PRIORS_ALONE}the bundle adjustment did not converge (start one);"
        " the bundle adjustment did not converge (start two)"
    )
    markdown = real_markdown(data, FIGURE)
    assert (
        "x: the capture is near-critical for the scale-free kruppa equations; then from the priors"
        " alone (the first of 2 starts): the bundle adjustment did not converge (start one)"
    ) in markdown
    assert "(start two)" not in markdown and "nearest motion family orbital" not in markdown
    # control: a linear refusal alone keeps its first clause
    row["reason"] = "x: no positive definite conic; the second clause"
    markdown = real_markdown(data, FIGURE)
    assert "x: no positive definite conic" in markdown and "the second clause" not in markdown


def test_same_seed_gives_byte_identical_json(section):
    again = real_data(SEED, quick=True)
    assert dumps_json(again) == (section["folder"] / "real.json").read_text(encoding="utf-8")


def test_subsample_is_keyed_and_prefers_the_most_seen():
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 100, (5, 50, 2))
    x[rng.uniform(size=(5, 50)) < 0.5] = np.nan
    keep = subsample(x, 12, SEED, "capture")
    assert np.array_equal(keep, subsample(x, 12, SEED, "capture"))
    seen = (~np.isnan(x[..., 0])).sum(axis=0)
    assert keep.size == 12 and np.all(np.diff(keep) > 0)
    assert seen[keep].min() >= np.sort(seen)[::-1][11] and seen[keep].min() >= 2
    assert not np.array_equal(subsample(x, 12, SEED, "capture"), subsample(x, 12, SEED + 1, "capture")) or (
        np.sort(seen)[::-1][11] != np.sort(seen)[::-1][12]  # no tie at the cut: the draw decides nothing
    )


def _row(method: str, error: float | None, bundle: bool = False) -> dict[str, Any]:
    return {"capture": "c", "method": method, "priors": "none", "bundle": bundle,
            "error_percent": None if error is None else [error, error / 2]}


@pytest.mark.parametrize(
    ("kruppa", "quadric", "decision"),
    [(1.0, 2.0, "shown"), (2.0, 1.0, "refuted"), (None, 5.0, "refuted"), (5.0, None, "shown"),
     (None, None, "tie"), (3.0, 3.0, "tie"), (-3.0, 3.0, "tie")],
)
def test_c14_on_real_captures_counts_a_refusal_as_the_worst(kruppa, quadric, decision):
    rows = [_row("kruppa", kruppa), _row("quadric", quadric), _row("quadric_rank3", quadric)]
    cells = _cells_r4(rows)
    assert [c["decision"] for c in cells] == [decision, decision]

