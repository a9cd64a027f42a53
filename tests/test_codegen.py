"""Generated kernels against the SymPy derivation, and the codegen drift check
(symbolic.codegen, selfcal._generated)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from functools import cache
from pathlib import Path

import flint
import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from selfcal import _generated as gen
from symbolic import codegen, derivation
from tests.strategies import EPS, LEDGER, rational_arrays, rationals, to_fmpq, to_mpf

REPO = Path(__file__).resolve().parent.parent
FAMILIES = {family.name: family for family in derivation.families()}

#: A kernel entry is a polynomial of degree <= 3 with at most ~10 terms and integer
#: coefficients <= 2: evaluated in float64 it is within gamma_16 ~ 16 eps of the exact value
#: times the same polynomial with every coefficient and input replaced by its absolute value
#: (the standard forward error bound of a sum of products), and the float inputs themselves
#: are the rationals rounded (one more ulp per factor, covered by the 16).
FLOAT_FACTOR = 16
#: mpmath at MPMATH_DPS digits: the same bound with 10^-MPMATH_DPS in place of eps.
MPMATH_DPS = 50
MPMATH_FACTOR = 16

#: Exact SymPy evaluation costs ~0.1 s a matrix: fewer examples than the profile's default.
EXACT_EXAMPLES = max(5, settings.default.max_examples // 6)


@cache
def _absolute(name: str) -> sp.Matrix:
    """The family's matrix with every coefficient replaced by its absolute value."""
    family = FAMILIES[name]
    symbols = sorted(family.components, key=lambda s: s.name)

    def absolute(entry: sp.Expr) -> sp.Expr:
        if entry == 0:
            return sp.Integer(0)
        poly = sp.Poly(entry, *symbols)
        return sum(
            abs(c) * sp.Mul(*(x**k for x, k in zip(symbols, m, strict=True)))
            for m, c in poly.terms()
        )

    return family.matrix.applyfunc(absolute)


@st.composite
def kernel_inputs(draw, name: str):
    """Rational inputs (object arrays) for one family, keyed by argument name."""
    family = FAMILIES[name]
    return {
        arg: draw(rational_arrays(shape)) if shape else draw(rationals())
        for arg, shape in family.inputs
    }


def _substitution(name: str, inputs: dict) -> dict:
    family = FAMILIES[name]
    values = {}
    for symbol, (arg, index) in family.components.items():
        value = inputs[arg]
        values[symbol] = value[index] if index else value
    return values


def _call(name: str, inputs: dict):
    family = FAMILIES[name]
    return getattr(gen, name)(*(inputs[arg] for arg, _ in family.inputs))


@pytest.mark.parametrize("name", sorted(FAMILIES))
@settings(max_examples=EXACT_EXAMPLES)
@given(data=st.data())
def test_kernels_equal_exact_sympy_evaluation(name, data):
    inputs = data.draw(kernel_inputs(name))
    values = _substitution(name, inputs)
    exact = FAMILIES[name].matrix.subs(values)
    got = _call(name, {k: np.asarray(v, dtype=object) for k, v in inputs.items()})
    assert got.dtype == object and got.shape == exact.shape
    for i in range(exact.rows):
        for j in range(exact.cols):
            assert got[i, j] == exact[i, j], (name, i, j)
            assert isinstance(got[i, j], sp.Rational), (name, i, j, type(got[i, j]))
    # python-flint rationals: the same exact values
    flint_inputs = {k: to_fmpq(np.asarray(v, dtype=object)) for k, v in inputs.items()}
    got_flint = _call(name, flint_inputs)
    for i in range(exact.rows):
        for j in range(exact.cols):
            value = got_flint[i, j]
            assert isinstance(value, flint.fmpq)
            assert sp.Rational(int(value.p), int(value.q)) == exact[i, j]


@pytest.mark.parametrize("name", sorted(FAMILIES))
@settings(max_examples=EXACT_EXAMPLES)
@given(data=st.data())
def test_kernels_agree_with_exact_values_in_mpmath_and_float64(name, data):
    inputs = data.draw(kernel_inputs(name))
    values = _substitution(name, inputs)
    exact = FAMILIES[name].matrix.xreplace(values)
    scale = _absolute(name).xreplace({k: abs(v) for k, v in values.items()})
    exact_f = np.array(exact.tolist(), dtype=float)
    scale_f = np.array(scale.tolist(), dtype=float)
    # float64
    floats = {k: np.asarray(v, dtype=float) for k, v in inputs.items()}
    got = _call(name, floats)
    assert got.dtype == np.float64
    error = np.abs(got - exact_f)
    LEDGER.record("float64 kernel vs exact, / (eps |poly|(|x|))", error, EPS * scale_f)
    assert np.all(error <= FLOAT_FACTOR * EPS * scale_f)
    # mpmath
    with mpmath.workdps(MPMATH_DPS):
        mp_inputs = {k: to_mpf(np.asarray(v, dtype=object), MPMATH_DPS) for k, v in inputs.items()}
        got_mp = _call(name, mp_inputs)
        tolerance = MPMATH_FACTOR * mpmath.mpf(10) ** -MPMATH_DPS
        for i in range(exact.rows):
            for j in range(exact.cols):
                assert isinstance(got_mp[i, j], mpmath.mpf)
                reference = mpmath.mpf(exact[i, j].p) / exact[i, j].q
                bound = tolerance * (mpmath.mpf(scale[i, j].p) / scale[i, j].q)
                assert abs(got_mp[i, j] - reference) <= bound


def test_kernels_broadcast_over_leading_axes():
    g = np.linspace(-1.0, 1.0, 2 * 9).reshape(2, 1, 3, 3)
    e = np.linspace(0.5, 2.0, 4 * 3).reshape(4, 3)
    s = np.linspace(0.1, 0.9, 2 * 4).reshape(2, 4)
    block = gen.kruppa_block(g, e, s)
    assert block.shape == (2, 4, 6, 6)
    for i in range(2):
        for j in range(4):
            assert np.array_equal(block[i, j], gen.kruppa_block(g[i, 0], e[j], s[i, j]))
            assert np.array_equal(gen.kruppa_L(g)[i, 0] - s[i, j] * gen.kruppa_R(e)[j], block[i, j])
    P = np.linspace(-2.0, 2.0, 3 * 12).reshape(3, 1, 3, 4)
    sq = np.array([0.5, 2.0])
    qb = gen.quadric_block(P, sq)
    assert qb.shape == (3, 2, 6, 10)
    assert np.array_equal(qb[2, 1], gen.quadric_block(P[2, 0], sq[1]))
    assert gen.quadric_R(np.zeros((0, 3, 4))).shape == (0, 6, 10)
    assert gen.kruppa_L(np.zeros((2, 0, 3, 3), dtype=object)).shape == (2, 0, 6, 6)


def test_kernels_fill_constant_entries_with_the_input_type():
    structure = derivation.quadric_L()
    P_exact = np.full((2, 3, 4), sp.Rational(1, 3), dtype=object)
    P_mp = to_mpf(P_exact)
    P_flint = to_fmpq(P_exact)
    for P, kind in ((P_exact, sp.Integer), (P_mp, mpmath.mpf), (P_flint, flint.fmpq)):
        L = gen.quadric_L(P)
        assert L.dtype == object and L.shape == (2, 6, 10)
        assert all(isinstance(v, kind) for v in L.flat), kind
        assert all(
            L[b, i, j] == structure[i, j] for b in range(2) for i in range(6) for j in range(10)
        )
    L = gen.quadric_L(np.ones((3, 4)))
    assert L.dtype == np.float64 and np.array_equal(L, np.eye(6, 10))
    # zero entries of R(e) are exact zeros of the element type, not shared Python ints
    zeros = [(i, j) for i in range(6) for j in range(6) if derivation.kruppa_R()[i, j] == 0]
    assert len(zeros) == 15
    R = gen.kruppa_R(
        to_mpf(np.array([sp.Rational(1, 2), sp.Rational(-2, 3), sp.Rational(5, 7)], dtype=object))
    )
    assert all(isinstance(R[i, j], mpmath.mpf) and R[i, j] == 0 for i, j in zeros)
    R = gen.kruppa_R(np.array([0.5, -2.0, 5.0]))
    assert R.dtype == np.float64 and all(R[i, j] == 0 for i, j in zeros)
    # a constant 1 plus a product on the quadric block: exact 1 - s P11^2 on Rationals
    qb = gen.quadric_block(P_exact[0], sp.Rational(3, 2))
    assert qb[0, 0] == 1 - sp.Rational(3, 2) * sp.Rational(1, 9)


def test_kernels_reject_wrong_shapes():
    with pytest.raises(
        ValueError, match=r"F: expected an array of shape \(\.\.\., 3, 3\) but got shape \(3, 4\)"
    ):
        gen.kruppa_L(np.ones((3, 4)))
    with pytest.raises(
        ValueError, match=r"P: expected an array of shape \(\.\.\., 3, 4\) but got shape \(4,\)"
    ):
        gen.quadric_R(np.ones(4))


# --- the drift check -------------------------------------------------------------------------


def test_codegen_check_passes_on_the_committed_tree():
    result = subprocess.run(
        [sys.executable, "-m", "symbolic.codegen", "--check"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "generated kernels are current" in result.stdout


def test_generated_files_are_what_the_derivation_renders():
    rendered = codegen.render_targets()
    assert sorted(rendered) == ["array-api", "c", "chain", "numpy"]
    assert rendered["numpy"] == codegen.render()
    sources = ("Source: symbolic/derivation.py", "Source: symbolic/jacobians.py")
    for target in codegen.TARGETS:
        for name, text in rendered[target.name].items():
            committed = (REPO / target.directory / name).read_text(encoding="utf-8")
            assert committed == text, (target.name, name)
            assert "GENERATED FILE -- DO NOT EDIT." in text.splitlines()[0], (target.name, name)
            assert any(source in text for source in sources), (target.name, name)


@pytest.fixture
def generated_copy(tmp_path):
    """A tree holding a copy of every target's committed folder."""
    for target in codegen.TARGETS:
        shutil.copytree(
            REPO / target.directory,
            tmp_path / target.directory,
            ignore=shutil.ignore_patterns("__pycache__"),
        )
    return tmp_path


def test_codegen_check_fails_with_a_diff_when_a_kernel_is_altered(generated_copy, capsys):
    kernels = generated_copy / "selfcal" / "_generated" / "kernels.py"
    text = kernels.read_text(encoding="utf-8")
    assert text.count("out[0, 0] = F11**2\n") == 2  # kruppa_L and kruppa_block
    kernels.write_text(
        text.replace("out[0, 0] = F11**2\n", "out[0, 0] = F11**3\n", 1), encoding="utf-8"
    )
    assert codegen.main(["--check", "--root", str(generated_copy)]) == 1
    captured = capsys.readouterr()
    assert "-    out[0, 0] = F11**3" in captured.out
    assert "+    out[0, 0] = F11**2" in captured.out
    assert (
        "kernels.py (committed)" in captured.out
        and "kernels.py (from the derivation)" in captured.out
    )
    assert "drift from symbolic/derivation.py" in captured.err
    # only the altered target drifts
    assert codegen.main(["--check", "--root", str(generated_copy), "--target", "c"]) == 0
    assert codegen.main(["--check", "--root", str(generated_copy), "--target", "array-api"]) == 0
    capsys.readouterr()
    # the same through the command line, as `make test` runs it
    result = subprocess.run(
        [sys.executable, "-m", "symbolic.codegen", "--check", "--root", str(generated_copy)],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 1
    assert "+    out[0, 0] = F11**2" in result.stdout


def test_codegen_check_fails_with_a_diff_when_the_c_header_is_altered(generated_copy, capsys):
    header = generated_copy / "kernels" / "c" / "selfcal_kernels.h"
    text = header.read_text(encoding="utf-8")
    line = "    R[4] = -2.0*e2*e3;\n"  # kruppa_R (0, 4); the appendix prints -2 e'_k e'^3
    assert text.count(line) == 1
    header.write_text(text.replace(line, "    R[4] = -e2*e3;\n"), encoding="utf-8")
    assert codegen.main(["--check", "--root", str(generated_copy)]) == 1
    out = capsys.readouterr().out
    assert "-    R[4] = -e2*e3;" in out and "+    R[4] = -2.0*e2*e3;" in out
    assert "selfcal_kernels.h (committed)" in out


def test_codegen_check_fails_with_a_diff_when_the_array_api_kernel_is_altered(
    generated_copy, capsys
):
    module = generated_copy / "selfcal" / "_generated_xp" / "kernels.py"
    text = module.read_text(encoding="utf-8")
    line = "        -(e3*e3),  # (1, 1)\n"  # kruppa_R; the appendix prints it with sign +
    assert text.count(line) == 1
    module.write_text(text.replace(line, "        (e3*e3),  # (1, 1)\n"), encoding="utf-8")
    assert codegen.main(["--check", "--root", str(generated_copy), "--target", "array-api"]) == 1
    out = capsys.readouterr().out
    assert "+        -(e3*e3),  # (1, 1)" in out


def test_codegen_check_fails_with_a_diff_when_the_chain_is_altered(generated_copy, capsys):
    source = generated_copy / "selfcal" / "_generated_chain" / "chain.c"
    text = source.read_text(encoding="utf-8")
    line = "    out[0] = (F11*F11);\n"  # kruppa_block (0, 0), as in every other target
    assert text.count(line) == 1
    source.write_text(text.replace(line, "    out[0] = (F11*F12);\n"), encoding="utf-8")
    assert codegen.main(["--check", "--root", str(generated_copy), "--target", "chain"]) == 1
    out = capsys.readouterr().out
    assert "-    out[0] = (F11*F12);" in out and "+    out[0] = (F11*F11);" in out
    assert codegen.main(["--check", "--root", str(generated_copy), "--target", "numpy"]) == 0


def test_codegen_check_fails_when_a_generated_file_is_missing(generated_copy, capsys):
    (generated_copy / "selfcal" / "_generated" / "__init__.py").unlink()
    (generated_copy / "kernels" / "c" / "selfcal_kernels.h").unlink()
    assert codegen.main(["--check", "--root", str(generated_copy)]) == 1
    out = capsys.readouterr().out
    assert "__init__.py: missing" in out and "selfcal_kernels.h: missing" in out


def test_codegen_regenerates_into_a_root(tmp_path, capsys):
    out = tmp_path / "fresh"
    assert codegen.main(["--root", str(out)]) == 0
    for target in codegen.TARGETS:
        files = sorted(p.name for p in (out / target.directory).iterdir())
        assert files == sorted(target.render()), target.name
    assert sorted(p.name for p in (out / "selfcal" / "_generated").iterdir()) == [
        "__init__.py",
        "jacobians.py",
        "kernels.py",
    ]
    assert codegen.main(["--check", "--root", str(out)]) == 0
    assert "generated kernels are current" in capsys.readouterr().out
    assert codegen.main(["--root", str(tmp_path / "c_only"), "--target", "c"]) == 0
    assert sorted(p.name for p in (tmp_path / "c_only").rglob("*") if p.is_file()) == [
        "README.md",
        "selfcal_kernels.h",
    ]
