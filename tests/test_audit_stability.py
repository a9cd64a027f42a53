"""Verdict stability: the claims judged again at other trial counts, and the flag on changes."""

from __future__ import annotations

import json
import re
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from selfcal._cli import main
from selfcal._io import dumps_json
from selfcal.audit._config import CLAIM_IDS, AuditConfig
from selfcal.audit._finding import Finding
from selfcal.audit._stability import (
    DEFAULT_TRIAL_COUNTS,
    PAPER_TRIALS,
    claims_and_stability,
    headline_verdicts,
    stability_data,
    stability_flag,
    study_trial_counts,
    trial_counts_from_text,
)


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The quick audit of the paper's claims (the study judges only those) with the stability
    table at 30, 20 and 10 trials."""
    out = tmp_path_factory.mktemp("stability")
    argv = ["audit", "--quick", "--quiet", "--stability", "30,20,10", "--out", str(out)]
    assert main([*argv, "--only", ",".join(CLAIM_IDS)]) == 0
    return out


def test_every_claim_has_a_verdict_and_deciding_sentence_at_every_count(report: Path) -> None:
    data = json.loads((report / "stability.json").read_text(encoding="utf-8"))
    assert data["trial_counts"] == [10, 20, 30]
    assert [c["id"] for c in data["claims"]] == list(CLAIM_IDS)
    for claim in data["claims"]:
        assert [r["trials"] for r in claim["rows"]] == [10, 20, 30]
        assert all(r["deciding"] for r in claim["rows"])
    table = (report / "stability.md").read_text(encoding="utf-8")
    assert "| claim | 10 trials | 20 trials | 30 trials | changes |" in table
    assert "< 0 %" not in table  # a rate bound never rounds to zero


#: Claims of the study run again one after another: one with certified recomputations and
#: figures (C1), one whose verdict changes with the count at these counts (C5), an image-side
#: calibration (C9) and one computed without sweeps (C12).
ONE_AFTER_ANOTHER = ("C1", "C5", "C9", "C12")


def test_the_counts_side_by_side_write_the_study_of_one_after_another(
    report: Path, tmp_path: Path
) -> None:
    # the fixture measured its counts side by side on two processes; here one after another
    argv = ["audit", "--quick", "--quiet", "--workers", "1", "--stability", "30,20,10"]
    assert main([*argv, "--only", ",".join(ONE_AFTER_ANOTHER), "--out", str(tmp_path)]) == 0
    for name in ("stability.json", "claims.json"):
        fresh, pooled = (json.loads((folder / name).read_text(encoding="utf-8")) for folder in (tmp_path, report))
        by_id = {claim["id"]: claim for claim in pooled["claims"]}
        assert [claim["id"] for claim in fresh["claims"]] == list(ONE_AFTER_ANOTHER)
        for claim in fresh["claims"]:
            assert dumps_json(claim) == dumps_json(by_id[claim["id"]]), (name, claim["id"])
        for data in (fresh, pooled):  # the rest but the selection is the same
            data.pop("claims")
            data.get("settings", {}).pop("only", None)
        assert fresh == pooled, name


def test_the_run_at_the_report_trial_count_is_the_report(report: Path) -> None:
    claims = json.loads((report / "claims.json").read_text(encoding="utf-8"))["claims"]
    verdicts = {c["id"]: c["verdict"] for c in claims}
    data = json.loads((report / "stability.json").read_text(encoding="utf-8"))
    for claim in data["claims"]:
        assert claim["rows"][1]["verdict"] == verdicts[claim["id"]]
    readme = (report / "README.md").read_text(encoding="utf-8")
    assert "stability.md" in readme


def _finding(cid: str, verdict: str, count: int) -> Finding:
    deciding = {"text": f"{count} of the trials", "count": count, "interval": [0.1, 0.9]}
    return Finding(cid, "t", "", verdict, "s", {"deciding": deciding})


def test_a_verdict_that_changes_is_flagged_and_a_steady_one_is_not() -> None:
    runs = [
        (100, {"C1": _finding("C1", "confirmed", 100), "C6": _finding("C6", "confirmed", 3)}),
        (10000, {"C1": _finding("C1", "refuted", 9990), "C6": _finding("C6", "confirmed", 4)}),
    ]
    data = stability_data(1, runs)
    changes = {c["id"]: c["changes"] for c in data["claims"]}
    assert changes == {"C1": True, "C6": False}
    assert data["claims"][0]["rows"][1]["numbers"] == {
        "count": 9990.0,
        "interval[0]": 0.1,
        "interval[1]": 0.9,
    }
    flag = stability_flag(data)
    assert "C1 (confirmed at 100 -> refuted at 10000)" in flag and "C6" not in flag
    steady = stability_data(1, [(n, {"C6": _finding("C6", "confirmed", 1)}) for n in (10, 20)])
    assert stability_flag(steady).startswith("Every verdict is the same")


def _claims_at(calls: list[tuple[int, str]]) -> Callable[[AuditConfig], dict[str, Finding]]:
    """A stand-in for a run of the claims: its verdict depends on the trial count."""

    def claims_at(cfg: AuditConfig) -> dict[str, Finding]:
        calls.append((cfg.trials, threading.current_thread().name))
        time.sleep(0.05)  # long enough for the other counts' threads to start
        verdict = "confirmed" if cfg.trials < 1000 else "refuted"
        return {"C1": _finding("C1", verdict, cfg.trials)}

    return claims_at


def test_every_count_is_measured_once_and_side_by_side_in_threads() -> None:
    cfg = AuditConfig(trials=100)
    sequential: list[tuple[int, str]] = []
    side_by_side: list[tuple[int, str]] = []
    findings, data = claims_and_stability(cfg, (100, 1000, 10000), _claims_at(sequential))
    again, data_again = claims_and_stability(
        cfg, (100, 1000, 10000), _claims_at(side_by_side), concurrent=True
    )
    assert sorted(n for n, _ in sequential) == sorted(n for n, _ in side_by_side) == [100, 1000, 10000]
    assert len({name for _, name in side_by_side}) == 3  # one thread per count
    assert {name for _, name in sequential} == {threading.current_thread().name}
    assert findings["C1"].verdict == again["C1"].verdict == "confirmed"  # the run at cfg.trials
    assert data == data_again
    assert data is not None and data["trial_counts"] == [100, 1000, 10000]


def test_without_counts_only_the_report_trial_count_is_measured() -> None:
    calls: list[tuple[int, str]] = []
    findings, data = claims_and_stability(AuditConfig(trials=20), (), _claims_at(calls), concurrent=True)
    assert data is None and [n for n, _ in calls] == [20] and list(findings) == ["C1"]


@pytest.mark.parametrize(
    ("text", "match"),
    [("100,x", "comma-separated trial counts"), (",", "at least one"), ("100,1", ">= 2")],
)
def test_bad_trial_counts_raise_value_error(text: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        trial_counts_from_text(text)


def test_counts_are_sorted_and_distinct() -> None:
    assert trial_counts_from_text("1000, 100,1000") == (100, 1000)


def test_bad_stability_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["audit", "--quick", "--quiet", "--out", str(tmp_path), "--stability", "1"]
    assert main(argv) == 2
    assert "--stability: expected trial counts >= 2" in capsys.readouterr().err


def test_the_default_study_runs_where_claims_are_judged() -> None:
    assert study_trial_counts(None, quick=False, claims=True) == DEFAULT_TRIAL_COUNTS == (100, 1000, 10000)
    assert study_trial_counts(None, quick=True, claims=True) == ()  # a smoke test
    assert study_trial_counts(None, quick=False, claims=False) == ()  # --only B1: no claim
    assert study_trial_counts("none", quick=False, claims=True) == ()
    assert study_trial_counts("20,10", quick=True, claims=True) == (10, 20)


def test_a_run_without_a_study_leaves_no_earlier_study(tmp_path: Path) -> None:
    argv = ["audit", "--quick", "--quiet", "--workers", "1", "--only", "C12,C13", "--out", str(tmp_path)]
    assert main([*argv, "--stability", "10,20"]) == 0
    assert (tmp_path / "stability.json").is_file() and (tmp_path / "stability.md").is_file()
    assert main(argv) == 0  # --quick: no study
    assert not (tmp_path / "stability.json").exists() and not (tmp_path / "stability.md").exists()
    assert "stability.md" not in (tmp_path / "README.md").read_text(encoding="utf-8")


def _bullets(readme: str) -> dict[str, tuple[str, str]]:
    """claim id -> (verdict, note) of the bottom line's bullets."""
    out = {}
    for m in re.finditer(r"^- \*\*\[(C\d+)\]\(#c\d+\)\*\* ([a-z-]+) \(([^)]*)\): ", readme, re.M):
        out[m[1]] = (m[2], m[3])
    return out


def test_the_headline_gives_the_verdict_at_the_largest_trial_count(report: Path) -> None:
    """The bottom line and the summary give every claim's verdict at the largest count the
    audit ran, the reference verdict beside it where the two differ (checked against
    stability.json, as a reader would)."""
    data = json.loads((report / "stability.json").read_text(encoding="utf-8"))
    readme = (report / "README.md").read_text(encoding="utf-8")
    bullets = _bullets(readme)
    assert list(bullets) == list(CLAIM_IDS)
    top, reference = max(data["trial_counts"]), min(data["trial_counts"])  # no 100-trial run here
    for claim in data["claims"]:
        rows = {r["trials"]: r for r in claim["rows"]}
        verdict, note = bullets[claim["id"]]
        assert verdict == rows[top]["verdict"], claim["id"]
        differs = rows[reference]["verdict"] != rows[top]["verdict"]
        assert note == f"{top} trials" + (f"; {rows[reference]['verdict']} at {reference}" if differs else "")
        assert f"| **{verdict}** ({note}) |" in readme.split("## Summary")[1].split("\n## ")[0]
        assert rows[top]["deciding"].rstrip(".") in readme
    assert "the largest count the audit ran" in readme


def _findings(verdicts: dict[str, str], trials: int) -> dict[str, Finding]:
    return {cid: _finding(cid, v, trials) for cid, v in verdicts.items()}


def _study(counts: list[int], verdicts: dict[int, dict[str, str]]) -> dict:
    runs = [(n, _findings(verdicts[n], n)) for n in counts]
    return stability_data(1, runs)


def test_the_headline_reads_whatever_counts_the_audit_ran() -> None:
    verdicts = {
        100: {"C5": "inconclusive", "C6": "confirmed"},
        1000: {"C5": "conditional", "C6": "confirmed"},
        10000: {"C5": "conditional", "C6": "confirmed"},
    }
    study = _study([100, 1000, 10000], verdicts)
    head = headline_verdicts(_findings(verdicts[100], 100), 100, study)
    assert head["C5"] == {
        "trials": 10000, "verdict": "conditional", "deciding": "10000 of the trials",
        "reference_trials": PAPER_TRIALS, "reference_verdict": "inconclusive", "differs": True,
    }
    assert head["C6"]["differs"] is False and head["C6"]["trials"] == 10000
    # other counts: the largest is the headline, the paper's 100 the reference when it ran ...
    odd = {30: {"C5": "refuted"}, 100: {"C5": "inconclusive"}, 7000: {"C5": "confirmed"}}
    head = headline_verdicts(_findings(odd[30], 30), 30, _study([30, 100, 7000], odd))
    assert (head["C5"]["trials"], head["C5"]["reference_trials"]) == (7000, 100)
    assert head["C5"]["reference_verdict"] == "inconclusive"
    # ... else the smallest count
    head = headline_verdicts(_findings(odd[30], 30), 30, _study([30, 7000], odd))
    assert (head["C5"]["reference_trials"], head["C5"]["reference_verdict"]) == (30, "refuted")
    # the report's own run counts even if the study stops below it (a raised default)
    big = {100: {"C5": "inconclusive"}, 20000: {"C5": "conditional"}}
    head = headline_verdicts(_findings(big[20000], 20000), 20000, _study([100], big))
    assert (head["C5"]["trials"], head["C5"]["verdict"]) == (20000, "conditional")
    assert head["C5"]["reference_trials"] == 100 and head["C5"]["differs"]
    # without a study the headline is the report's own run
    head = headline_verdicts(_findings(verdicts[100], 100), 100, None)
    assert head["C5"]["trials"] == 100 and not head["C5"]["differs"]


def test_the_bottom_line_prints_the_headline_verdict_and_the_reference_beside_it() -> None:
    from selfcal.audit._bottom_line import bottom_line_markdown

    verdicts = {100: {"C5": "inconclusive", "C14": "conditional"},
                10000: {"C5": "conditional", "C14": "ill-posed"}}
    findings = _findings(verdicts[100], 100)
    head = headline_verdicts(findings, 100, _study([100, 10000], verdicts))
    text = bottom_line_markdown([f.to_json() for f in findings.values()], head)
    assert "- **[C5](#c5)** conditional (10000 trials; inconclusive at 100): 10000 of the trials." in text
    assert "Not as the paper asks it" in text  # the answer follows C14 at 10000 trials
    assert "([C14](#c14), at 10000 trials per setting; conditional at 100)" in text
    # control: without the study the 100-trial verdicts stand
    plain = bottom_line_markdown([f.to_json() for f in findings.values()])
    assert "- **[C5](#c5)** inconclusive: 100 of the trials." in plain
    assert "Only under choices the paper leaves open" in plain
