"""The API reference (docs/, ``make docs``): Sphinx builds it from the docstrings of the public
namespaces with every warning an error, and each namespace gets its page."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_api_reference_builds_without_warnings(tmp_path: Path) -> None:
    # the dummy builder reads and resolves every page (autodoc, numpydoc) but writes no HTML
    result = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "dummy",
         "-d", str(tmp_path / "doctrees"), str(DOCS), str(tmp_path / "out")],
        capture_output=True, text=True, check=False, timeout=120,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    assert result.stderr == "", result.stderr[-4000:]


def test_every_public_namespace_has_a_page() -> None:
    pages = {p.stem for p in (DOCS / "api").glob("*.rst")}
    expected = {"selfcal", "selfcal.geometry", "selfcal.exact", "selfcal.precise", "selfcal.audit",
                "selfcal.beyond", "selfcal.datasets"}
    assert expected <= pages
    for name in pages:
        assert f".. automodule:: {name}\n" in (DOCS / "api" / f"{name}.rst").read_text(encoding="utf-8")
