"""The reduced camera system (selfcal/images/_schur.py) against the dense normal equations it
replaces: the damped and the Gauss-Newton step, the quadratic model, the square-root factor,
its singular values by SVD and by Lanczos, the K block of the inverse and the K rows of the
pseudo-inverse, with unseen observations and in chunks. The dense side is assembled from the
same blocks (:func:`selfcal.images._bundle.reprojection_jacobian`) and, for the blocks
themselves, the dense reference's own Jacobian (selfcal/images/_bundle_reference.py)."""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from selfcal._geometry import rotation_from_axis_angle
from selfcal._validation import EPS
from selfcal.beyond._scene import (
    OTHER_RIG,
    PAPER_RIG,
    RigConfig,
    pixels_with_noise,
    scene_from_config,
)
from selfcal.images import _bundle as ba
from selfcal.images import _bundle_reference as ref
from selfcal.images import _schur as sc
from selfcal.images import _schur_root as sr
from selfcal.testing._arc import arc_capture

SEED = 5
SIGMA = 0.5

#: The blocks against the dense reference's Jacobian: the same products in another order
#: (``[R X]_x`` as a cross product, ``G R`` as one product): a few eps of each entry's
#: magnitude, the largest entries ~ the Jacobian's max norm; 32 eps of the max (measured
#: <= 1.7 eps).
BLOCKS_REL_TOL = 32 * EPS

#: Two backward-stable solutions of one linear system (LU of the dense matrix; Cholesky of the
#: point blocks and LU of the reduced system) differ by ~ eps * kappa(A) relative to the step,
#: kappa from the dense matrix; the factor covers the few operations between them (measured
#: <= 0.85 eps kappa).
SOLVE_FACTOR = 8

#: The factor R_c against the reduced system: ``R_c^T R_c`` and ``S`` are two roundings of one
#: Gram matrix, ~ sqrt(rows) eps relative to ||S|| (rows ~ 2 n N ~ 500: ~22 eps); 64 eps
#: (measured <= 2.8 eps).
GRAM_REL_TOL = 64 * EPS

#: Singular values of the block factor against those of J (both backward stable: each
#: singular value within ~eps * sigma_max of the exact one, times a modest function of the
#: size): relative to sigma_max, 64 eps (measured <= 3.8 eps).
SINGULAR_REL_TOL = 64 * EPS

#: Covariance and Jacobian of the square-root factor against the dense pseudo-inverse of the
#: scaled J (SVD): both within ~ eps * kappa of the exact value relative, kappa the scaled
#: J's (450 .. 6400 here): the factor times eps kappa (measured <= 1.23 eps kappa).
INVERSE_FACTOR = 16


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@cache
def _fit(rig: RigConfig, trial: int) -> ba.BundleAdjustment:
    x = pixels_with_noise(scene_from_config(rig, 3, SEED), SIGMA, SEED)[trial]
    fit = ba.bundle_adjust(x, np.asarray(rig.K))
    assert fit.valid, fit.reason
    return fit


@cache
def _away(rig: RigConfig, trial: int) -> ba.BundleAdjustment:
    """The fit moved off its minimum (fx, fy by 1 %, the points by ~1 % of the scene): a
    gradient well above its rounding, for comparing steps."""
    fit = _fit(rig, trial)
    g = np.random.default_rng(trial)
    rec = fit.reconstruction
    moved = ba.MetricReconstruction(R=rec.R, t=rec.t, X=rec.X + 0.01 * g.normal(size=rec.X.shape))
    return dataclasses.replace(fit, params=fit.params * [1.01, 0.99, 1, 1, 1], reconstruction=moved)


def _x(rig: RigConfig, trial: int) -> np.ndarray:
    return pixels_with_noise(scene_from_config(rig, 3, SEED), SIGMA, SEED)[trial]


def _masked(rig: RigConfig, trial: int, share: float) -> np.ndarray:
    """The observations seen (n, N): each unseen with probability ``share``, every point still in
    two images."""
    fit = _fit(rig, trial)
    n, N = fit.reconstruction.R.shape[0], fit.reconstruction.X.shape[0]
    seen = np.random.default_rng(trial).random((n, N)) >= share
    seen[:, seen.sum(axis=0) < 2] = True
    return seen


def _blocks(fit: ba.BundleAdjustment, seen: np.ndarray, gauge: str = "fixed"):
    rec = fit.reconstruction
    return sc.jacobian_blocks(fit.params[None], rec.R[None], rec.t[None], rec.X[None], seen[None], gauge)


def _dense(fit: ba.BundleAdjustment, x: np.ndarray, seen: np.ndarray):
    """Scaled dense J, residuals, column norms."""
    J = ba.reprojection_jacobian(fit.params, fit.reconstruction, seen=seen)
    r = ba.reprojection_residuals(fit.params, fit.reconstruction, np.where(seen[..., None], x, np.nan))
    d = np.linalg.norm(J, axis=0)
    d = np.where(d > 0, d, 1.0)
    return J / d, r, d


def _system(fit: ba.BundleAdjustment, x: np.ndarray, seen: np.ndarray) -> sc.NormalSystem:
    n, N = seen.shape
    r = ba.reprojection_residuals(fit.params, fit.reconstruction, np.where(seen[..., None], x, np.nan))
    free = sc.free_slots(n, "fixed")
    return sc.normal_system(_blocks(fit, seen), r.reshape(1, n, N, 2), free, np.ones((1, N), dtype=bool))


CASES = [(OTHER_RIG, 0, 0.0), (PAPER_RIG, 1, 0.0), (OTHER_RIG, 2, 0.3), (PAPER_RIG, 0, 0.2)]
IDS = ["other-all", "paper-all", "other-masked", "paper-masked"]


@pytest.mark.parametrize("gauge", ["fixed", "free"])
@pytest.mark.parametrize("rig", [OTHER_RIG, PAPER_RIG], ids=["other", "paper"])
def test_the_blocks_are_the_dense_reference_jacobian(rig: RigConfig, gauge: str) -> None:
    fit = _fit(rig, 0)
    J = ba.reprojection_jacobian(fit.params, fit.reconstruction, gauge=gauge)
    dense = ref.dense_jacobian(fit.params, fit.reconstruction, gauge=gauge)
    assert J.shape == dense.shape
    assert np.max(np.abs(J - dense)) < BLOCKS_REL_TOL * np.max(np.abs(dense))


@pytest.mark.parametrize(("rig", "trial", "share"), CASES, ids=IDS)
@pytest.mark.parametrize("damping", [1e-3, 0.7, 0.0])
def test_the_schur_step_is_the_dense_step(rig: RigConfig, trial: int, share: float, damping: float) -> None:
    """``(H + lambda diag H) delta = -g`` solved densely and with the points eliminated; at
    lambda = 0 the Gauss-Newton step (:func:`newton_step`); the model ``g delta``, ``delta H delta``."""
    fit, x, seen = _away(rig, trial), _x(rig, trial), _masked(rig, trial, share)
    Js, r, _ = _dense(fit, x, seen)
    H, g = Js.T @ Js, Js.T @ r
    A = H + damping * np.diag(np.diag(H))
    dense = -np.linalg.solve(A, g)
    system = _system(fit, x, seen)
    if damping == 0.0:
        dc, dp = sc.newton_step(system)
    else:
        dc, dp = sc.schur_step(system, np.array([damping]))
    step = np.concatenate([dc[0], dp[0].reshape(-1)])
    tol = SOLVE_FACTOR * EPS * np.linalg.cond(A)
    assert _rel(step, dense) < tol, (_rel(step, dense), tol)
    linear, quad = sc.quadratic_form(system, dc, dp)
    assert abs(linear[0] - g @ step) <= tol * abs(g @ step)
    assert abs(quad[0] - step @ H @ step) <= tol * (step @ H @ step)


@pytest.mark.parametrize(("rig", "trial", "share"), CASES, ids=IDS)
def test_the_square_root_factor_is_that_of_the_jacobian(rig: RigConfig, trial: int, share: float) -> None:
    """``R_c^T R_c`` is the undamped reduced system, the block factor has J's singular values,
    and the K block of the inverse and the K rows of J^+ are the dense pseudo-inverse's."""
    fit, x, seen = _fit(rig, trial), _x(rig, trial), _masked(rig, trial, share)
    Js, _, d = _dense(fit, x, seen)
    system = _system(fit, x, seen)
    n = seen.shape[0]
    free = sc.free_slots(n, "fixed")
    blocks = _blocks(fit, seen)
    root = sr.square_root(blocks, free, system.dc, system.dp, seen[None])
    S, _, _ = sc._reduced(system, np.zeros(1))
    assert _rel(np.swapaxes(root.Rc, -1, -2) @ root.Rc, S) < GRAM_REL_TOL
    S_dense = np.linalg.svd(Js, compute_uv=False)
    largest, smallest = sr.singular_value_range(root, np.ones((1, seen.shape[1]), dtype=bool))
    assert abs(largest[0] - S_dense[0]) < SINGULAR_REL_TOL * S_dense[0]
    assert abs(smallest[0] - S_dense[-1]) < SINGULAR_REL_TOL * S_dense[0]
    kappa = S_dense[0] / S_dense[-1]
    U, Sv, Vt = np.linalg.svd(Js, full_matrices=False)
    VK = Vt.T[:5] / d[:5, None]
    cov_dense = (VK / Sv**2) @ VK.T
    jac_dense = VK @ (U / Sv).T
    cov, _ = sr.covariance_from_square_root(root.Rc, system.dc[:, :5])
    jac = sr.jacobian_from_square_root(blocks, free, root, seen[None])[0].reshape(5, -1)
    tol = INVERSE_FACTOR * EPS * kappa
    assert _rel(cov[0], cov_dense) < tol
    assert _rel(jac, jac_dense) < tol
    assert np.all(jac.reshape(5, n, -1, 2)[:, ~seen] == 0)


def test_the_chunks_do_not_change_the_factor(monkeypatch: pytest.MonkeyPatch) -> None:
    """The tall-skinny QR over chunks of points: the same ``R_c^T R_c`` with one point a chunk."""
    fit, x, seen = _fit(OTHER_RIG, 0), _x(OTHER_RIG, 0), _masked(OTHER_RIG, 0, 0.3)
    system = _system(fit, x, seen)
    free = sc.free_slots(seen.shape[0], "fixed")
    blocks = _blocks(fit, seen)
    whole = sr.square_root(blocks, free, system.dc, system.dp, seen[None])
    monkeypatch.setattr(sr, "CHUNK_ELEMENTS", 1)
    chunked = sr.square_root(blocks, free, system.dc, system.dp, seen[None])
    gram = np.swapaxes(whole.Rc, -1, -2) @ whole.Rc
    assert _rel(np.swapaxes(chunked.Rc, -1, -2) @ chunked.Rc, gram) < GRAM_REL_TOL
    assert np.array_equal(chunked.Tp, whole.Tp)


def test_lanczos_gives_the_singular_values_of_the_dense_factor(monkeypatch: pytest.MonkeyPatch) -> None:
    """Above :data:`DENSE_CONDITION_PARAMS` columns the extreme singular values come from
    Lanczos iterations: against the SVD of the same factor formed densely, to the Lanczos
    tolerance plus the dense SVD's rounding (:data:`SINGULAR_REL_TOL` of the largest)."""
    capture = arc_capture(6, 150, seed=2, visibility=0.8)
    fit = ba.bundle_adjust(capture.x, capture.K_start, start=capture.start)
    assert fit.valid, fit.reason
    seen = fit.observations()
    N = seen.shape[1]
    x = np.nan_to_num(capture.x)
    system = _system(fit, x, seen)
    free = sc.free_slots(seen.shape[0], "fixed")
    root = sr.square_root(_blocks(fit, seen), free, system.dc, system.dp, seen[None])
    kept = np.ones((1, N), dtype=bool)
    (largest,), (smallest,) = sr.singular_value_range(root, kept)
    monkeypatch.setattr(sr, "DENSE_CONDITION_PARAMS", 0)
    (big,), (small,) = sr.singular_value_range(root, kept)
    assert abs(big - largest) <= (sr.LANCZOS_RTOL + SINGULAR_REL_TOL) * largest
    assert abs(small - smallest) <= sr.LANCZOS_RTOL * smallest + SINGULAR_REL_TOL * largest


@settings(max_examples=20, deadline=None)
@given(st.floats(-np.pi, np.pi), st.integers(0, 2**32 - 1))
def test_rotation_vectors_are_rodrigues(angle: float, seed: int) -> None:
    axis = np.random.default_rng(seed).normal(size=3)
    axis /= np.linalg.norm(axis)
    got = sc.rotations_from_vectors(np.stack([angle * axis, np.zeros(3)]))
    assert np.array_equal(got[1], np.eye(3))
    if angle != 0:
        sign = np.sign(angle)
        want = rotation_from_axis_angle(sign * axis, abs(angle))
        assert np.max(np.abs(got[0] - want)) < 16 * EPS


def test_the_gauge_slots() -> None:
    """The fixed gauge leaves out camera 1's six slots and camera 2's sixth: 7 fewer columns."""
    for n in (2, 3, 5):
        fixed, free = sc.free_slots(n, "fixed"), sc.free_slots(n, "free")
        assert free.size - fixed.size == ba.GAUGE_DIMENSION
        assert [k for k, _, _ in sc.camera_columns(n, fixed)] == list(range(1, n))
        cols = np.concatenate([c for _, _, c in sc.camera_columns(n, fixed)])
        assert np.array_equal(np.sort(cols), np.arange(5, fixed.size))
    with pytest.raises(ValueError, match="gauge"):
        sc.free_slots(3, "similarity")


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 300), st.lists(st.integers(0, 299), max_size=12), st.integers(0, 2**32 - 1))
def test_singular_point_blocks_take_the_pseudo_inverse(blocks: int, singular: list[int], seed: int) -> None:
    """Point blocks V_j, some of rank 2 among many: every factor is the one the block gets on
    its own (Cholesky's C^-T, bit for bit, or the pseudo-inverse's square root where it has no
    Cholesky factor), however many blocks fail in the stack."""
    rng = np.random.default_rng(seed)
    G = rng.normal(size=(blocks, 3, 3))
    V = G @ np.swapaxes(G, -1, -2)
    rank2 = sorted({j for j in singular if j < blocks})
    for j in rank2:  # an exactly singular block (a zero third row and column): no Cholesky factor
        a, b = rng.uniform(0.5, 2.0, size=2)
        c = rng.uniform(-0.5, 0.5) * np.sqrt(a * b)
        V[j] = [[a, c, 0.0], [c, b, 0.0], [0.0, 0.0, 0.0]]
    F = sc._inverse_factors(V.reshape(1, blocks, 3, 3)).reshape(blocks, 3, 3)
    failed = 0
    for j in range(blocks):
        try:
            want = np.linalg.inv(np.linalg.cholesky(V[j])).T
        except np.linalg.LinAlgError:
            failed += 1
            pinv = np.linalg.pinv(V[j], hermitian=True)
            # both roundings of the 2 x 2 inverse: eps times its condition number
            tol = 64 * EPS * np.linalg.cond(V[j][:2, :2]) * np.linalg.norm(pinv)
            assert np.linalg.norm(F[j] @ F[j].T - pinv) <= tol
            continue
        assert np.array_equal(F[j], want)
    assert failed == len(rank2)
