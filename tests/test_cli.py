"""The command line entry points exist and start (selfcal._cli; basic checks only)."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

import selfcal._cli


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=120)


def test_python_dash_m_selfcal_help_works_from_any_directory(tmp_path):
    result = _run([sys.executable, "-m", "selfcal", "--help"], tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("usage: selfcal")
    assert "audit" in result.stdout


def test_the_installed_package_is_the_real_one_from_any_directory(tmp_path):
    """The package imports as a regular package (not a namespace) outside the checkout."""
    result = _run(
        [
            sys.executable,
            "-c",
            "import selfcal; print(selfcal.__file__, selfcal.simulate.__name__)",
        ],
        tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == [
        str(Path(selfcal._cli.__file__).with_name("__init__.py")),
        "simulate",
    ]


def test_console_script_selfcal_is_installed():
    (script,) = entry_points(group="console_scripts", name="selfcal")
    assert script.value == "selfcal._cli:main"
    assert script.load() is selfcal._cli.main
    executable = Path(sys.executable).with_name("selfcal")
    assert executable.exists()
    result = _run([str(executable), "--help"], Path.cwd())
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("usage: selfcal")


def test_unknown_command_is_a_one_line_error(tmp_path):
    result = _run([sys.executable, "-m", "selfcal", "no-such-command"], tmp_path)
    assert result.returncode == 2
    assert result.stderr.startswith("selfcal: error:") and "Traceback" not in result.stderr
