"""Hypothesis profiles: ``dev`` (quick), ``ci`` (derived from Hypothesis' own ci profile, loaded
when CI is set), ``thorough`` (many examples; ``HYPOTHESIS_PROFILE=thorough``); and the quick
audit report that the tests of the report and of the audit on several processes read (written
once per session: it is the costliest fixture)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

#: The quick audit the report's tests read: seed 7, on two processes (the multi-process report
#: that tests/test_audit_concurrent.py compares with one process).
QUICK_REPORT_ARGS = ("audit", "--quick", "--quiet", "--seed", "7")

#: The general-position strategies (selfcal.testing.strategies) reject about half of their draws
#: by design (epipoles off the coordinate axes, rotation axes apart: measured 48 % of 673), so
#: Hypothesis's filtering health check, meant for accidental filters, fails a run by chance.
FILTERING_BY_DESIGN = [HealthCheck.filter_too_much]

settings.register_profile(
    "dev",
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, *FILTERING_BY_DESIGN],
)
settings.register_profile(
    "ci",
    parent=settings.get_profile("ci"),
    max_examples=60,
    deadline=None,
    suppress_health_check=FILTERING_BY_DESIGN,
)
settings.register_profile(
    "thorough",
    max_examples=2000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, *FILTERING_BY_DESIGN],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder of the quick audit (:data:`QUICK_REPORT_ARGS`, ``--workers 2``); read only."""
    from selfcal._cli import main

    out = tmp_path_factory.mktemp("quick")
    assert main([*QUICK_REPORT_ARGS, "--workers", "2", "--out", str(out)]) == 0
    return out


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under pytest-xdist (``make test`` runs ``--dist loadgroup``) the tests of one file run on
    one worker, so that a module's fixtures are computed once, and the tests that read the
    quick report (:func:`quick_report`, directly or through another fixture) share one, so
    that it is written once."""
    for item in items:
        uses_report = "quick_report" in getattr(item, "fixturenames", ())
        item.add_marker(pytest.mark.xdist_group("quick_report" if uses_report else item.path.name))
