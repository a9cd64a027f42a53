"""The certified recomputation's bookkeeping (selfcal/audit/_precision.py): which trials it
certifies, and that a recomputation shared by the runs of several trial counts is done once."""

from __future__ import annotations

from typing import Any

import pytest

from selfcal import monte_carlo
from selfcal.audit import _precision as precision
from selfcal.audit._finding import Finding
from selfcal.audit._precision import (
    CERTIFIED_TRIALS,
    LocalConfirmation,
    certified_subsample,
    confirmation_key,
)

KINDS = ("plain", "effective", "dehomogenised")


def _run(trials: int, seed: int = 3, experiment: str = "C1") -> dict[str, Any]:
    return monte_carlo(3, trials, seed, experiment=experiment, kinds=KINDS)


def test_a_longer_run_certifies_the_paper_size_runs_own_trials() -> None:
    """Trials 0-99 of a 1,000-trial run are the 100-trial run's, bit for bit: one key."""
    paper = certified_subsample([_run(CERTIFIED_TRIALS)])
    longer = certified_subsample([_run(10 * CERTIFIED_TRIALS)])
    assert confirmation_key(longer) == confirmation_key(paper)
    # control: another seed or another experiment is another recomputation
    assert confirmation_key(certified_subsample([_run(CERTIFIED_TRIALS, seed=4)])) != confirmation_key(paper)
    assert confirmation_key(certified_subsample([_run(CERTIFIED_TRIALS, experiment="C3")])) != confirmation_key(paper)


def test_one_key_is_recomputed_once_for_every_run_of_the_claims(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    original = precision._confirmation

    def counted(runs: list[dict[str, Any]]) -> dict[str, Any]:
        calls.append(len(runs))
        return original(runs)

    monkeypatch.setattr(precision, "_confirmation", counted)
    local = LocalConfirmation(1)
    evidence: list[dict[str, Any]] = []
    for trials in (4, 4, 7):  # the third is another recomputation: 7 trials certified
        finding = Finding("C1", "t", "", "shown", "s", {}, confirm_runs={"3 images": [_run(trials)]})
        local({"C1": finding})
        evidence.append(finding.evidence["high_precision"])
    assert len(calls) == 2
    assert evidence[0] == evidence[1]
    assert evidence[0]["runs"] is not evidence[1]["runs"]  # each finding has its own copy
    assert evidence[2]["screening"]["trials"] > evidence[0]["screening"]["trials"]
