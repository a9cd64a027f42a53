"""The paper's simulation (selfcal._simulate; section 3.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import selfcal
from selfcal._io import dumps_json
from selfcal._random import trial_draws
from tests.strategies import EPS, intrinsics

#: Rodrigues' formula: R is orthonormal to ~10 eps (see selfcal._geometry.ORTHONORMALITY_TOL);
#: the angle read back from trace(R) = 1 + 2 cos(theta) loses accuracy near 0 and pi, where
#: d theta / d trace = -1 / (2 sin theta) is large: |error| <= ANGLE_FACTOR eps / sin(theta).
ANGLE_FACTOR = 16
#: A few rounded operations on one number (a norm of a normalised vector times a scale, or
#: 1 / (fx fy)^2): within a small multiple of eps, relative.
FEW_OPS_FACTOR = 8
#: A product of 3x3 matrices and vectors: each entry within gamma_9 ~ 9 eps of the exact value
#: times the same product in absolute values.
PRODUCT_FACTOR = 16


def test_simulate_defaults_are_the_papers_setting():
    sim = selfcal.simulate(3, 4, 1)
    assert np.array_equal(sim.K, selfcal.PAPER_K)
    assert selfcal.PAPER_K.tolist() == [[1200.0, 0.2, 512.0], [0.0, 1200.0, 384.0], [0.0, 0.0, 1.0]]
    assert (
        selfcal.PAPER_A.tolist() == [-0.0057, 0.002, -0.2374] and selfcal.PAPER_D == 0.04
    )  # "d = 0.2^2"
    assert np.array_equal(sim.H[3], np.append(selfcal.PAPER_A, selfcal.PAPER_D))
    assert sim.pairs == ((1, 2), (1, 3))
    assert sim.trials == 4 and sim.n_images == 3 and sim.seed == 1
    assert sim.settings["seed"] == 1 and sim.settings["K"] == selfcal.PAPER_K.tolist()
    dumps_json(sim.settings)  # JSON-serialisable


@given(st.integers(3, 6), st.integers(1, 5), st.integers(0, 2**32))
def test_simulate_fields_have_the_documented_shapes(n, trials, seed):
    sim = selfcal.simulate(n, trials, seed)
    m = n - 1
    assert sim.R.shape == (trials, m, 3, 3) and sim.t.shape == (trials, m, 3)
    assert sim.F.shape == (trials, m, 3, 3) and sim.e.shape == (trials, m, 3)
    assert sim.s.shape == (trials, m) and sim.P.shape == (trials, m, 3, 4)
    assert sim.s_quadric.shape == (trials, m) and np.all(sim.s_quadric == 1)
    assert sim.H.shape == (4, 4) and sim.Omega.shape == (4, 4)
    assert np.all(sim.s == 1 / (1200.0 * 1200.0) ** 2)


@given(st.integers(0, 2**32), st.floats(0.0, 3.0), st.floats(0.0, 3.0))
def test_angles_are_drawn_from_angle_range(seed, a, b):
    lo, hi = sorted((a, b))
    sim = selfcal.simulate(3, 20, seed, angle_range=(lo, hi))
    cos = np.clip((np.trace(sim.R, axis1=-2, axis2=-1) - 1) / 2, -1, 1)
    theta = np.arccos(cos)
    tolerance = ANGLE_FACTOR * EPS / np.maximum(np.sin(theta), math.sqrt(EPS))
    assert np.all(theta >= lo - tolerance) and np.all(theta <= hi + tolerance)


def test_translation_laws_and_scale():
    sphere = selfcal.simulate(3, 50, 3, translation_law="sphere", translation_scale=2.5)
    assert np.allclose(np.linalg.norm(sphere.t, axis=-1), 2.5, rtol=FEW_OPS_FACTOR * EPS, atol=0)
    gaussian = selfcal.simulate(3, 50, 3, translation_scale=2.5)
    unit = selfcal.simulate(3, 50, 3)
    assert np.array_equal(gaussian.t, 2.5 * unit.t)
    assert np.array_equal(gaussian.R, unit.R)


@given(intrinsics())
def test_simulate_takes_any_intrinsics(K):
    sim = selfcal.simulate(3, 2, 0, K=K)
    assert np.array_equal(sim.K, K)
    assert np.allclose(sim.s, 1 / (K[0, 0] * K[1, 1]) ** 2, rtol=FEW_OPS_FACTOR * EPS, atol=0)


def test_random_plane_draws_are_per_trial_and_never_zero():
    sim = selfcal.simulate(3, 200, 6, a="random", d="random")
    assert sim.H.shape == (200, 4, 4) and sim.Omega.shape == (200, 4, 4)
    assert np.all(sim.H[:, 3, 3] != 0) and np.any(sim.H[:, 3, 3] < 0) and np.any(sim.H[:, 3, 3] > 0)
    assert sim.settings["a"] == "random" and sim.settings["d"] == "random"
    assert len({tuple(row) for row in sim.H[:, 3, :3]}) == 200


def test_all_pairs_are_the_relative_motions():
    sim = selfcal.simulate(4, 3, 2, pairs="all")
    assert sim.pairs == ((1, 2), (1, 3), (1, 4), (2, 3), (2, 4), (3, 4))
    first = selfcal.simulate(4, 3, 2)
    assert np.array_equal(sim.F[:, :3], first.F) and np.array_equal(sim.e[:, :3], first.e)
    # pair (2, 3): camera 3 relative to camera 2
    R2, t2, R3, t3 = first.R[:, 0], first.t[:, 0], first.R[:, 1], first.t[:, 1]
    R23 = R3 @ np.swapaxes(R2, -1, -2)
    t23 = t3 - (R23 @ t2[..., None])[..., 0]
    expected = (selfcal.PAPER_K @ t23[..., None])[..., 0]
    t_size = np.abs(t3) + (np.abs(R23) @ np.abs(t2)[..., None])[..., 0]
    scale = (np.abs(selfcal.PAPER_K) @ t_size[..., None])[..., 0]
    assert np.all(np.abs(sim.e[:, 3] - expected) <= PRODUCT_FACTOR * EPS * scale)


def test_simulation_from_motion_accepts_per_trial_intrinsics():
    sim = selfcal.simulate(3, 2, 4)
    K = np.stack([selfcal.PAPER_K, 2 * selfcal.PAPER_K - np.diag([0, 0, 1.0])])
    per_trial = selfcal.simulation_from_motion(K, sim.R, sim.t)
    assert per_trial.K.shape == (2, 3, 3) and per_trial.H.shape == (2, 4, 4)
    assert np.array_equal(per_trial.F[0], sim.F[0])
    assert np.array_equal(per_trial.s[1], np.full(2, 1 / (2400.0 * 2400.0) ** 2))


# --- bad input -------------------------------------------------------------------------------


def test_fewer_than_three_images_are_rejected():
    with pytest.raises(ValueError, match=r"n_images: expected an integer >= 3 but got 2"):
        selfcal.simulate(2, 10, 0)
    R = np.broadcast_to(np.eye(3), (1, 1, 3, 3))
    with pytest.raises(
        ValueError,
        match=r"R: expected motions of at least 2 images besides image 1 \(n_images >= 3\) but got n_images = 2",
    ):
        selfcal.simulation_from_motion(selfcal.PAPER_K, R, np.ones((1, 1, 3)))


def test_fewer_than_one_trial_is_rejected():
    with pytest.raises(ValueError, match=r"trials: expected an integer >= 1 but got 0"):
        selfcal.simulate(3, 0, 0)
    with pytest.raises(ValueError, match=r"trials: expected an integer >= 1 but got 1\.5"):
        selfcal.simulate(3, 1.5, 0)


def test_bad_seed_and_first_trial_are_rejected():
    with pytest.raises(ValueError, match=r"seed: expected a non-negative integer but got -1"):
        selfcal.simulate(3, 1, -1)
    with pytest.raises(ValueError, match=r"seed: expected a non-negative integer but got '7'"):
        selfcal.simulate(3, 1, "7")
    with pytest.raises(ValueError, match=r"first_trial: expected an integer >= 0 but got -3"):
        selfcal.simulate(3, 1, 0, first_trial=-3)


def test_bad_motion_distributions_are_rejected():
    with pytest.raises(
        ValueError,
        match=r"angle_range: expected 0 <= low <= high \(radians\) but got \(2\.0, 1\.0\)",
    ):
        selfcal.simulate(3, 1, 0, angle_range=(2.0, 1.0))
    with pytest.raises(
        ValueError, match=r"translation_scale: expected a positive number but got 0\.0"
    ):
        selfcal.simulate(3, 1, 0, translation_scale=0.0)
    with pytest.raises(
        ValueError, match=r"translation_law: expected 'gaussian' or 'sphere' but got 'cube'"
    ):
        selfcal.simulate(3, 1, 0, translation_law="cube")
    with pytest.raises(ValueError, match=r"pairs: expected 'first' or 'all' but got 'some'"):
        selfcal.simulate(3, 1, 0, pairs="some")
    with pytest.raises(ValueError, match=r"a: expected an array or 'random' but got 'randm'"):
        selfcal.simulate(3, 1, 0, a="randm")


def test_bad_intrinsics_are_rejected():
    K = selfcal.PAPER_K.copy()
    K[2, 0] = 1.0
    with pytest.raises(
        ValueError,
        match=r"K: expected an upper-triangular intrinsic matrix but got \(K21, K31, K32\) = \(0\.0, 1\.0, 0\.0\)",
    ):
        selfcal.simulate(3, 1, 0, K=K)
    K = selfcal.PAPER_K.copy()
    K[2, 2] = 0.0
    with pytest.raises(ValueError, match=r"K: expected K33 != 0"):
        selfcal.simulate(3, 1, 0, K=K)
    with pytest.raises(
        ValueError, match=r"K: expected one \(3, 3\) intrinsic matrix but got shape \(2, 3, 3\)"
    ):
        selfcal.simulate(3, 1, 0, K=np.stack([selfcal.PAPER_K] * 2))
    with pytest.raises(
        ValueError, match=r"K: expected finite values but got nan at index \(0, 1\)"
    ):
        selfcal.simulate(3, 1, 0, K=[[1200.0, np.nan, 512], [0, 1200, 384], [0, 0, 1]])


def test_mismatched_motions_are_rejected():
    R = np.broadcast_to(np.eye(3), (1, 2, 3, 3))
    with pytest.raises(
        ValueError,
        match=r"t: expected shape \(1, 2, 3\) to match R of shape \(1, 2, 3, 3\) but got \(1, 3, 3\)",
    ):
        selfcal.simulation_from_motion(selfcal.PAPER_K, R, np.ones((1, 3, 3)))


def test_zero_translation_is_rejected():
    sim = selfcal.simulate(3, 2, 9)
    t = sim.t.copy()
    t[1, 0] = 0
    with pytest.raises(
        ValueError,
        match=r"t: expected a nonzero translation but got t = \(0, 0, 0\) at index \(1, 0\)",
    ):
        selfcal.simulation_from_motion(selfcal.PAPER_K, sim.R, t)


def test_two_images_with_the_same_pose_are_rejected_in_all_pairs():
    """pairs='all' with images 2 and 3 at the same pose: their relative translation is 0."""
    sim = selfcal.simulate(3, 1, 9)
    R = np.concatenate([sim.R[:, :1], sim.R[:, :1]], axis=1)
    t = np.concatenate([sim.t[:, :1], sim.t[:, :1]], axis=1)
    with pytest.raises(
        ValueError,
        match=r"t: expected distinct camera centres for every pair but images \(2, 3\) have the"
        r" same centre .* at index \(0, 2\)",
    ):
        selfcal.simulation_from_motion(selfcal.PAPER_K, R, t, pairs="all")
    # control: the paper's pairs (1, k) do not involve the pair (2, 3)
    assert selfcal.simulation_from_motion(selfcal.PAPER_K, R, t).F.shape == (1, 2, 3, 3)


def test_perturb_scales_rejects_bad_levels_and_laws():
    s = np.ones((2, 2))
    with pytest.raises(
        ValueError, match=r"level: expected a non-negative noise level but got -0\.1"
    ):
        selfcal.perturb_scales(s, -0.1, seed=0, experiment="x")
    with pytest.raises(ValueError, match=r"law: expected 'std' or 'variance' but got 'var'"):
        selfcal.perturb_scales(s, 0.1, seed=0, experiment="x", law="var")
    with pytest.raises(
        ValueError, match=r"s: expected shape \(\.\.\., m, m\) but got shape \(2,\)"
    ):
        selfcal.perturb_scales(np.ones(2), 0.1, seed=0, experiment="x")


def test_perturb_scales_laws():
    sim = selfcal.simulate(3, 2000, 12)
    std = selfcal.perturb_scales(sim.s, 0.25, seed=12, experiment="laws")
    variance = selfcal.perturb_scales(sim.s, 0.25, seed=12, experiment="laws", law="variance")
    z = np.stack(
        [trial_draws(12, "laws", "scale-noise", k, (), 0, 2000) for k in range(2)], axis=-1
    )
    assert np.array_equal(std, sim.s * (1 + 0.25 * z))
    assert np.array_equal(variance, sim.s * (1 + 0.5 * z))  # "variance" 0.25: sigma = 0.5
