"""The audit on several local processes gives the same report, byte for byte, as on one."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

from selfcal import monte_carlo
from selfcal._cli import main
from selfcal._io import dumps_json
from selfcal.audit import _precision as precision
from selfcal.audit._concurrent import PoolConfirmation
from selfcal.audit._finding import Finding
from tests.conftest import QUICK_REPORT_ARGS

#: The findings the default run recomputes on one process: one claim with its certified
#: recomputation and figures, and one finding of every stage the pool runs (the study beyond
#: the paper, the critical motions, B7's parts, the real captures). The thorough run compares
#: the whole report.
ONE_OF_EACH_STAGE = "C1,B2,B6,B7,R1"


def _files(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


@pytest.fixture(scope="module")
def one_of_each(tmp_path_factory: pytest.TempPathFactory, quick_report: Path) -> dict[int, Path]:
    """The quick report on two processes (tests/conftest.py) and :data:`ONE_OF_EACH_STAGE` of
    the same run on one."""
    folder = tmp_path_factory.mktemp("workers1")
    argv = [*QUICK_REPORT_ARGS, "--workers", "1", "--only", ONE_OF_EACH_STAGE, "--out", str(folder)]
    assert main(argv) == 0
    return {1: folder, 2: quick_report}


def test_one_worker_writes_the_files_and_findings_of_two(one_of_each: dict[int, Path]) -> None:
    one, two = _files(one_of_each[1]), _files(one_of_each[2])
    written = sorted(set(one) - {"README.md", "claims.json"})
    # every stage wrote its files: data, figures and the stages' folders
    assert {name.split("/")[0] for name in written} >= {"beyond", "critical", "data", "figures", "real"}
    assert [name for name in written if one.get(name) != two.get(name)] == []
    fresh = json.loads(one["claims.json"])["claims"]
    committed = {c["id"]: c for c in json.loads(two["claims.json"])["claims"]}
    assert [c["id"] for c in fresh] == ONE_OF_EACH_STAGE.split(",")
    assert [c["id"] for c in fresh if dumps_json(c) != dumps_json(committed[c["id"]])] == []


@pytest.fixture(scope="module")
def reports(tmp_path_factory: pytest.TempPathFactory, quick_report: Path) -> dict[int, Path]:
    """The quick report on two processes (tests/conftest.py) and the same run on one."""
    folder = tmp_path_factory.mktemp("workers1-all")
    assert main([*QUICK_REPORT_ARGS, "--workers", "1", "--out", str(folder)]) == 0
    return {1: folder, 2: quick_report}


@pytest.mark.thorough
def test_two_workers_write_the_report_of_one(reports: dict[int, Path]) -> None:
    one, two = _files(reports[1]), _files(reports[2])
    assert "claims.json" in one and any(name.startswith("data/") for name in one)
    assert sorted(one) == sorted(two)
    differing = [name for name in one if one[name] != two[name]]
    assert differing == []


def test_no_scratch_folder_is_left_behind(one_of_each: dict[int, Path]) -> None:
    for folder in one_of_each.values():
        assert [p.name for p in folder.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize("value", ["0", "-3"])
def test_workers_below_one_exit_2(value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["audit", "--quick", "--quiet", "--out", str(tmp_path), "--workers", value]) == 2
    err = capsys.readouterr().err
    assert err.strip().count("\n") == 0 and "--workers: expected an integer >= 1" in err


def _c1(trials: int) -> Finding:
    run = monte_carlo(3, trials, 3, experiment="C1", kinds=("plain", "effective", "dehomogenised"))
    return Finding("C1", "t", "", "shown", "s", {}, confirm_runs={"3 images": [run]})


def test_runs_sharing_a_pool_confirmation_fold_in_their_own(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    original = precision._confirmation

    def counted(runs: list[dict[str, Any]]) -> dict[str, Any]:
        calls.append(len(runs))
        return original(runs)

    monkeypatch.setattr(precision, "_confirmation", counted)
    with ThreadPoolExecutor(2) as pool:
        shared = PoolConfirmation(pool)
        first, second, other = _c1(4), _c1(4), _c1(7)  # the first two: one recomputation
        for finding in (first, second, other):  # submitted interleaved, as runs side by side do
            shared.submit("C1", finding)
        shared({"C1": second})
        assert "high_precision" in second.evidence
        assert "high_precision" not in first.evidence and "high_precision" not in other.evidence
        shared({"C1": other})
        shared({"C1": first})
    assert len(calls) == 2  # one recomputation per key
    assert first.evidence["high_precision"] == second.evidence["high_precision"]
    assert first.evidence["high_precision"] != other.evidence["high_precision"]
