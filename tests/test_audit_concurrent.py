"""The audit on several local processes gives the same report, byte for byte, as on one."""

from __future__ import annotations

from pathlib import Path

import pytest

from selfcal._cli import main
from tests.conftest import QUICK_REPORT_ARGS


def _files(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


@pytest.fixture(scope="module")
def reports(tmp_path_factory: pytest.TempPathFactory, quick_report: Path) -> dict[int, Path]:
    """The quick report on two processes (tests/conftest.py) and the same run on one."""
    folder = tmp_path_factory.mktemp("workers1")
    assert main([*QUICK_REPORT_ARGS, "--workers", "1", "--out", str(folder)]) == 0
    return {1: folder, 2: quick_report}


def test_two_workers_write_the_report_of_one(reports: dict[int, Path]) -> None:
    one, two = _files(reports[1]), _files(reports[2])
    assert "claims.json" in one and any(name.startswith("data/") for name in one)
    assert sorted(one) == sorted(two)
    differing = [name for name in one if one[name] != two[name]]
    assert differing == []


def test_no_scratch_folder_is_left_behind(reports: dict[int, Path]) -> None:
    for folder in reports.values():
        assert [p.name for p in folder.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize("value", ["0", "-3"])
def test_workers_below_one_exit_2(value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["audit", "--quick", "--quiet", "--out", str(tmp_path), "--workers", value]) == 2
    err = capsys.readouterr().err
    assert err.strip().count("\n") == 0 and "--workers: expected an integer >= 1" in err
