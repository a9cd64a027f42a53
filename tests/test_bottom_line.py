"""The report's bottom line (selfcal.audit._bottom_line): one short sentence per finding whose
numbers come from the finding's evidence, and the answer to the paper's headline question."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path
from typing import Any

import pytest

from selfcal.audit._bottom_line import (
    SENTENCES,
    bottom_line_markdown,
    finding_sentence,
    headline_paragraph,
)
from selfcal.audit._config import REAL_IDS

REPO = Path(__file__).resolve().parent.parent
#: The committed default audit: real evidence of every finding, C1..C14 and B1..B5.
CLAIMS_JSON = REPO / "audit_reports" / "claims.json"
MAX_WORDS = 30

# a number not glued to a name (C1, sigma_3, float32), a multiplier "x1.4" counts as 1.4
_NUMBER = re.compile(r"(?<![A-Za-z_\d.])\d+(?:\.\d+)?(?:e[+-]\d+)?")
_BULLET = re.compile(r"^- \*\*\[(?P<id>[CBR]\d+)\]\(#(?P<anchor>[cbr]\d+)\)\*\* (?P<verdict>[a-z-]+): (?P<text>.*)\.$")


def _numbers(text: str) -> list[str]:
    return _NUMBER.findall(re.sub(r"(?<![A-Za-z])x(?=\d)", "", text))


def _evidence_numbers(evidence: Any) -> set[str]:
    """Every number of the evidence as the report prints it (3 or 2 significant digits, a share
    as a percentage), the numbers inside its strings and keys, and the lengths of its lists."""
    out: set[str] = set()

    def walk(x: Any) -> None:
        if isinstance(x, bool) or x is None:
            return
        if isinstance(x, int | float):
            out.update({str(x), f"{x:.3g}", f"{x:.2g}", f"{100 * x:.0f}"})
        elif isinstance(x, str):
            out.update(_NUMBER.findall(x))
        elif isinstance(x, dict):
            for k, v in x.items():
                walk(k)
                walk(v)
        elif isinstance(x, list):
            out.add(str(len(x)))
            for v in x:
                walk(v)

    walk(evidence)
    return out


@pytest.fixture(scope="module")
def findings() -> list[dict[str, Any]]:
    return json.loads(CLAIMS_JSON.read_text(encoding="utf-8"))["claims"]


def _bullets(markdown: str) -> dict[str, re.Match[str]]:
    matches = [_BULLET.match(line) for line in markdown.splitlines() if line.startswith("- ")]
    assert all(matches), markdown
    return {m["id"]: m for m in matches if m}


def test_one_sentence_per_finding_in_report_order(findings) -> None:
    markdown = bottom_line_markdown(findings)
    assert markdown.startswith("## Bottom line\n")
    bullets = _bullets(markdown)
    assert list(bullets) == [f["id"] for f in findings]
    # every claim C1..C14 and finding B1..B5 has a builder; B6, B7 and R1.. bring their
    # deciding text
    deciding = {"B6", "B7", *REAL_IDS}
    assert set(bullets) - deciding == set(SENTENCES)
    assert all(f["evidence"]["deciding"]["text"] for f in findings if f["id"] in deciding)
    for f in findings:
        m = bullets[f["id"]]
        assert m["anchor"] == f["id"].lower()
        assert m["verdict"] == f["verdict"]
        assert m["text"] != "the evidence is in its section", f["id"]  # the builder read the evidence


def test_each_sentence_is_short(findings) -> None:
    for line in bottom_line_markdown(findings).splitlines():
        if line.startswith("- "):
            assert len(line[2:].split()) <= MAX_WORDS, line


def test_every_number_in_a_sentence_is_in_the_findings_evidence(findings) -> None:
    for f in findings:
        sentence = finding_sentence(f)
        known = _evidence_numbers(f["evidence"])
        numbers = _numbers(sentence)
        assert numbers, (f["id"], sentence)  # the number that decides the verdict is printed
        missing = [n for n in numbers if n not in known]
        assert not missing, (f["id"], sentence, missing)


def test_a_sentence_follows_its_evidence(findings) -> None:
    """Control: change the deciding number in the evidence and the sentence changes with it."""
    b5 = copy.deepcopy(next(f for f in findings if f["id"] == "B5"))
    before = finding_sentence(b5)
    b5["evidence"]["decisions"]["shown"] = 987
    after = finding_sentence(b5)
    assert "987" in after and "987" not in before


def test_the_headline_answers_from_c14_and_the_b_findings(findings) -> None:
    by_id = {f["id"]: f for f in findings}
    text = headline_paragraph(by_id)
    assert text.startswith("**Is Kruppa more robust")
    for link in ("(#c14)", "(#b1)", "(#b2)", "(#b3)", "(#b5)", "(#claims)", "(#beyond-the-paper)"):
        assert link in text
    known = set().union(
        *(_evidence_numbers(by_id[i]["evidence"]) for i in ("C14", "B1", "B2", "B3", "B5", "B6", "B7"))
    )
    missing = [n for n in _numbers(text) if n not in known]
    assert not missing, missing
    assert headline_paragraph({k: v for k, v in by_id.items() if k != "C14"}) == ""
    assert headline_paragraph(by_id) in bottom_line_markdown(findings)


def test_the_answer_follows_the_verdict_of_c14(findings) -> None:
    by_id = {f["id"]: copy.deepcopy(f) for f in findings}
    answers = set()
    for verdict in ("confirmed", "refuted", "ill-posed"):
        by_id["C14"]["verdict"] = verdict
        answers.add(headline_paragraph(by_id).split("([C14]")[0])
    assert len(answers) == 3


# --- the "deciding" entry ------------------------------------------------------------------


def _synthetic(fid: str, evidence: dict[str, Any]) -> dict[str, Any]:
    return {"id": fid, "verdict": "conditional", "evidence": evidence}


def test_a_deciding_text_is_printed_instead_of_the_built_sentence() -> None:
    own = _synthetic("B5", {"normalised_better_cells": 3, "cells_compared": 4,
                            "decisions": {"shown": 3, "refuted": 0, "tie": 1}})
    assert "lower in 3 of 4" in finding_sentence(own) and "tied in 1" in finding_sentence(own)
    deciding = _synthetic(
        "B5",
        {"normalised_better_cells": 3, "cells_compared": 4,
         "deciding": {"text": "normalisation wins in 3 of 4 cells.", "value": 3}},
    )
    assert finding_sentence(deciding) == "normalisation wins in 3 of 4 cells"
    assert "- **[B5](#b5)** conditional: normalisation wins in 3 of 4 cells." in bottom_line_markdown([deciding])


def test_a_deciding_text_serves_a_finding_without_a_builder() -> None:
    new = _synthetic("B9", {"deciding": {"text": "a new finding, 7 of 8"}})
    assert finding_sentence(new) == "a new finding, 7 of 8"


@pytest.mark.parametrize("deciding", [{}, {"text": ""}, {"value": 1}])
def test_an_empty_deciding_entry_falls_back_to_the_built_sentence(deciding) -> None:
    f = _synthetic("B1", {"paper_measure_predicting": 2, "paper_measure_cells": 5,
                          "paper_measure_rho_max": 0.25, "deciding": deciding})
    assert finding_sentence(f).startswith("the paper's condition number predicts the linear-step error in 2 of 5")


def test_evidence_of_another_shape_gives_a_pointer_not_an_error() -> None:
    assert finding_sentence(_synthetic("C6", {"cells": []})) == "the evidence is in its section"
    assert finding_sentence(_synthetic("Z1", {})) == "the evidence is in its section"
