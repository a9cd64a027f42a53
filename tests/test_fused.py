"""The fused Monte Carlo chain (selfcal._fused, C printed by symbolic.codegen_chain): its singular
values against LAPACK's and against mpmath's at 60 digits, its relative accuracy on graded
matrices (Demmel and Veselic), its blocks against the NumPy kernels, its checks of degenerate
input, its builds for every SIMD level the CPU has (the same bits), and the backend choice."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import selfcal
from selfcal import _fused
from selfcal import _generated_chain as chain_source
from selfcal._cli import main as _cli_main
from selfcal._fused import (
    BACKEND_ENV,
    CHAIN_FLAGS,
    FusedChainUnavailable,
    available_levels,
    build_chain,
    fused_chain,
    resolve_backend,
)
from selfcal._linalg import FIXED_COLUMN
from selfcal._matrices import PURE_TRANSLATION_TOL
from selfcal._random import generator_for
from selfcal.precise import singular_values_precise
from tests.strategies import EPS, LEDGER, bits, scenes

pytest.importorskip("cffi", reason="cffi loads the fused chain")
CC = shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no system C compiler `cc` on PATH")

#: Working precision of the judge (mpmath); 60 digits resolve singular values down to
#: 1e-40 sigma_1, far below the 1e-22 sigma_1 of the exactly singular coefficient matrices.
JUDGE_DIGITS = 60
#: Normwise accuracy of a singular value of an m x n matrix, in units of sqrt(m n) eps sigma_1:
#: Householder QR, the second QR and the Jacobi rotations are sequences of orthogonal
#: transformations, backward stable with a normwise backward error of O(m n) eps ||A|| in the
#: worst case (Higham, Accuracy and Stability of Numerical Algorithms, 2nd ed., thm. 19.4;
#: Drmac and Veselic 2008, sec. 2) and of about sqrt(m n) eps ||A|| when the roundings add up
#: like a random walk (Higham, sec. 2.8); by Weyl's inequality |delta sigma_i| <= ||delta A||_2.
#: LAPACK's bidiagonal SVD has a backward error of the same order. Measured: at most 3.9
#: eps sigma_1 (Jacobi) and 2.9 (LAPACK) on 12 x 6 to 90 x 6 and 12 x 10 to 30 x 10.
NORMWISE_EPS_PER_SQRT_SIZE = 1.0
#: Relative accuracy on a column-graded A = B D (D diagonal, B with unit columns), in units of
#: eps * cond(B) per column: the composite backward error of the QRs and the rotations is
#: columnwise, O(n) eps relative to each column (Drmac and Veselic 2008, thm. 2.1), and a
#: columnwise relative perturbation eta moves every sigma_i by at most eta * cond(B) relative
#: to itself (Demmel and Veselic 1992, thm. 2.14). Measured: at most 0.7 over 360 matrices
#: with grading from 1e-8 to 1e-30; LAPACK's bidiagonal SVD misses it by up to 1e21.
GRADED_EPS_COND_PER_COLUMN = 1.0
#: The row normalisation of the two chains differs in rounding: an entry x / size / norm with
#: the norm summed over c squares is within (c / 2 + 3) eps of its exact value relative to
#: itself, so a row of norm 1 moves by at most that much in 2-norm and the matrix (whose
#: sigma_1 >= sqrt(rows / c) >= 1 for rows of norm 1) by sqrt(rows) times that in 2-norm,
#: i.e. by sqrt(c) (c / 2 + 3) eps sigma_1.
NORMALISATION_EPS_PER_SQRT_COLUMN = 3.0


def _normwise(shape: tuple[int, ...]) -> float:
    rows, cols = shape[-2:]
    return NORMWISE_EPS_PER_SQRT_SIZE * np.sqrt(rows * cols) * EPS


def _normalisation(cols: int) -> float:
    return np.sqrt(cols) * (cols / 2 + NORMALISATION_EPS_PER_SQRT_COLUMN) * EPS


def _matrices(scene, normalize: bool) -> dict[str, np.ndarray]:
    sim = scene.sim
    A = selfcal.kruppa_matrix(sim.F, sim.e, sim.s)
    B = selfcal.quadric_matrix(sim.P, sim.s_quadric)
    if normalize:
        A, B = selfcal.row_normalize(A), selfcal.row_normalize(B)
    return {"kruppa": A, "quadric": B}


@pytest.fixture(scope="module")
def chain():
    try:
        return fused_chain()
    except FusedChainUnavailable as error:
        pytest.fail(f"cc and cffi are here but the chain does not build: {error}")


# --- accuracy --------------------------------------------------------------------------------


@given(scene=scenes(), normalize=st.booleans(), fixed=st.booleans())
@settings(max_examples=max(10, settings.default.max_examples // 3))
def test_singular_values_agree_with_lapack_and_are_judged_by_mpmath(
    chain, scene, normalize: bool, fixed: bool
) -> None:
    for name, M in _matrices(scene, normalize).items():
        if fixed:
            M = np.delete(M, FIXED_COLUMN, axis=-1)
        jacobi, status, _ = chain.singular_values(M)
        lapack = np.linalg.svd(M, compute_uv=False)
        assert np.all(status == 0)
        assert np.all(np.diff(jacobi, axis=-1) <= 0)  # descending
        scale = EPS * lapack[..., :1]
        LEDGER.record("fused: |jacobi - lapack| / (eps sigma_1)", np.abs(jacobi - lapack), scale)
        assert np.all(np.abs(jacobi - lapack) <= 2 * _normwise(M.shape) * lapack[..., :1]), name
        truth = np.array(singular_values_precise(M, JUDGE_DIGITS), dtype=np.float64)
        for label, values in (("jacobi", jacobi), ("lapack", lapack)):
            error = np.abs(values - truth)
            LEDGER.record(f"fused: |{label} - mpmath| / (eps sigma_1)", error, EPS * truth[..., :1])
            assert np.all(error <= _normwise(M.shape) * truth[..., :1]), (name, label)


def _graded(seed: int, cols: int, span: float, order: str) -> tuple[np.ndarray, float]:
    """A = B D: B (12, cols) with unit columns and cond(B) <= 10, D graded over 10^-span in
    the given order of the columns."""
    g = generator_for(seed, "test_fused", "graded", cols, 0)
    left, _ = np.linalg.qr(g.standard_normal((12, cols)))
    right, _ = np.linalg.qr(g.standard_normal((cols, cols)))
    B = left @ np.diag(np.linspace(1.0, 10.0, cols)) @ right
    B = B / np.linalg.norm(B, axis=0)
    scales = 10.0 ** -np.linspace(0.0, span, cols)
    if order == "increasing":
        scales = scales[::-1]
    elif order == "shuffled":
        scales = g.permutation(scales)
    return B * scales, float(np.linalg.cond(B))


@given(
    seed=st.integers(0, 2**32 - 1),
    cols=st.sampled_from([5, 6, 9, 10]),
    span=st.floats(4.0, 40.0),
    order=st.sampled_from(["decreasing", "increasing", "shuffled"]),
)
@example(seed=0, cols=10, span=30.0, order="increasing")
@settings(max_examples=max(10, settings.default.max_examples // 3))
def test_every_singular_value_of_a_graded_matrix_is_relatively_accurate(
    chain, seed: int, cols: int, span: float, order: str
) -> None:
    A, cond_B = _graded(seed, cols, span, order)
    truth = np.array(singular_values_precise(A, JUDGE_DIGITS), dtype=np.float64)
    jacobi = chain.singular_values(A)[0]
    bound = GRADED_EPS_COND_PER_COLUMN * cols * EPS * cond_B
    relative = np.abs(jacobi - truth) / truth
    LEDGER.record("fused: graded relative error / (eps cond(B))", relative, EPS * cond_B)
    assert np.all(relative <= bound)


def test_lapack_misses_the_graded_bound_that_jacobi_meets(chain) -> None:
    """Control: the relative bound is one a normwise-accurate SVD does not meet (LAPACK's
    bidiagonal SVD on columns graded smallest first), so meeting it is the Jacobi property."""
    A, cond_B = _graded(1, 10, 14.0, "increasing")
    truth = np.array(singular_values_precise(A, JUDGE_DIGITS), dtype=np.float64)
    bound = GRADED_EPS_COND_PER_COLUMN * 10 * EPS * cond_B
    lapack = np.abs(np.linalg.svd(A, compute_uv=False) - truth) / truth
    jacobi = np.abs(chain.singular_values(A)[0] - truth) / truth
    assert np.max(lapack) > 1e3 * bound
    assert np.max(jacobi) <= bound


@given(scene=scenes(), normalize=st.booleans())
@settings(max_examples=max(10, settings.default.max_examples // 3))
def test_the_chain_computes_the_reference_pipelines_matrices(chain, scene, normalize: bool) -> None:
    sim = scene.sim
    sv_a, fixed_a, status_a = chain.kruppa(
        sim.F, sim.e, sim.s, normalize=normalize, full=True, fixed=FIXED_COLUMN,
        pure_translation_tol=PURE_TRANSLATION_TOL,
    )
    sv_b, fixed_b, status_b = chain.quadric(
        sim.P, sim.s_quadric, normalize=normalize, full=True, fixed=FIXED_COLUMN
    )
    assert np.all(status_a == 0) and np.all(status_b == 0)
    references = _matrices(scene, normalize)
    for name, full, dropped in (("kruppa", sv_a, fixed_a), ("quadric", sv_b, fixed_b)):
        M = references[name]
        for got, matrix in ((full, M), (dropped, np.delete(M, FIXED_COLUMN, axis=-1))):
            if not normalize:
                # the blocks are the NumPy kernels' bits: the same matrix, the same values
                np.testing.assert_array_equal(bits(got), bits(chain.singular_values(matrix)[0]))
            cols = matrix.shape[-1]
            lapack = np.linalg.svd(matrix, compute_uv=False)
            tol = 2 * _normwise(matrix.shape) + (_normalisation(cols) if normalize else 0.0)
            assert np.all(np.abs(got - lapack) <= tol * lapack[..., :1]), name


# --- lanes, groups, levels -------------------------------------------------------------------


@given(seed=st.integers(0, 2**32 - 1), count=st.integers(1, 40))
def test_a_matrixs_values_do_not_depend_on_its_neighbours(chain, seed: int, count: int) -> None:
    g = generator_for(seed, "test_fused", "lanes", 0, 0)
    M = g.standard_normal((count, 12, 10)) * 10.0 ** g.uniform(-3, 3, (count, 1, 10))
    together = chain.singular_values(M)[0]
    order = g.permutation(count)
    shuffled = chain.singular_values(M[order])[0]
    np.testing.assert_array_equal(bits(shuffled), bits(together[order]))
    alone = np.stack([chain.singular_values(M[k])[0] for k in range(min(count, 5))])
    np.testing.assert_array_equal(bits(alone), bits(together[: len(alone)]))
    # and the thin SVD: vectors too, its values those of singular_values
    U, sv, Vt, _ = chain.svd(M)
    np.testing.assert_array_equal(bits(sv), bits(together))
    U_s, sv_s, Vt_s, _ = chain.svd(M[order])
    for got, want in ((U_s, U), (sv_s, sv), (Vt_s, Vt)):
        np.testing.assert_array_equal(bits(got), bits(want[order]))


def test_every_level_the_cpu_runs_gives_the_same_bits(tmp_path) -> None:
    levels = available_levels()
    assert levels[-1] == "baseline"
    g = generator_for(3, "test_fused", "levels", 0, 0)
    M = g.standard_normal((37, 18, 10)) * 10.0 ** g.uniform(-8, 0, (37, 1, 10))
    sim = selfcal.simulate(4, 37, 3, pairs="all")
    results = {}
    for level in levels:
        built = build_chain(level, tmp_path)
        assert built.level == level and built.path.parent == tmp_path
        sv_a, _, _ = built.kruppa(
            sim.F, sim.e, sim.s, normalize=True, full=True, fixed=None,
            pure_translation_tol=PURE_TRANSLATION_TOL,
        )
        U, _, Vt, _ = built.svd(M)
        # one equation per matrix: L and R (37, 1, 6, 10) of its rows, v its first row
        r, J = built.scale_free(M[:, 0], M[:, None, :6], M[:, None, 6:12], jacobian=True)
        results[level] = (bits(built.singular_values(M)[0]), bits(sv_a), bits(U), bits(Vt), bits(r),
                          bits(J), built.lanes)
    base = results["baseline"]
    for level, result in results.items():
        for got, want in zip(result[:-1], base[:-1], strict=True):
            np.testing.assert_array_equal(got, want, err_msg=level)
    # the levels are different SIMD widths (trials per group), not one build under two names
    assert len({result[-1] for result in results.values()}) == len(results)
    # the widest level is what the process runs
    assert fused_chain().level == levels[0]


def test_a_second_build_reads_the_cache(tmp_path) -> None:
    first = build_chain("baseline", tmp_path)
    stamp = first.path.stat().st_mtime_ns
    again = build_chain("baseline", tmp_path)
    assert again.path == first.path and again.path.stat().st_mtime_ns == stamp
    assert sorted(p.name for p in tmp_path.iterdir()) == [first.path.name]


def test_the_source_compiles_with_every_warning_an_error(tmp_path) -> None:
    source = Path(chain_source.__file__).with_name(chain_source.SOURCE_NAME)
    done = subprocess.run(
        [CC or "cc", *CHAIN_FLAGS, "-Wall", "-Wextra", "-Werror", "-c", str(source), "-o",
         str(tmp_path / "chain.o")],
        capture_output=True, text=True, check=False,
    )
    assert done.returncode == 0, done.stderr


# --- degenerate input ------------------------------------------------------------------------


def test_degenerate_trials_are_flagged_and_the_others_computed(chain) -> None:
    sim = selfcal.simulate(3, 9, 5)
    F, e, s = sim.F.copy(), sim.e.copy(), sim.s.copy()
    F[2, 1] = 0.0  # a zero fundamental matrix
    t = np.array([3.0, 2.0, 1.0])  # a pure translation: F = [t]_x, e' = t, s = 1
    F[4, 0] = np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])
    e[4, 0], s[4, 0] = t, 1.0
    e[6, 1, 0] = np.nan
    # row 11 of a block is f1^T C f1 - s (([e]_x)_1 C ([e]_x)_1^T): zero for a zero first
    # row f1 of F and e' = (1, 0, 0)
    F[7, 0, 0, :] = 0.0
    e[7, 0] = [1.0, 0.0, 0.0]
    sv, _, status = chain.kruppa(
        F, e, s, normalize=True, full=True, fixed=None, pure_translation_tol=PURE_TRANSLATION_TOL
    )
    expected = np.zeros(len(F), dtype=int)
    expected[[2, 4, 6, 7]] = [
        chain_source.ZERO_F,
        chain_source.PURE_TRANSLATION,
        chain_source.NOT_FINITE,
        chain_source.ZERO_ROW,
    ]
    np.testing.assert_array_equal(status, expected)
    # each is a trial the reference pipeline refuses
    for k, match in ((2, "nonzero fundamental"), (4, "pure translation"), (6, "finite"),
                     (7, "row 1 .* is zero")):
        with pytest.raises(ValueError, match=match):
            selfcal.row_normalize(selfcal.kruppa_matrix(F[k], e[k], s[k]))
    # the zero row is a matter of the normalisation only
    _, _, unnormalised = chain.kruppa(
        F[7:8], e[7:8], s[7:8], normalize=False, full=True, fixed=None,
        pure_translation_tol=PURE_TRANSLATION_TOL,
    )
    assert unnormalised.tolist() == [0]
    fine = expected == 0
    reference_matrix = selfcal.row_normalize(selfcal.kruppa_matrix(F[fine], e[fine], s[fine]))
    reference = np.linalg.svd(reference_matrix, compute_uv=False)
    tol = 2 * _normwise(reference_matrix.shape) + _normalisation(6)
    assert np.all(np.abs(sv[fine] - reference) <= tol * reference[:, :1])


def test_singular_values_refuse_what_the_chain_does_not_take(chain) -> None:
    wide = chain_source.MAX_COLS + 1
    with pytest.raises(ValueError, match=rf"r >= c and 2 <= c <= {chain_source.MAX_COLS}"):
        chain.singular_values(np.ones((2, wide + 1, wide)))
    with pytest.raises(ValueError, match=rf"r >= c and 2 <= c <= {chain_source.MAX_COLS}"):
        chain.svd(np.ones((2, wide + 1, wide)))
    with pytest.raises(ValueError, match=r"r >= c"):
        chain.svd(np.ones((5, 6)))
    with pytest.raises(ValueError, match=r"r >= c"):
        chain.singular_values(np.ones((5, 6)))
    with pytest.raises(ValueError, match="finite"):
        chain.singular_values(np.full((12, 6), np.inf))


# --- backend choice --------------------------------------------------------------------------


def test_the_backend_comes_from_the_call_then_the_environment(monkeypatch) -> None:
    monkeypatch.delenv(BACKEND_ENV, raising=False)
    assert resolve_backend("numpy") == "numpy"
    assert resolve_backend("c") == "c"
    assert resolve_backend(None) == "c"  # auto, and the chain builds here
    monkeypatch.setenv(BACKEND_ENV, "numpy")
    assert resolve_backend(None) == "numpy"
    assert resolve_backend("c") == "c"  # the call wins
    monkeypatch.setenv(BACKEND_ENV, "fortran")
    with pytest.raises(ValueError, match=rf"{BACKEND_ENV} \(environment\): expected one of"):
        resolve_backend(None)
    with pytest.raises(ValueError, match="backend: expected one of"):
        resolve_backend("cuda")


def test_without_a_compiler_auto_takes_numpy_and_c_says_why(monkeypatch, tmp_path, capsys) -> None:
    monkeypatch.setattr(_fused.shutil, "which", lambda name: None)
    with pytest.raises(FusedChainUnavailable, match="no system C compiler"):
        build_chain("baseline", tmp_path)
    monkeypatch.setattr(_fused, "_LOADED", [FusedChainUnavailable("no system C compiler")])
    assert resolve_backend("auto") == "numpy"
    with pytest.raises(FusedChainUnavailable, match="no system C compiler"):
        fused_chain()
    with pytest.raises(ValueError, match="backend: expected a backend that runs here .* no"):
        resolve_backend("c")
    result = selfcal.monte_carlo(3, 4, 1, backend="auto")
    assert result["settings"]["backend"] == "numpy"
    # the command line says so in one line (exit 2, no traceback)
    monkeypatch.setenv(BACKEND_ENV, "c")
    assert _cli_main(["experiment", "C1", "--quick", "--quiet"]) == 2
    assert "cannot be built" in capsys.readouterr().err
