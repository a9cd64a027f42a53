"""The audit runner and its command line: outputs, determinism, atomicity, bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from selfcal._cli import DEFAULT_SEED, main
from selfcal._io import dumps_json
from selfcal.audit import _render as render_module
from selfcal.audit import config_from_args, run_claims
from selfcal.audit._agreement import disagreements
from selfcal.audit._config import BEYOND_IDS, CLAIM_IDS, COVARIANCE_IDS, CRITICAL_IDS, REAL_IDS

VERDICTS = {"confirmed", "refuted", "conditional", "ill-posed", "inconclusive"}
REPO = Path(__file__).resolve().parent.parent

#: The finding whose data is most of the default audit's time (B7: the image routes'
#: calibrations and covariances at every draw of its cells, 144 of 261 CPU seconds measured on
#: two cores): the default run checks the committed report without it, the thorough run whole.
COSTLIEST_FINDINGS = frozenset(COVARIANCE_IDS)


def _cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "selfcal", *args],
        capture_output=True,
        text=True,
        check=False,
        env={**os.environ, **(env or {})},
    )


def test_quick_audit_writes_every_claim(quick_report: Path) -> None:
    data = json.loads((quick_report / "claims.json").read_text())
    assert data["seed"] == 7
    ids = [c["id"] for c in data["claims"] if c["id"].startswith("C")]
    assert ids == list(CLAIM_IDS)
    for claim in data["claims"]:
        assert claim["verdict"] in VERDICTS, claim["id"]
        assert claim["summary"]
        for fig in claim["figures"]:
            assert (quick_report / fig).is_file(), fig
    readme = (quick_report / "README.md").read_text()
    for cid in CLAIM_IDS:
        assert f"### {cid}:" in readme
    for section in (
        "## The printed formulas", "## Conformance", "## Precision ladder", "Beyond the paper",
        "## Real captures",
    ):
        assert section in readme
    # the report opens with its bottom line: a sentence per claim and finding, then the answer
    assert readme.startswith("# selfcal audit report\n\n## Bottom line\n")
    bottom = readme.split("## Bottom line")[1].split("\n## ")[0]
    for claim in data["claims"]:
        assert f"- **[{claim['id']}](#{claim['id'].lower()})** {claim['verdict']}: " in bottom
        assert f'<a id="{claim["id"].lower()}"></a>' in readme  # the link has its target
    assert "**Is Kruppa more robust" in bottom
    # the section "Intervals and corrections" prints the one decision table and every rule
    from selfcal.audit._decisions import CELL_TESTS, RULES, VERDICT_TABLE

    intervals = readme.split("## Intervals and corrections")[1].split("\n## ")[0]
    for condition, verdict in VERDICT_TABLE:
        assert f"| {condition} | `{verdict}` |" in intervals
    for test, *_ in CELL_TESTS:
        assert f"| {test} |" in intervals
    for cid in RULES:
        assert f"| {cid} | " in intervals


def test_double_comparisons_are_recomputed_with_certified_numbers(quick_report: Path) -> None:
    data = json.loads((quick_report / "claims.json").read_text())
    claims = {c["id"]: c for c in data["claims"]}
    for cid in ("C1", "C2", "C3", "C4"):
        totals = claims[cid]["evidence"]["high_precision"]["totals"]
        for kind, t in totals.items():
            assert t["compared"] > 0, (cid, kind)
            assert t["confirmed"] + t["flipped"] + t["undecided"] == t["compared"]
    # the plain kind at exact scales has exact value +inf for both methods: never decided
    assert claims["C1"]["evidence"]["high_precision"]["totals"]["plain"]["undecided"] > 0
    ladder = data["precision"]["ladder"]
    assert ladder["seed"] == data["seed"]
    plain = [r["log10_median"] for r in ladder["summary"]["kruppa_plain"]]
    assert plain == sorted(plain)  # grows with the working precision: rounding noise


def test_report_numbers_come_from_the_data(quick_report: Path) -> None:
    """The summary table's evidence is the JSON summary, verbatim: nothing typed by hand."""
    data = json.loads((quick_report / "claims.json").read_text())
    readme = (quick_report / "README.md").read_text()
    for claim in data["claims"]:
        assert claim["summary"] in readme


def test_raw_data_for_every_figure(quick_report: Path) -> None:
    figures = list((quick_report / "figures").glob("*.png"))
    data = list((quick_report / "data").glob("*.csv"))
    assert figures and data
    assert len(data) >= len({f.name.split("_")[0] for f in figures})


def _claims_json(seed: int) -> str:
    args = type(
        "Args", (), {"seed": seed, "trials": None, "quick": True, "images": 3, "noise": ""}
    )()
    return dumps_json([f.to_json() for f in run_claims(config_from_args(args)).values()])


@pytest.fixture(scope="module")
def claims_json_seed_7() -> str:
    return _claims_json(7)


def test_same_seed_gives_byte_identical_json(claims_json_seed_7: str) -> None:
    assert _claims_json(7) == claims_json_seed_7


def test_other_seed_gives_other_numbers(claims_json_seed_7: str) -> None:
    assert _claims_json(8) != claims_json_seed_7


def test_interrupted_run_leaves_previous_report_whole(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    only = ["--only", "C6,C12"]
    assert main(["audit", "--quick", "--quiet", *only, "--out", str(tmp_path), "--seed", "7"]) == 0
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    calls = {"n": 0}
    original = render_module.plot_finding

    def interrupting(*args: object, **kwargs: object) -> list[str]:
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(*args, **kwargs)  # type: ignore[arg-type]

    # one worker: the figures are drawn in this process, where the patch is
    monkeypatch.setattr("selfcal.audit._stages.plot_finding", interrupting)
    argv = ["audit", "--quick", "--quiet", "--workers", "1", *only, "--out", str(tmp_path)]
    assert main([*argv, "--seed", "8"]) == 130
    after = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert calls["n"] == 2  # control: the interruption really happened mid-report
    assert after == before


def test_only_runs_the_named_claims(tmp_path: Path) -> None:
    assert main(["audit", "--quick", "--quiet", "--only", "c6,C12", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "claims.json").read_text())
    assert [c["id"] for c in data["claims"]] == ["C6", "C12"]


def test_only_selects_findings_beyond_the_paper(tmp_path: Path) -> None:
    assert main(["audit", "--quick", "--quiet", "--only", "C12,b2", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "claims.json").read_text())
    assert [c["id"] for c in data["claims"]] == ["C12", "B2"]
    readme = (tmp_path / "README.md").read_text()
    assert "## Beyond the paper" in readme and "### C12:" in readme
    assert "### C1:" not in readme  # control: an unselected claim is not run


def test_only_beyond_ids_run_no_claim_of_the_paper() -> None:
    args = type("Args", (), {"seed": 7, "trials": None, "quick": True, "images": 3, "noise": ""})()
    assert run_claims(config_from_args(args, ("B1", "B5"))) == {}
    assert list(run_claims(config_from_args(args, ("B1", "C12")))) == ["C12"]


def test_progress_on_stderr_and_quiet(tmp_path: Path) -> None:
    loud = _cli("audit", "--quick", "--only", "C12", "--out", str(tmp_path))
    quiet = _cli("audit", "--quick", "--only", "C12", "--quiet", "--out", str(tmp_path))
    assert loud.returncode == 0 and quiet.returncode == 0
    assert "C12" in loud.stderr
    assert quiet.stderr == ""


def test_experiment_prints_one_finding() -> None:
    result = _cli("experiment", "C12", "--quick", "--quiet")
    assert result.returncode == 0, result.stderr
    finding = json.loads(result.stdout)
    assert finding["id"] == "C12" and finding["seed"] == DEFAULT_SEED
    assert finding["verdict"] in VERDICTS


def test_help_is_useful() -> None:
    result = _cli("audit", "--help")
    assert result.returncode == 0
    for option in ("--out", "--seed", "--trials", "--quick", "--only", "--quiet"):
        assert option in result.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["audit", "--trials", "0"], "--trials: expected an integer >= 1 but got 0"),
        (["audit", "--images", "2"], "--images: expected at least 3 images"),
        (
            ["audit", "--noise", "0.1,-0.5"],
            "--noise: expected non-negative noise levels but got -0.5",
        ),
        (["audit", "--only", "C1,C99"], "--only: unknown id(s) C99; expected ids among C1, C2"),
        (
            ["audit", "--only", "B8"],
            "expected ids among C1, C2, C3, C4, C5, C6, C7, C8, C9, C10, C11, C12, C13, C14,"
            " B1, B2, B3, B4, B5, B6, B7",
        ),
        (["experiment", "C15"], "expected a claim id among C1..C14 but got 'C15'"),
        (["audit", "--seed", "-1"], "--seed: expected a non-negative integer"),
        (["audit", "--trials", "many"], "invalid int value"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """In this process (an exception would fail the test with its traceback); the command
    line's own process is checked below on one of these inputs."""
    extra = ["--out", str(tmp_path)] if args[0] == "audit" else []
    capsys.readouterr()
    try:
        code = main([*args, "--quick", "--quiet", *extra])
    except SystemExit as stop:  # argparse's own errors exit
        code = stop.code
    stderr = capsys.readouterr().err
    assert code == 2
    assert len(stderr.strip().splitlines()) == 1, stderr
    assert message in stderr
    assert not any(tmp_path.iterdir())  # nothing was written


def test_bad_input_exits_2_with_one_line_from_the_command_line(tmp_path: Path) -> None:
    for args, message in (
        (["audit", "--trials", "0"], "--trials: expected an integer >= 1 but got 0"),
        (["audit", "--trials", "many"], "invalid int value"),
    ):
        result = _cli(*args, "--quick", "--quiet", "--out", str(tmp_path))
        assert result.returncode == 2
        assert "Traceback" not in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr
        assert message in result.stderr


def test_unwritable_folder_exits_2(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    result = _cli("audit", "--quick", "--out", str(blocker / "report"))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert "--out: expected a writable folder" in result.stderr


def test_committed_findings_are_current(tmp_path: Path) -> None:
    """Every claim and finding of `audit_reports/claims.json` but the costliest
    (:data:`COSTLIEST_FINDINGS`) is what a fresh audit of them writes at the default seed: each
    entry byte for byte on a machine of the committed fingerprint, elsewhere in every verdict,
    count and number that rounding does not decide (selfcal.audit._agreement). The whole
    report is checked by the thorough run (test_committed_report_is_current)."""
    committed_path = REPO / "audit_reports" / "claims.json"
    assert committed_path.is_file(), "run `make audit` and commit audit_reports/"
    only = [
        i for i in (*CLAIM_IDS, *BEYOND_IDS, *CRITICAL_IDS, *REAL_IDS) if i not in COSTLIEST_FINDINGS
    ]
    # the findings alone: the study at other trial counts is the thorough run's
    result = _cli("audit", "--quiet", "--stability", "none", "--only", ",".join(only), "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    committed = json.loads(committed_path.read_text())
    fresh = json.loads((tmp_path / "claims.json").read_text())
    by_id = {c["id"]: c for c in committed["claims"]}
    assert [c["id"] for c in fresh["claims"]] == only
    for claim in fresh["claims"]:
        if committed.get("machine") == fresh["machine"]:
            assert dumps_json(claim) == dumps_json(by_id[claim["id"]]), (
                f"audit_reports/claims.json is stale in {claim['id']}: run `make audit` and commit"
            )
        else:
            differing = disagreements(by_id[claim["id"]], claim)
            assert not differing, (
                f"audit_reports/claims.json disagrees with this machine's audit in {claim['id']}"
                f" beyond rounding ({len(differing)} places, first {differing[:5]}): run"
                " `make audit` and commit"
            )


@pytest.mark.thorough
def test_committed_report_is_current(tmp_path: Path) -> None:
    """`audit_reports/claims.json` is what `make audit` writes at the default seed (the CLI's
    default run, on every local core: the same bytes as one process, see
    tests/test_audit_concurrent.py): byte for byte on a machine of the committed fingerprint,
    elsewhere in every verdict, count and number that rounding does not decide
    (selfcal.audit._agreement)."""
    committed_path = REPO / "audit_reports" / "claims.json"
    assert committed_path.is_file(), "run `make audit` and commit audit_reports/"
    result = _cli("audit", "--quiet", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    fresh_text = (tmp_path / "claims.json").read_text()
    committed_text = committed_path.read_text()
    committed, fresh = json.loads(committed_text), json.loads(fresh_text)
    if committed.get("machine") == fresh["machine"]:
        assert fresh_text == committed_text, (
            "audit_reports/claims.json is stale: run `make audit` and commit"
        )
    else:
        differing = disagreements(committed, fresh)
        assert not differing, (
            "audit_reports/claims.json disagrees with this machine's audit beyond rounding"
            f" ({len(differing)} places, first {differing[:5]}): run `make audit` and commit"
        )


def test_timings_print_every_stage_with_its_seconds(tmp_path: Path) -> None:
    args = ("audit", "--quick", "--quiet", "--workers", "1", "--only", "C12,C13", "--out")
    timed = _cli(*args, str(tmp_path / "timed"), "--timings")
    plain = _cli(*args, str(tmp_path / "plain"))
    assert timed.returncode == 0 and plain.returncode == 0, timed.stderr
    rows = [line.split("|")[1:-1] for line in timed.stdout.splitlines()[2:]]
    stages = {name.strip(): (float(wall), float(cpu)) for name, wall, cpu in rows}
    assert {"claim C12 (20 trials)", "claim C13 (20 trials)"} <= set(stages)
    wall, cpu = stages["the audit (its processes)"]
    assert wall > 0 and cpu > 0
    assert all(w >= 0 and c >= 0 for w, c in stages.values())
    assert plain.stdout == ""  # control: no table without --timings
    same = (tmp_path / "timed" / "claims.json").read_text()
    assert same == (tmp_path / "plain" / "claims.json").read_text()
