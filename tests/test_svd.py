"""The thin SVD of the image routes (selfcal._svd): the fused chain's factorisation against
its backward-error bound, the orthogonality of its vectors, its agreement with LAPACK's
vectors within Wedin's bound, its null vectors, and the matrices it leaves to LAPACK."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from selfcal import _generated_chain as chain_source
from selfcal import _svd
from selfcal._fused import BACKEND_ENV, fused_chain
from selfcal._random import generator_for
from selfcal._svd import thin_svd
from tests.strategies import EPS, LEDGER, bits

pytest.importorskip("cffi", reason="cffi loads the fused chain")
pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no system C compiler `cc` on PATH")

#: Backward error of the factorisation, in units of sqrt(r c) eps sigma_1: Householder QR, the
#: second QR, the rotations and the products that form U and V are orthogonal
#: transformations, normwise backward stable with O(r c) eps ||A|| in the worst case and
#: about sqrt(r c) eps ||A|| when the roundings add like a random walk (Higham, Accuracy and
#: Stability of Numerical Algorithms, 2nd ed., thm. 19.4 and sec. 2.8). Measured: at most
#: 1.75 over 3,000 drawn matrices of 2 to 200 rows, 2 to 12 columns, graded up to 1e-8.
BACKWARD_EPS_PER_SQRT_SIZE = 4.0
#: Departure of V from orthonormal columns, in units of c eps: the rotations of a few sweeps
#: (quadratic convergence after the preconditioning) and the c reflectors of the second QR,
#: each a few eps on a row of length c. Measured: at most 4.0 over the same matrices.
V_ORTHOGONALITY_EPS_PER_C = 8.0
#: Departure of U from orthonormal columns, in units of sqrt(r c) eps: U = Q [W; 0] applies
#: the c reflectors of length r of the first QR, each of backward error about sqrt(r) eps
#: (the random-walk estimate above). Measured: at most 2.0 over the same matrices.
U_ORTHOGONALITY_EPS_PER_SQRT_SIZE = 4.0
#: Wedin's bound for a singular vector: two factorisations, each with a backward error
#: within :data:`BACKWARD_EPS_PER_SQRT_SIZE`, give vectors j at an angle of at most their
#: two errors over the gap of sigma_j to the other singular values (Stewart and Sun, Matrix
#: Perturbation Theory, thm. V.4.4); 2 sqrt(2) for the two sides of the bound.
WEDIN_FACTOR = 2.0 * np.sqrt(2.0)


def _graded(seed: int, rows: int, cols: int, span: float) -> np.ndarray:
    g = generator_for(seed, "test_svd", "graded", rows, cols)
    return g.standard_normal((rows, cols)) * 10.0 ** g.uniform(-span, 0.0, (1, cols))


shapes = st.integers(2, chain_source.MAX_COLS).flatmap(
    lambda c: st.tuples(st.integers(c, max(c, 200)), st.just(c))
)


@given(seed=st.integers(0, 2**32 - 1), shape=shapes, span=st.floats(0.0, 8.0))
@example(seed=0, shape=(100, 12), span=0.0)
@example(seed=0, shape=(4, 4), span=8.0)
@settings(deadline=None)
def test_the_factorisation_is_backward_stable_and_orthogonal(seed: int, shape: tuple[int, int], span: float) -> None:
    rows, cols = shape
    M = _graded(seed, rows, cols, span)
    U, s, Vt = thin_svd(M)
    assert U is not None
    sigma_1 = float(np.linalg.norm(M, 2))
    backward = np.linalg.norm(U * s @ Vt - M, 2) / (np.sqrt(rows * cols) * EPS * sigma_1)
    LEDGER.record("svd: backward error / (sqrt(rc) eps sigma_1)", np.array([backward]), 1.0)
    assert backward <= BACKWARD_EPS_PER_SQRT_SIZE
    assert np.all(np.diff(s) <= 0) and np.all(s >= 0)
    assert np.linalg.norm(Vt @ Vt.T - np.eye(cols), 2) <= V_ORTHOGONALITY_EPS_PER_C * cols * EPS
    U_unit = np.sqrt(rows * cols) * EPS
    assert np.linalg.norm(U.T @ U - np.eye(cols), 2) <= U_ORTHOGONALITY_EPS_PER_SQRT_SIZE * U_unit
    # the values are the chain's singular values, bit for bit
    np.testing.assert_array_equal(bits(s), bits(fused_chain().singular_values(M)[0]))


@given(seed=st.integers(0, 2**32 - 1), shape=shapes)
@settings(deadline=None)
def test_the_vectors_agree_with_lapacks_within_wedins_bound(seed: int, shape: tuple[int, int]) -> None:
    rows, cols = shape
    M = _graded(seed, rows, cols, 0.0)
    U, s, Vt = thin_svd(M)
    U0, s0, Vt0 = np.linalg.svd(M, full_matrices=False)
    assert U is not None
    error = BACKWARD_EPS_PER_SQRT_SIZE * np.sqrt(rows * cols) * EPS * s0[0]
    gaps = np.array([np.min(np.abs(np.delete(s0, j) - s0[j])) for j in range(cols)])
    # a gap of a few rounding errors leaves the vectors undetermined: no bound to test
    judged = gaps > 1e3 * error
    assume(np.any(judged))
    for side, ours, lapack in (("V", Vt, Vt0), ("U", U.T, U0.T)):
        # the vectors are signed freely: |a - sign(a.b) b| = 2 sin(angle / 2) is the angle
        sign = np.where(np.sum(ours * lapack, axis=-1) < 0, -1.0, 1.0)
        angle = np.linalg.norm(ours - sign[:, None] * lapack, axis=-1)
        bound = WEDIN_FACTOR * error / gaps + 2 * np.sqrt(rows) * EPS  # plus the rounding of a - b
        LEDGER.record(f"svd: {side} angle to LAPACK's / Wedin's bound", angle[judged], bound[judged])
        assert np.all(angle[judged] <= bound[judged]), side
    np.testing.assert_allclose(s, s0, rtol=0, atol=2 * error)


@given(seed=st.integers(0, 2**32 - 1), shape=shapes)
@settings(deadline=None)
def test_the_last_right_vector_is_the_null_vector(seed: int, shape: tuple[int, int]) -> None:
    rows, cols = shape
    g = generator_for(seed, "test_svd", "null", rows, cols)
    M = g.standard_normal((rows, cols - 1)) @ g.standard_normal((cols - 1, cols))
    _, s, Vt = thin_svd(M, compute_u=False)
    v = Vt[-1]
    sigma_1 = float(np.linalg.norm(M, 2))
    # the rounding of the product is the only thing that makes M of full rank
    tol = BACKWARD_EPS_PER_SQRT_SIZE * np.sqrt(rows * cols) * EPS * sigma_1 * cols
    assert np.linalg.norm(M @ v) <= tol
    assert s[-1] <= tol


def test_a_zero_singular_value_gets_a_zero_left_vector() -> None:
    M = np.zeros((3, 6, 3))
    M[:, :, :2] = generator_for(1, "test_svd", "zero", 0, 0).standard_normal((3, 6, 2))
    U, s, Vt = thin_svd(M)
    assert U is not None
    assert np.all(s[:, -1] == 0.0)
    assert np.all(U[:, :, -1] == 0.0)
    np.testing.assert_allclose(np.abs(Vt[:, -1]), np.broadcast_to([0.0, 0.0, 1.0], (3, 3)), atol=0)


def test_what_the_chain_does_not_serve_is_lapacks_bit_for_bit() -> None:
    g = generator_for(2, "test_svd", "lapack", 0, 0)
    wide = chain_source.MAX_COLS + 1
    for M in (g.standard_normal((4, 7, 1)), g.standard_normal((4, wide + 2, wide)),
              g.standard_normal((4, 3, 5)), np.zeros((0, 6, 4))):
        U, s, Vt = thin_svd(M)
        U0, s0, Vt0 = np.linalg.svd(M, full_matrices=False)
        for got, want in ((U, U0), (s, s0), (Vt, Vt0)):
            np.testing.assert_array_equal(bits(got), bits(want))


def test_a_matrix_with_a_nan_goes_to_lapack_and_fails_as_it_does() -> None:
    M = generator_for(3, "test_svd", "nan", 0, 0).standard_normal((5, 8, 4))
    M[2, 3, 1] = np.nan
    with pytest.raises(np.linalg.LinAlgError) as lapack:
        np.linalg.svd(M[2:3], full_matrices=False)
    with pytest.raises(np.linalg.LinAlgError, match=str(lapack.value)):
        thin_svd(M)


def test_a_flagged_matrix_is_recomputed_by_lapack(monkeypatch: pytest.MonkeyPatch) -> None:
    """A matrix the chain flags (as if its sweeps had not converged) gets LAPACK's bits; the
    others keep the chain's."""
    M = generator_for(4, "test_svd", "flagged", 0, 0).standard_normal((6, 9, 5))
    chain = fused_chain()
    honest = chain.svd(M)

    class Flagging:
        def svd(self, matrices, *, compute_u):  # noqa: ANN001, ANN202
            U, s, Vt, status = chain.svd(matrices, compute_u=compute_u)
            status[[1, 4]] = chain_source.NO_CONVERGENCE
            return U, s, Vt, status

    monkeypatch.setattr(_svd, "fused_chain", Flagging)
    U, s, Vt = thin_svd(M)
    U0, s0, Vt0 = np.linalg.svd(M, full_matrices=False)
    for got, chains, lapack in ((U, honest[0], U0), (s, honest[1], s0), (Vt, honest[2], Vt0)):
        np.testing.assert_array_equal(bits(got[[1, 4]]), bits(lapack[[1, 4]]))
        np.testing.assert_array_equal(bits(got[[0, 2, 3, 5]]), bits(chains[[0, 2, 3, 5]]))
    # control: the chain's bits differ from LAPACK's, so the check above tells them apart
    assert not np.array_equal(bits(honest[2][[1, 4]]), bits(Vt0[[1, 4]]))


def test_the_numpy_backend_is_lapacks_bit_for_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    M = generator_for(5, "test_svd", "backend", 0, 0).standard_normal((7, 20, 6))
    monkeypatch.setenv(BACKEND_ENV, "numpy")
    U, s, Vt = thin_svd(M)
    U0, s0, Vt0 = np.linalg.svd(M, full_matrices=False)
    for got, want in ((U, U0), (s, s0), (Vt, Vt0)):
        np.testing.assert_array_equal(bits(got), bits(want))
    monkeypatch.setenv(BACKEND_ENV, "c")
    assert not np.array_equal(bits(thin_svd(M)[2]), bits(Vt0))
