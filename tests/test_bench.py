"""bench/run.py: ``make bench`` keeps running and prints every figure (no timing is
asserted: the machine is shared; the benchmark compares ratios within one run)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH_FOLDER = Path(__file__).resolve().parent.parent / "bench"
BENCH = BENCH_FOLDER / "run.py"
#: A printed ratio and the quotient of the two printed times differ by the rounding of scaling
#: both to microseconds and of the two divisions: four roundings of eps / 2 each.
RATIO_TOL = 4 * float(np.finfo(np.float64).eps)


def _quick_report(script: Path) -> dict:
    """Run a benchmark with ``--quick``: it prints exactly one JSON line, returned parsed."""
    done = subprocess.run(
        [sys.executable, str(script), "--quick"], capture_output=True, text=True, check=True
    )
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def _needs_c(reason: str) -> None:
    """Skip unless the C kernels can be built and loaded here."""
    if shutil.which("cc") is None:
        pytest.skip("no system C compiler `cc` on PATH")
    pytest.importorskip("cffi", reason=reason)


def test_quick_bench_prints_one_json_line_with_every_figure() -> None:
    report = _quick_report(BENCH)
    assert report["quick"] is True and isinstance(report["seed"], int)
    for n in ("3", "6"):
        figures = report["images"][n]
        for method in ("kruppa", "quadric", "both"):
            row = figures[method]
            for key in ("a_us", "a1_us", "b_us", "c_us", "c_threads_us"):
                assert row[key] > 0, (n, method, key)
            ratio = pytest.approx(row["b_us"] / row["a_us"], rel=RATIO_TOL)
            assert row["speedup_b_over_a"] == ratio
            assert row["a_over_c"] == pytest.approx(row["a_us"] / row["c_us"], rel=RATIO_TOL)
        assert figures["stages_us"]["svd"] > 0
    # the loop (b) and selfcal (a) did the same work: the one assertion on numbers, not time
    assert report["met"]["same_work"] is True
    big = report["million_3_images"]
    assert big["effective_all_finite"] is True
    assert big["seconds"] > 0 and big["peak_rss_mib"] > 0
    assert set(report["met"]) == {
        "speedup_b_over_a",
        "a_over_c",
        "million_seconds",
        "million_peak_rss",
        "same_work",
    }


KERNEL_BENCH = BENCH_FOLDER / "kernels.py"


def test_quick_kernel_bench_prints_every_ratio_and_the_c_kernels_do_numpys_work() -> None:
    _needs_c("cffi (test extra) loads the C kernels")
    report = _quick_report(KERNEL_BENCH)
    assert report["quick"] is True and report["blocks"] > 0
    for name in ("kruppa_block", "quadric_block"):
        row = report[name]
        for key in ("c_ms", "numpy_ms", "array_api_ms"):
            assert row[key] > 0, (name, key)
        assert row["numpy_over_c"] == pytest.approx(row["numpy_ms"] / row["c_ms"], rel=RATIO_TOL)
        # the one assertion on numbers, not time: the C blocks are the NumPy blocks, bitwise
        assert row["same_values"] is True


BUNDLE_BENCH = BENCH_FOLDER / "bundle.py"


def test_quick_bundle_bench_prints_every_figure_and_the_routes_reach_the_same_minima() -> None:
    report = _quick_report(BUNDLE_BENCH)
    assert report["blas_threads"] == 1
    for rig in ("paper", "other"):
        row = report["draws"][rig]
        for key in ("batch_us_per_draw", "single_us_per_draw", "dense_us_per_draw"):
            assert row[key] > 0, (rig, key)
        # the one assertion on numbers, not time: the three routes end at the same minima
        assert row["same_minima"] is True and row["valid"] == row["draws"]
    for row in report["points"]:
        assert row["schur_s"] > 0 and row["dense_s"] > 0 and row["same_minimum"] is True
        assert row["schur_peak_mib"] > 0 and row["dense_peak_mib"] > 0
    capture = report["capture"]
    assert capture["valid"] is True and capture["adjust_s"] > 0 and capture["adjust_peak_mib"] > 0


CHAIN_BENCH = BENCH_FOLDER / "chain.py"


def test_quick_chain_bench_prints_every_ratio_and_the_chain_does_the_svds_work() -> None:
    _needs_c("cffi loads the fused chain")
    report = _quick_report(CHAIN_BENCH)
    assert report["quick"] is True and report["trials"] > 0 and report["lanes"] > 0
    for key in ("chain_s", "svd_s", "chain_1_s", "svd_1_s", "monte_carlo_c_s", "monte_carlo_numpy_s"):
        assert report[key] > 0, key
    assert report["chain_over_svd"] == pytest.approx(
        report["chain_s"] / report["svd_s"], rel=RATIO_TOL
    )
    assert set(report["met"]) == {"chain_s", "chain_s_slowest_machine", "chain_over_svd", "agree"}
    # the one assertion on numbers, not time: the chain's condition numbers are LAPACK's to
    # their conditioning
    assert report["met"]["agree"] is True


RESAMPLING_BENCH = BENCH_FOLDER / "resampling.py"


def test_quick_resampling_bench_prints_every_ratio_and_the_counts_agree_with_gathering() -> None:
    report = _quick_report(RESAMPLING_BENCH)
    assert report["quick"] is True
    cells = [v for k, v in report.items() if k.startswith("trials_")]
    assert cells
    for cell in cells:
        for key in ("means_spreads", "medians"):
            counts, gathered = cell[f"{key}_counts_s"], cell[f"{key}_gathered_s"]
            assert counts > 0 and gathered > 0, key
            assert cell[f"{key}_ratio"] == pytest.approx(gathered / counts, rel=RATIO_TOL)
        assert cell["medians_identical"] is True
    # the one assertion on numbers, not time: the statistics are the gathered ones
    assert report["agree"] is True


CERTIFIED_BENCH = BENCH_FOLDER / "certified.py"


def test_quick_certified_bench_prints_every_ratio_and_the_screen_gives_arbs_counts() -> None:
    report = _quick_report(CERTIFIED_BENCH)
    assert report["quick"] is True and report["trials"] > 0
    for name in ("fig1", "fig2"):
        row = report[name]
        assert row["screened_s"] > 0 and row["arb_s"] > 0
        assert row["arb_over_screened"] == pytest.approx(row["arb_s"] / row["screened_s"], rel=RATIO_TOL)
        assert 0 <= row["sent_to_arb"] <= row["trials"] == row["runs"] * report["trials"]
        # the one assertion on numbers, not time: the screen gives arb's counts
        assert row["same_counts"] is True
    assert report["agree"] is True


SVD_BENCH = BENCH_FOLDER / "svd.py"


def test_quick_svd_bench_prints_every_ratio_and_the_chain_factorises_within_its_bound() -> None:
    _needs_c("cffi loads the fused chain")
    report = _quick_report(SVD_BENCH)
    assert report["quick"] is True and report["matrices"] > 0
    for name in ("triangulation", "resection", "eight_point", "levenberg_marquardt_24x9",
                 "levenberg_marquardt_60x5"):
        row = report[name]
        assert row["chain_us"] > 0 and row["lapack_us"] > 0, name
        # the times are printed to 3 decimals, the ratio to 2: half a unit of each, relative
        printed = 5e-4 / row["chain_us"] + 5e-4 / row["lapack_us"] + 5e-3 / row["lapack_over_chain"]
        assert row["lapack_over_chain"] == pytest.approx(
            row["lapack_us"] / row["chain_us"], rel=printed
        ), name
        # the one assertion on numbers, not time: tests/test_svd.py's backward-error bound
        assert 0 <= row["backward_error"] <= 4.0, name
    scale_free = report["scale_free_residuals"]
    assert scale_free["chain_us"] > 0 and scale_free["numpy_us"] > 0
    cell = report["validation_cell"]
    assert cell["c_s"] > 0 and cell["numpy_s"] > 0
    assert cell["same_fx"] + cell["different_fx"] + cell["k_from_one_backend_only"] <= cell["draws"]
