"""The paper's conclusion C14 judged from the findings it reads (selfcal.audit._synthesis)."""

from __future__ import annotations

from typing import Any

from selfcal.audit._config import AuditConfig
from selfcal.audit._finding import Finding
from selfcal.audit._synthesis import claim_C14

CFG = AuditConfig(trials=100)


def _cell(factor: str, label: str, kind: str, count: int) -> dict[str, Any]:
    return {
        "setting": {"factor": factor, "label": label, "kwargs": {}},
        "kind": kind,
        "quadric_larger": count,
        "trials": 100,
        "meaningful": True,
    }


def _c14(paper: int, other: int) -> Finding:
    cells = [
        _cell("default", "paper setting", "effective", paper),
        _cell("translation scale", "0.1", "effective", other),
        _cell("rotation angle", "0-10 deg", "effective", 0),  # not a gauge: ignored
    ]
    c1 = Finding("C1", "", "", "conditional", "", {"per_image_count": {"3": cells}})
    return claim_C14(CFG, {"findings": {"C1": c1}})


def test_a_tie_against_a_win_is_gauge_dependent_not_a_change_of_hands() -> None:
    """A tie and a win: the share moves with the gauge (reported) but no cell is refuted, so by
    the decision table the claim is inconclusive (shown in some cells, ties in the others);
    the move of the share does not enter the verdict, for the claim or for its negation."""
    finding = _c14(50, 100)
    assert finding.verdict == "inconclusive"
    assert finding.evidence["decisions"] == {"shown": 1, "refuted": 0, "tie": 1}
    assert finding.evidence["changing_hands_kinds"] == []
    assert finding.evidence["gauge_dependent_kinds"] == ["effective"]
    assert "50/100" in finding.summary
    assert _c14(50, 0).verdict == "inconclusive"  # the mirror: a tie and a loss
    # control: intervals on opposite sides of 1/2 do change hands
    flipped = _c14(30, 90)
    assert flipped.verdict == "ill-posed"
    assert flipped.evidence["changing_hands_kinds"] == ["effective"]


def test_a_win_in_every_gauge_confirms() -> None:
    assert _c14(99, 97).verdict == "confirmed"
    # control, the labels swapped: the quadric wins in every gauge
    assert _c14(1, 3).verdict == "refuted"
