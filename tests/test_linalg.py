"""Row normalisation, singular values and condition numbers (selfcal._linalg; remark 3)."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import selfcal
from selfcal._linalg import FIXED_COLUMN
from tests.strategies import EPS, LEDGER, rational_scenes, scenes, to_mpf, to_object


def unit_row_tolerance(cols: int) -> float:
    """A normalised row's 2-norm: c squares summed (gamma_c), a square root, and two divisions
    per entry (by the largest entry, then by the norm), so |norm - 1| <= (c + 4) eps to first
    order; 2 (c + 4) eps covers every width."""
    return 2 * (cols + 4) * EPS


#: (N v)_i against (M v)_i / ||M_i||: both sides are the same dot product up to the rounding of
#: the normalisation (unit_row_tolerance) and of the two dot products (gamma_c each), all
#: relative to |N| |v|: 4 unit-row tolerances cover them.
NORMALISED_RESIDUAL_FACTOR = 4
#: mpmath working precision for the high-precision check, and the tolerance on |norm^2 - 1|
#: there: the same rounding argument at 10^-40 instead of eps, with 5 digits to spare.
MPMATH_DPS = 40
MPMATH_TOL = 10.0 ** -(MPMATH_DPS - 5)


#: SVD of a diagonal matrix with a random orthogonal factor: LAPACK's backward error is a
#: small multiple of eps sigma_1, so every singular value comes back within that.
SVD_FACTOR = 32


# any finite row with at least one entry away from 0 (the full float range, huge and tiny)
_finite = st.floats(allow_nan=False, allow_infinity=False, allow_subnormal=False, width=64)
_matrices = hnp.arrays(
    np.float64, hnp.array_shapes(min_dims=2, max_dims=3, min_side=1, max_side=6), elements=_finite
)


@given(_matrices)
@example(np.array([[1.7e308, 1.7e308], [1e-200, 3e-200], [3.0, 4.0]]))  # overflow / underflow
def test_row_normalize_gives_unit_rows(M):
    if np.any(np.abs(M).max(axis=-1) < np.finfo(np.float64).tiny):
        with pytest.raises(ValueError, match="is zero"):
            selfcal.row_normalize(M)
        return
    N = selfcal.row_normalize(M)
    norms = np.linalg.norm(N, axis=-1)
    deviation = np.abs(norms - 1)
    LEDGER.record("row_normalize |norm - 1|, / eps", deviation, EPS)
    assert np.all(deviation <= unit_row_tolerance(M.shape[-1]))
    # direction kept: N is a positive multiple of M, row by row
    scaled = M / np.abs(M).max(axis=-1, keepdims=True)
    assert np.all(np.sign(N) == np.sign(scaled))


@given(st.one_of(scenes(), scenes(K=selfcal.PAPER_K)))
def test_row_normalize_keeps_the_null_space(scene):
    sim = scene.sim
    for M, v in (
        (selfcal.kruppa_matrix(sim.F, sim.e, sim.s)[0], selfcal.vech(sim.C)),
        (selfcal.quadric_matrix(sim.P, sim.s_quadric)[0], selfcal.vech(sim.Omega)),
    ):
        N = selfcal.row_normalize(M)
        # row i of N is row i of M over its norm, so (N v)_i = (M v)_i / ||M_i||: exactly the
        # same null space, and the residual of each row scales by the same factor
        norms = np.linalg.norm(M, axis=-1)
        residual = np.abs(N @ v - (M @ v) / norms)
        scale = np.abs(N) @ np.abs(v)
        assert np.all(
            residual <= NORMALISED_RESIDUAL_FACTOR * unit_row_tolerance(M.shape[-1]) * scale
        )
        # the null vector of the normalised matrix is the true one
        _, _, Vt = np.linalg.svd(N)
        null = Vt[-1] * np.sign(Vt[-1] @ v)
        sv = np.linalg.svd(N, compute_uv=False)
        # sin of the angle between computed and true null vector <= (backward error) / gap
        angle = np.linalg.norm(null - v / np.linalg.norm(v))
        bound = (
            SVD_FACTOR * EPS * sv[0] / sv[-2] + np.linalg.norm(N @ v) / np.linalg.norm(v) / sv[-2]
        )
        LEDGER.record("null vector of row_normalize(M), / bound", angle, bound / SVD_FACTOR)
        assert angle <= bound


@given(rational_scenes(3))
def test_row_normalize_works_on_exact_and_mpmath_arrays(scene):
    sim = scene.sim
    B = selfcal.quadric_matrix(sim.P, sim.s_quadric)[0][:3]
    N = selfcal.row_normalize(B)
    assert all(sp.simplify(sum(v * v for v in row) - 1) == 0 for row in N)
    with mpmath.workdps(MPMATH_DPS):
        N = selfcal.row_normalize(to_mpf(B, MPMATH_DPS))
        assert all(isinstance(v, mpmath.mpf) for v in N.flat)
        assert all(abs(sum(v * v for v in row) - 1) < MPMATH_TOL for row in N)


def test_row_normalize_names_the_zero_row():
    M = np.ones((2, 4, 3))
    M[1, 2] = 0
    with pytest.raises(
        ValueError,
        match=r"M: expected rows with nonzero norm but row 3 \(1-based\) of the matrix at batch index \(1,\) is zero",
    ):
        selfcal.row_normalize(M)
    exact = to_object([[sp.Integer(1), sp.Integer(2)], [sp.Integer(0), sp.Integer(0)]])
    with pytest.raises(ValueError, match=r"row 2 \(1-based\) of the matrix is zero"):
        selfcal.row_normalize(exact)


def test_row_normalize_rejects_bad_input():
    with pytest.raises(
        ValueError, match=r"M: expected shape \(\.\.\., m, m\) but got shape \(3,\)"
    ):
        selfcal.row_normalize(np.ones(3))
    with pytest.raises(
        ValueError, match=r"M: expected finite values but got inf at index \(0, 1\)"
    ):
        selfcal.row_normalize(np.array([[1.0, np.inf]]))
    with pytest.raises(ValueError, match=r"M: expected a real numeric array but got dtype <U1"):
        selfcal.row_normalize(np.array([["a", "b"]]))


# --- singular values and the three condition numbers -----------------------------------------


_SIDES = st.integers(2, 8)


@st.composite
def spectra(draw, rows=_SIDES, cols=_SIDES):
    """(M, sigma) with M = U diag(sigma) V^T, U and V from QR of drawn matrices."""
    r, c = draw(rows), draw(cols)
    k = min(r, c)
    logs = sorted((draw(st.floats(-6, 6)) for _ in range(k)), reverse=True)
    sigma = np.array([10.0**v for v in logs])
    U, _ = np.linalg.qr(
        draw(hnp.arrays(np.float64, (r, r), elements=st.floats(-1, 1))) + 3 * np.eye(r)
    )
    V, _ = np.linalg.qr(
        draw(hnp.arrays(np.float64, (c, c), elements=st.floats(-1, 1))) + 3 * np.eye(c)
    )
    S = np.zeros((r, c))
    S[:k, :k] = np.diag(sigma)
    return U @ S @ V.T, sigma


@given(spectra())
def test_singular_values_are_the_spectrum_in_descending_order(pair):
    M, sigma = pair
    sv = selfcal.singular_values(M)
    assert np.all(np.diff(sv) <= 0)
    assert np.all(np.abs(sv - sigma) <= SVD_FACTOR * EPS * sigma[0])


@given(spectra(rows=st.integers(6, 8), cols=st.just(6)))
def test_condition_numbers_follow_their_definitions(pair):
    M, _ = pair
    sv = np.linalg.svd(M, compute_uv=False)
    assert selfcal.condition_number(M) == sv[0] / sv[-1]
    assert selfcal.condition_number(M, "plain") == sv[0] / sv[-1]
    assert selfcal.condition_number(M, "effective") == sv[0] / sv[4]
    for fixed in (None, 0, 3):
        column = FIXED_COLUMN if fixed is None else fixed
        sd = np.linalg.svd(np.delete(M, column, axis=-1), compute_uv=False)
        assert selfcal.condition_number(M, "dehomogenised", fixed=fixed) == sd[0] / sd[-1]


def test_condition_numbers_of_known_matrices():
    D = np.diag([8.0, 4.0, 2.0, 1.0])
    assert selfcal.condition_number(D) == 8.0
    assert selfcal.condition_number(D, "effective") == 4.0
    assert selfcal.condition_number(D, "dehomogenised", fixed=3) == 4.0
    assert selfcal.condition_number(D, "dehomogenised", fixed=0) == 4.0
    # a singular matrix: +inf, never NaN
    S = np.diag([1.0, 1.0, 0.0])
    assert selfcal.condition_number(S) == math.inf
    assert selfcal.condition_number(S, "effective") == 1.0
    assert selfcal.condition_number(np.zeros((3, 3)), "effective") == math.inf


def test_condition_number_is_vectorised():
    sim = selfcal.simulate(3, 4, 2)
    A = selfcal.row_normalize(selfcal.kruppa_matrix(sim.F, sim.e, sim.s))
    for kind in selfcal.CONDITION_KINDS:
        batch = selfcal.condition_number(A, kind)
        assert batch.shape == (4,)
        assert np.array_equal(batch, [selfcal.condition_number(A[j], kind) for j in range(4)])
    assert selfcal.singular_values(A).shape == (4, 6)


def test_condition_number_rejects_bad_arguments():
    M = np.eye(6)
    with pytest.raises(
        ValueError,
        match=r"kind: expected one of \['dehomogenised', 'effective', 'plain'\] but got 'max'",
    ):
        selfcal.condition_number(M, "max")
    with pytest.raises(
        ValueError, match=r"fixed: only meaningful for kind='dehomogenised' but got kind='plain'"
    ):
        selfcal.condition_number(M, fixed=2)
    with pytest.raises(ValueError, match=r"fixed: expected a column index in \[0, 6\) but got 6"):
        selfcal.condition_number(M, "dehomogenised", fixed=6)
    with pytest.raises(
        ValueError, match=r"fixed: expected a column index in \[0, 6\) but got True"
    ):
        selfcal.condition_number(M, "dehomogenised", fixed=True)
    with pytest.raises(
        ValueError,
        match=r"M: the effective condition number needs at least c - 1 = 5 rows and 2 columns but got shape \(3, 6\)",
    ):
        selfcal.condition_number(np.ones((3, 6)), "effective")
    with pytest.raises(ValueError, match=r"M: expected a float64 array but got an object array"):
        selfcal.singular_values(np.eye(2, dtype=object))
    with pytest.raises(ValueError, match=r"M: expected finite values but got nan"):
        selfcal.condition_number(np.array([[1.0, np.nan], [0.0, 1.0]]))
