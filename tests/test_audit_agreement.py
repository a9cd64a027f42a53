"""What two runs of the audit must share across machines (selfcal/audit/_agreement.py)."""

from __future__ import annotations

import copy
import importlib
import json
import subprocess
import sys

from selfcal.audit._agreement import (
    OWN_BLAS_MODULES,
    REPORT_REL_TOL,
    ROUNDING_CONDITION,
    disagreements,
    machine_fingerprint,
)


def _report() -> dict:
    return {
        "machine": {"numpy": "x"},
        "claims": [
            {
                "id": "C3",
                "verdict": "conditional",
                "evidence": {
                    "deciding": {"count": 49, "trials": 100, "text": "49/100"},
                    "median": {"effective": 123.456, "plain": 9.9e16},
                    "cells": [{"kind": "plain", "count": 3}, {"kind": "effective", "count": 7}],
                    "max_relative_change": 5e-13,
                    "condition": 1e17,
                },
            },
            {"id": "B7", "verdict": "refuted", "evidence": {"valid_draws": 186, "decision": "shown"}},
        ],
    }


def test_a_report_agrees_with_itself_and_its_rounding_noise_is_free() -> None:
    a = _report()
    assert disagreements(a, copy.deepcopy(a)) == []
    b = copy.deepcopy(a)
    b["machine"] = {"numpy": "y"}
    b["claims"][0]["evidence"]["median"]["plain"] = 3.0e19  # the plain kind: rounding
    b["claims"][0]["evidence"]["cells"][0]["count"] = 5  # a record of the plain kind
    b["claims"][0]["evidence"]["max_relative_change"] = 9e-11  # measures rounding
    b["claims"][0]["evidence"]["condition"] = 3e18  # a condition number at rounding level
    b["claims"][0]["evidence"]["median"]["effective"] *= 1 + REPORT_REL_TOL / 2
    b["claims"][0]["evidence"]["deciding"]["text"] = "another text"
    b["claims"][1]["evidence"]["valid_draws"] = 187  # a stopping rule's trial count
    assert disagreements(a, b) == []
    assert ROUNDING_CONDITION > 1e13


def test_a_verdict_a_count_or_a_number_beyond_rounding_is_a_disagreement() -> None:
    """Control: the comparison is not vacuous."""
    a = _report()
    for change in (
        lambda r: r["claims"][0].__setitem__("verdict", "confirmed"),
        lambda r: r["claims"][0]["evidence"]["deciding"].__setitem__("count", 50),
        lambda r: r["claims"][0]["evidence"]["median"].__setitem__("effective", 123.6),
        lambda r: r["claims"][0]["evidence"]["cells"][1].__setitem__("count", 8),
        lambda r: r["claims"][1]["evidence"].__setitem__("decision", "refuted"),
        lambda r: r["claims"][1].__setitem__("verdict", "conditional"),
        lambda r: r["claims"][0]["evidence"].pop("cells"),
    ):
        b = copy.deepcopy(a)
        change(b)
        assert disagreements(a, b), change


def test_the_fingerprint_names_what_decides_the_rounding_and_is_json() -> None:
    fingerprint = machine_fingerprint()
    assert {"python", "numpy", "machine", "cpu_features", "blas"} <= set(fingerprint)
    assert json.loads(json.dumps(fingerprint)) == fingerprint
    assert fingerprint == machine_fingerprint()


def test_the_fingerprint_does_not_depend_on_what_the_process_imported() -> None:
    """A fresh interpreter that has not imported every library with a BLAS of its own names the
    same BLAS libraries as one that has imported them all (as a stage run in the audit's
    process does)."""
    code = (
        "import json, sys\n"
        "from selfcal.audit._agreement import OWN_BLAS_MODULES, machine_fingerprint\n"
        "before = {m for m in OWN_BLAS_MODULES if m in sys.modules}\n"
        "print(json.dumps([sorted(before), machine_fingerprint()]))\n"
    )
    fresh = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    imported_before, fingerprint = json.loads(fresh.stdout)
    # control: the fresh process had not loaded them all (SciPy comes with selfcal itself)
    assert set(imported_before) < set(OWN_BLAS_MODULES)
    for module in OWN_BLAS_MODULES:
        try:
            importlib.import_module(module)
        except ImportError:
            pass
    assert fingerprint == json.loads(json.dumps(machine_fingerprint()))
