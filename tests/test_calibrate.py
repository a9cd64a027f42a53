"""Linear calibration from the null vector (selfcal._calibrate; sections 2.1.2, 2.2, remark 4)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import selfcal
from selfcal._random import trial_draws
from selfcal.testing import _calibration as testing_calibration
from tests.strategies import EPS, LEDGER, intrinsics, make_scene, nonzero_scalars, scenes

#: K from the null vector of a row-equilibrated A(s) or B(s'): first-order perturbation theory
#: puts the computed null vector within (backward error ~ p eps sigma_1) / sigma_(c-1), and K
#: within that times the derivative of K from the null vector (C = K K^T spans max|K|^2 to 1):
#: a small multiple of eps kappa_K, the first-order condition number of K
#: (selfcal.testing._calibration._calibration_condition); selfcal.testing's check uses the
#: same bound and factor.
CALIBRATE_FACTOR = testing_calibration.CALIBRATE_FACTOR
#: intrinsics_from_conic on C = lambda K K^T built in float64: K K^T has rounding of a few eps
#: times |K|^2 in every entry, so the closed form returns K to a few eps times the squared
#: condition number of K relative to |K| (the factorisation loses up to cond(K) and the
#: subtractions C11 - skew^2 - u^2, C22 - v^2 another cond(K)).
FACTOR_FACTOR = 64


def _check_K(K_hat: np.ndarray, K: np.ndarray, M: np.ndarray, name: str) -> None:
    error = np.abs(K_hat - K).max() / np.abs(K).max()
    scale = EPS * testing_calibration._calibration_condition(M)
    LEDGER.record(f"{name}: |K_hat - K| / |K|, / (eps kappa_K)", error, scale)
    assert error <= CALIBRATE_FACTOR * scale, (error, scale)
    assert K_hat[2, 2] == 1.0 and np.all(np.tril(K_hat, -1) == 0)


PAPER_SCENES = scenes(K=selfcal.PAPER_K)
# the paper's K with a motion whose unnormalised A(s) has sigma_5 / sigma_1 < eps: it was
# reported as rank loss before the rank test moved to the row-equilibrated matrix
_RAW_RANK_REGRESSION = make_scene(
    np.array([[4000.0, 10.0, 3000.0], [0.0, 6000.0, 2000.0], [0.0, 0.0, 1.0]]),
    axes=[[0.6, 0.0, 0.8], [0.0, 0.6, -0.8]],
    angles=[1.0, 2.0],
    t=[[0.3, -1.2, 0.7], [1.1, 0.4, -0.5]],
)


@given(st.one_of(scenes(), PAPER_SCENES), st.booleans())
@example(_RAW_RANK_REGRESSION, False)
def test_calibrate_kruppa_returns_K_on_exact_data(scene, normalise):
    sim = scene.sim
    A = selfcal.kruppa_matrix(sim.F, sim.e, sim.s)[0]
    if normalise:
        A = selfcal.row_normalize(A)
    _check_K(selfcal.calibrate_kruppa(A), scene.K, A, "calibrate_kruppa")


@given(st.one_of(scenes(), PAPER_SCENES), st.booleans())
@example(_RAW_RANK_REGRESSION, False)
def test_calibrate_quadric_returns_K_on_exact_data(scene, normalise):
    sim = scene.sim
    B = selfcal.quadric_matrix(sim.P, sim.s_quadric)[0]
    if normalise:
        B = selfcal.row_normalize(B)
    _check_K(selfcal.calibrate_quadric(B), scene.K, B, "calibrate_quadric")


def test_calibrate_accepts_unnormalised_matrices_regression():
    """Before the fix, 1794 of 2000 such trials raised 'rank loss' on the raw A(s)."""
    K = np.array([[4000.0, 10.0, 3000.0], [0.0, 6000.0, 2000.0], [0.0, 0.0, 1.0]])
    sim = selfcal.simulate(3, 200, 5, K=K)
    A = selfcal.kruppa_matrix(sim.F, sim.e, sim.s)
    B = selfcal.quadric_matrix(sim.P, sim.s_quadric)
    raw = np.linalg.svd(A, compute_uv=False)
    assert np.any(raw[:, 4] < EPS * raw[:, 0])  # control: the raw spectrum is below eps
    for M, calibrate in ((A, selfcal.calibrate_kruppa), (B, selfcal.calibrate_quadric)):
        K_hat = calibrate(M)
        for j in range(0, 200, 20):
            _check_K(K_hat[j], K, M[j], calibrate.__name__ + " (batch)")


def test_calibrate_is_vectorised_over_trials():
    sim = selfcal.simulate(4, 6, 21)
    A = selfcal.row_normalize(selfcal.kruppa_matrix(sim.F, sim.e, sim.s))
    K_hat = selfcal.calibrate_kruppa(A)
    assert K_hat.shape == (6, 3, 3)
    for j in range(6):
        assert np.array_equal(K_hat[j], selfcal.calibrate_kruppa(A[j]))
    K_hat, valid = selfcal.calibrate_quadric(
        selfcal.quadric_matrix(sim.P, sim.s_quadric), return_valid=True
    )
    assert K_hat.shape == (6, 3, 3) and valid.shape == (6,) and valid.all()


# --- intrinsics from the conic ---------------------------------------------------------------


@given(intrinsics(), nonzero_scalars())
def test_intrinsics_from_conic_inverts_K_Kt_up_to_scale_and_sign(K, scale):
    K_hat, ok = selfcal.intrinsics_from_conic(scale * (K @ K.T))
    assert ok
    error = np.abs(K_hat - K).max() / np.abs(K).max()
    bound = FACTOR_FACTOR * EPS * np.linalg.cond(K) ** 2
    LEDGER.record("intrinsics_from_conic, / (eps cond(K)^2)", error, EPS * np.linalg.cond(K) ** 2)
    assert error <= bound


def test_intrinsics_from_conic_marks_indefinite_and_singular_conics():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        K, ok = selfcal.intrinsics_from_conic(
            np.stack([np.diag([1.0, -1.0, 1.0]), np.diag([1.0, 1.0, 0.0]), np.eye(3)])
        )
    assert ok.tolist() == [False, False, True]
    assert np.all(np.isnan(K[:2])) and np.array_equal(K[2], np.eye(3))


# --- degenerate motions: rank loss is reported -----------------------------------------------


def _calibrate_both(R, t, K=selfcal.PAPER_K):
    sim = selfcal.simulation_from_motion(K, np.asarray(R)[None], np.asarray(t)[None])
    A = selfcal.row_normalize(selfcal.kruppa_matrix(sim.F, sim.e, sim.s))
    B = selfcal.row_normalize(selfcal.quadric_matrix(sim.P, sim.s_quadric))
    return A, B


_T3 = np.array([[1.0, 0.2, -0.4], [-0.3, 1.1, 0.5]])
_T5 = np.vstack([_T3, [[0.4, -0.7, 1.3], [1.2, 0.9, -0.2]]])


def test_general_motion_calibrates_control():
    """Control for the rank-loss tests: the same translations with general rotations."""
    R = selfcal.geometry.rotation_from_axis_angle(
        np.array([[0.3, -0.5, 0.8], [0.9, 0.1, -0.2]]), np.array([0.7, 2.1])
    )
    A, B = _calibrate_both(R, _T3)
    _check_K(selfcal.calibrate_kruppa(A)[0], selfcal.PAPER_K, A[0], "calibrate_kruppa")
    _check_K(selfcal.calibrate_quadric(B)[0], selfcal.PAPER_K, B[0], "calibrate_quadric")


@pytest.mark.parametrize("t", [_T3, _T5], ids=["n=3", "n=5"])
def test_same_rotation_axis_is_reported_as_rank_loss(t):
    m = len(t)
    axis = np.broadcast_to([0.3, -0.5, 0.8], (m, 3))
    R = selfcal.geometry.rotation_from_axis_angle(axis, np.linspace(0.5, 2.5, m))
    A, B = _calibrate_both(R, t)
    with pytest.raises(
        ValueError,
        match=r"A: expected rank 5 \(a one-dimensional null space\) but the two smallest singular values are at rounding level .* rank loss",
    ):
        selfcal.calibrate_kruppa(A)
    with pytest.raises(
        ValueError, match=r"B: expected rank 9 \(a one-dimensional null space\) but .* rank loss"
    ):
        selfcal.calibrate_quadric(B)


def test_half_turns_are_reported_as_rank_loss():
    R = selfcal.geometry.rotation_from_axis_angle(
        np.array([[1.0, 2, 3], [-1, 1, 2]]), np.array([np.pi, np.pi])
    )
    A, B = _calibrate_both(R, _T3)
    with pytest.raises(ValueError, match=r"A: expected rank 5 .* rank loss"):
        selfcal.calibrate_kruppa(A)
    with pytest.raises(ValueError, match=r"B: expected rank 9 .* rank loss"):
        selfcal.calibrate_quadric(B)


def test_two_screw_motions_are_reported_as_rank_loss_on_the_kruppa_side_only():
    axes = np.array([[0.3, -0.5, 0.8], [0.9, 0.1, -0.2]])
    R = selfcal.geometry.rotation_from_axis_angle(axes, np.array([0.7, 2.1]))
    A, B = _calibrate_both(R, axes * np.array([[1.5], [-0.7]]))
    with pytest.raises(ValueError, match=r"A: expected rank 5 .* rank loss"):
        selfcal.calibrate_kruppa(A)
    _check_K(selfcal.calibrate_quadric(B)[0], selfcal.PAPER_K, B[0], "calibrate_quadric")


def test_pure_translation_is_reported():
    """Kruppa: the pairs vanish and kruppa_matrix says so; quadric: rank 4, rank loss."""
    R = np.stack([np.eye(3), np.eye(3)])
    sim = selfcal.simulation_from_motion(selfcal.PAPER_K, R[None], _T3[None])
    with pytest.raises(ValueError, match=r"vanishes at index \(0, 0\).*pure translation"):
        selfcal.kruppa_matrix(sim.F, sim.e, sim.s)
    B = selfcal.row_normalize(selfcal.quadric_matrix(sim.P, sim.s_quadric))
    with pytest.raises(ValueError, match=r"B: expected rank 9 .* rank loss"):
        selfcal.calibrate_quadric(B)


def test_two_images_are_too_few():
    """C11: one fundamental matrix is not enough (rank 3 < 5); B has 6 < 9 rows."""
    R = selfcal.geometry.rotation_from_axis_angle(np.array([[0.3, -0.5, 0.8]]), np.array([0.7]))
    F = selfcal.geometry.fundamental_from_motion(selfcal.PAPER_K, R, _T3[:1])
    e = selfcal.geometry.epipole_from_motion(selfcal.PAPER_K, _T3[:1])
    A = selfcal.kruppa_matrix(F, e, [selfcal.geometry.kruppa_scale_from_intrinsics(selfcal.PAPER_K)])
    with pytest.raises(ValueError, match=r"A: expected rank 5 .* rank loss"):
        selfcal.calibrate_kruppa(A)
    with pytest.raises(
        ValueError,
        match=r"B: expected at least 9 rows for a one-dimensional null space but got shape \(6, 10\)",
    ):
        selfcal.calibrate_quadric(np.ones((6, 10)))


# --- not positive definite, bad input --------------------------------------------------------


def _matrix_with_null_vector(x: np.ndarray, rows: int) -> np.ndarray:
    """A generic (rows, len(x)) matrix whose null space is spanned by x."""
    M = trial_draws(0, "test_calibrate", "generic-matrix", 0, (rows, len(x)), 0, 1)[0]
    x = x / np.linalg.norm(x)
    return M - np.outer(M @ x, x)


def test_indefinite_conic_is_an_error_not_a_nan():
    A = _matrix_with_null_vector(selfcal.vech(np.diag([1.0, -1.0, 1.0])), 12)
    with pytest.raises(
        ValueError,
        match=r"A: expected a positive-definite C = K K\^T from the null vector but C is not positive definite in 1 of 1",
    ):
        selfcal.calibrate_kruppa(A)
    K, valid = selfcal.calibrate_kruppa(A, return_valid=True)
    assert not valid and np.all(np.isnan(K))


def test_zero_c33_is_an_error():
    A = _matrix_with_null_vector(
        selfcal.vech(np.array([[2.0, 0.1, 0.3], [0.1, 1.0, 0.2], [0.3, 0.2, 0.0]])), 12
    )
    with pytest.raises(ValueError, match=r"C33 = 0 \(scale K33 = 1 cannot be fixed\)"):
        selfcal.calibrate_kruppa(A)


def test_calibrate_rejects_wrong_shapes_and_values():
    with pytest.raises(
        ValueError, match=r"A: expected shape \(\.\.\., m, 6\) but got shape \(12, 7\)"
    ):
        selfcal.calibrate_kruppa(np.ones((12, 7)))
    with pytest.raises(
        ValueError,
        match=r"A: expected at least 5 rows for a one-dimensional null space but got shape \(4, 6\)",
    ):
        selfcal.calibrate_kruppa(np.ones((4, 6)))
    with pytest.raises(
        ValueError, match=r"B: expected shape \(\.\.\., m, 10\) but got shape \(12, 6\)"
    ):
        selfcal.calibrate_quadric(np.ones((12, 6)))
    A = np.ones((12, 6))
    A[3, 4] = np.nan
    with pytest.raises(
        ValueError, match=r"A: expected finite values but got nan at index \(3, 4\)"
    ):
        selfcal.calibrate_kruppa(A)
    with pytest.raises(ValueError, match=r"B: expected a float64 array but got an object array"):
        selfcal.calibrate_quadric(np.ones((12, 10), dtype=object))
