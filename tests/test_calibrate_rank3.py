"""Dual-quadric calibration with the rank-3 constraint of Omega* (selfcal._calibrate,
calibrate_quadric(..., enforce_rank3=True); section 2.2, Sturm 2000)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import selfcal
from selfcal._calibrate import rank3_candidates
from selfcal._validation import EPS
from selfcal._vech import unvech, vech

#: K from exact float64 data: rounding of B (~1e3 eps relative, the paper's K has |K| ~ 1e3)
#: amplified by the conditioning of the null space; the linear route reaches ~3e-11 relative
#: on these draws, the pencil ~2e-10 (measured): 1e6 eps ~ 2e-10 * 1.1 bounds both.
K_TOL = 1e6 * EPS

seeds = st.integers(0, 2**32)


def _B(sim):
    return selfcal.quadric_matrix(sim.P, sim.s_quadric)


def _relative_error(K, K_true):
    return float(np.max(np.abs(K - K_true)) / np.abs(K_true).max())


@settings(deadline=None)
@given(st.integers(3, 6), seeds)
# a 3-image draw whose pencil also holds the rank-1 quadric of the fixation point, split by
# rounding into real roots with a "definite" C of focal length ~0.05 px (not of rank 3)
@example(3, 5281)
def test_enforce_rank3_recovers_K_for_a_fixating_capture(n, seed):
    sim = selfcal.simulate(n, 3, seed, motion="fixating")
    with pytest.raises(ValueError, match="null space of dimension 2"):
        selfcal.calibrate_quadric(_B(sim))
    K = selfcal.calibrate_quadric(_B(sim), enforce_rank3=True)
    assert _relative_error(K, sim.K) <= 10 * K_TOL


@settings(deadline=None)
@given(st.integers(3, 6), seeds)
def test_enforce_rank3_changes_nothing_on_a_one_dimensional_null_space(n, seed):
    sim = selfcal.simulate(n, 4, seed)
    assert np.array_equal(
        selfcal.calibrate_quadric(_B(sim), enforce_rank3=True), selfcal.calibrate_quadric(_B(sim))
    )


def test_enforce_rank3_changes_nothing_on_noisy_scales():
    sim = selfcal.simulate(4, 50, 7)
    s = selfcal.perturb_scales(sim.s_quadric, 0.01, seed=7, experiment="rank3")
    B = selfcal.quadric_matrix(sim.P, s)
    K0, ok0 = selfcal.calibrate_quadric(B, return_valid=True)
    K1, ok1 = selfcal.calibrate_quadric(B, enforce_rank3=True, return_valid=True)
    assert np.array_equal(ok0, ok1) and np.array_equal(K0[ok0], K1[ok1])


def test_enforce_rank3_survives_noise_at_rounding_level_in_a_fixating_capture():
    sim = selfcal.simulate(5, 4, 11, motion="fixating")
    B = _B(sim)
    g = np.random.Generator(np.random.PCG64(11))
    noisy = B * (1 + 4 * EPS * g.standard_normal(B.shape))
    K = selfcal.calibrate_quadric(noisy, enforce_rank3=True)
    assert _relative_error(K, sim.K) <= 10 * K_TOL


@pytest.mark.parametrize(
    ("motion", "match"),
    [
        ("parallel_axes", "every member of it is singular"),
        ("planar", "every member of it is singular"),
        ("orbital", "null space of dimension 4"),
        ("pure_translation", "null space of dimension 6"),
    ],
)
def test_enforce_rank3_raises_at_critical_motions(motion, match):
    sim = selfcal.simulate(4, 2, 5, motion=motion)
    with pytest.raises(ValueError, match=match):
        selfcal.calibrate_quadric(_B(sim), enforce_rank3=True)


def test_enforce_rank3_control_half_turns_critical_with_three_images_only():
    three = selfcal.simulate(3, 2, 5, motion="half_turns")
    with pytest.raises(ValueError, match="every member of it is singular"):
        selfcal.calibrate_quadric(_B(three), enforce_rank3=True)
    four = selfcal.simulate(4, 2, 5, motion="half_turns")
    assert _relative_error(selfcal.calibrate_quadric(_B(four), enforce_rank3=True), four.K) <= K_TOL


def test_kruppa_rank_loss_names_the_null_space_dimension():
    sim = selfcal.simulate(4, 2, 5, motion="fixating")
    A = selfcal.kruppa_matrix(sim.F, sim.e, sim.s)
    with pytest.raises(ValueError, match="rank loss, a null space of dimension 2"):
        selfcal.calibrate_kruppa(A)


def test_rank3_candidates_of_a_pencil_with_two_solutions():
    swap = np.zeros((4, 4))
    swap[2, 3] = swap[3, 2] = 1
    found = rank3_candidates(np.eye(4), swap)  # roots lambda = +-1, C = I at both
    assert found.shape == (2, 10)
    assert all(abs(np.linalg.det(unvech(y))) <= 16 * EPS for y in found)


def test_rank3_candidates_of_a_pencil_with_one_solution():
    found = rank3_candidates(np.diag([1.0, 2.0, 3.0, 0.0]), np.diag([0.0, 0.0, 0.0, 1.0]))
    assert found.shape == (1, 10)
    assert np.allclose(
        np.abs(found[0]),
        np.abs(vech(np.diag([1.0, 2.0, 3.0, 0.0]))) / np.sqrt(14),
        rtol=0,
        atol=16 * EPS,
    )


def test_calibrate_quadric_two_solutions_raise():
    # B whose null space is spanned by vech(I) and vech(swap): two rank-3 members with C = I
    swap = np.zeros((4, 4))
    swap[2, 3] = swap[3, 2] = 1
    basis = np.stack([vech(np.eye(4)), vech(swap)], axis=1)
    q, _ = np.linalg.qr(np.concatenate([basis, np.eye(10)], axis=1))
    B = q[:, 2:].T  # rows orthogonal to the two null vectors: rank 8
    with pytest.raises(ValueError, match="found 2"):
        selfcal.calibrate_quadric(B, enforce_rank3=True)


def test_enforce_rank3_must_be_a_bool():
    sim = selfcal.simulate(3, 1, 0)
    with pytest.raises(TypeError, match="enforce_rank3: expected a bool"):
        selfcal.calibrate_quadric(_B(sim), enforce_rank3="yes")
