"""First-order propagation through the image-based routes (selfcal/images/_covariance.py and
the step tangents of selfcal/images/_tangents.py): every step's tangent against central
differences, the whole chain against central differences of the route's estimate, and what
the covariance is (and is not) invariant to."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from selfcal._simulate import image_pairs
from selfcal._validation import EPS
from selfcal.beyond._scene import OTHER_RIG, pixels_with_noise, scene_from_config
from selfcal.images import _covariance as cv
from selfcal.images import _tangents as tg
from selfcal.images._quadric import rank3_dual_quadric
from selfcal.images._reconstruct import canonicalize, normalizing_intrinsics, resect, triangulate
from selfcal.images._twoview import (
    _hartley_transform,
    epipole_from_fundamental,
    fundamental_from_points,
)

#: Central differences with step h of a smooth step: truncation ~h^2 |f'''| / 6, rounding
#: ~eps |f| / h. The steps are O(1)-scaled (unit vectors, normalised coordinates), so h = 1e-6
#: balances them near 1e-10 relative; 1e-6 relative leaves four orders for the curvature and
#: the conditioning of the null vectors (gaps down to ~1e-2 here).
STEP_FD_REL_TOL = 1e-6
STEP_H = 1e-6

#: The whole chain in pixels: h = 1e-3 px on coordinates of ~500 px (relative step 2e-6). The
#: route's solution is converged to its rounding floor (~eps kappa, ~1e-12), which enters a
#: difference quotient as ~1e-12 / h = 1e-9 relative to a derivative of order 1; the curvature
#: of the chain (null vectors with gaps ~1e-3 in the reconstruction) gives ~h^2 / gap^2 ~ 1e-6.
#: 1e-5 relative covers both; a wrong term in any step errs by >1e-2 (measured).
CHAIN_FD_REL_TOL = 1e-5
CHAIN_H = 1e-3

#: Invariance of the covariance under rescaling the cameras or moving them to another
#: projective frame: the scale-free equations and the linear step's own frame absorb both
#: exactly, so only rounding differs: ~kappa eps with kappa (the conditioning of the chain)
#: ~1e4 here (measured 1e-14); 1e-9 relative.
GAUGE_REL_TOL = 1e-9
assert GAUGE_REL_TOL > 1e4 * EPS

#: The covariance moves by more than this (relative, max entry) when the image normalisation
#: changes (measured: 9 % for Kruppa, 67 % for the quadric): row normalisation and the
#: residual's Frobenius angle weight the equations by the image coordinates.
FRAME_EFFECT = 0.05


def _central(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, dx: np.ndarray, h: float) -> np.ndarray:
    return (f(x + h * dx) - f(x - h * dx)) / (2 * h)


def _central_many(
    f: Callable[..., np.ndarray], xs: tuple[np.ndarray, ...], dxs: tuple[np.ndarray, ...], h: float
) -> np.ndarray:
    plus = f(*(x + h * d for x, d in zip(xs, dxs, strict=True)))
    minus = f(*(x - h * d for x, d in zip(xs, dxs, strict=True)))
    return (plus - minus) / (2 * h)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _aligned(f: Callable[[np.ndarray], np.ndarray], ref: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """f with the sign of a projective object fixed to that of ``ref``."""
    def g(x: np.ndarray) -> np.ndarray:
        y = f(x)
        return y * np.sign(np.sum(y * ref))
    return g


seeds = st.integers(0, 2**32 - 1)


@settings(max_examples=10)
@given(seeds, st.integers(4, 30), st.integers(3, 10))
def test_null_vector_tangent_matches_central_differences(seed: int, rows: int, cols: int) -> None:
    rng = np.random.default_rng(seed)
    cols = min(cols, rows)
    M, dM = rng.normal(size=(rows, cols)), rng.normal(size=(rows, cols))
    v, dv, sv = tg.null_vector_tangent(M, dM[..., None])
    if sv[-2] - sv[-1] < 1e-2 * sv[0]:
        return  # a nearly repeated smallest singular value: the vector is ill-determined
    fd = _central(_aligned(lambda A: np.linalg.svd(A)[2][-1], v), M, dM, STEP_H)
    assert _rel(dv[:, 0], fd) < STEP_FD_REL_TOL * sv[0] / (sv[-2] - sv[-1])


@settings(max_examples=10)
@given(seeds)
def test_hartley_tangent_matches_central_differences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x, dx = rng.normal(size=(20, 2)), rng.normal(size=(20, 2))
    _, dT = tg._hartley_tangent(x, dx[..., None])
    assert _rel(dT[..., 0], _central(_hartley_transform, x, dx, STEP_H)) < STEP_FD_REL_TOL


@cache
def _scene_points(sigma: float, trial: int = 0) -> np.ndarray:
    scene = scene_from_config(OTHER_RIG, 2, 3)
    return pixels_with_noise(scene, sigma, 3)[trial]


def _normalised(x: np.ndarray) -> np.ndarray:
    K_N = normalizing_intrinsics(OTHER_RIG.width, OTHER_RIG.height)
    return (np.concatenate([x, np.ones(x.shape[:-1] + (1,))], -1) @ np.linalg.inv(K_N).T)[..., :2]


@pytest.mark.parametrize("sigma", [0.0, 0.5])
def test_fundamental_and_epipole_tangents_match_central_differences(sigma: float) -> None:
    xn = _normalised(_scene_points(sigma))
    dx = np.random.default_rng(1).normal(size=xn[:2].shape)
    F, dF = tg.fundamental_tangent(xn[0], dx[0][..., None], xn[1], dx[1][..., None])
    assert np.allclose(np.abs(F), np.abs(fundamental_from_points(xn[0], xn[1])), atol=1e-14)
    fd = _central(_aligned(lambda y: fundamental_from_points(y[0], y[1]), F), xn[:2], dx, STEP_H)
    assert _rel(dF[..., 0], fd) < STEP_FD_REL_TOL
    e, de = tg.epipole_tangent(F, dF)
    fd_e = _central(lambda y: epipole_from_fundamental(fundamental_from_points(y[0], y[1])), xn[:2], dx, STEP_H)
    assert _rel(de[..., 0], fd_e) < STEP_FD_REL_TOL


def test_triangulation_resection_canonicalisation_tangents_match_central_differences() -> None:
    xn = _normalised(_scene_points(0.5))
    rng = np.random.default_rng(2)
    F = fundamental_from_points(xn[0], xn[1])
    from selfcal.images._reconstruct import canonical_cameras_from_fundamental

    P1, P2 = canonical_cameras_from_fundamental(F)
    P = np.stack([P1, P2])
    dP, dx = rng.normal(size=P.shape), rng.normal(size=xn[:2].shape)
    X, dX = tg._triangulate_tangent(P, dP[..., None], xn[:2], dx[..., None])
    fd = _central_many(lambda p, y: _aligned_rows(triangulate(p, y), X), (P, xn[:2]), (dP, dx), STEP_H)
    assert _rel(dX[..., 0], fd) < STEP_FD_REL_TOL
    dX2, dx2 = rng.normal(size=X.shape), rng.normal(size=xn[2].shape)
    Pk, dPk = tg._resect_tangent(X, dX2[..., None], xn[2], dx2[..., None])
    def resected(Xm: np.ndarray, y: np.ndarray) -> np.ndarray:
        out = resect(Xm, y)
        return out * np.sign(np.sum(out * Pk))

    fd = _central_many(resected, (X, xn[2]), (dX2, dx2), STEP_H)
    assert _rel(dPk[..., 0], fd) < STEP_FD_REL_TOL
    cams = np.stack([Pk, P2 / np.linalg.norm(P2), Pk[::-1, ::-1]])
    dcams = rng.normal(size=cams.shape)
    out, dout = tg._canonicalize_tangent(cams, dcams[..., None])
    assert np.allclose(out, canonicalize(cams), atol=1e-13)
    assert _rel(dout[..., 0], _central(canonicalize, cams, dcams, STEP_H)) < STEP_FD_REL_TOL


def _aligned_rows(X: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return X * np.sign(np.sum(X * ref, axis=-1, keepdims=True))


def _solved(method: str, point: tuple[np.ndarray, ...]) -> np.ndarray:
    """The solution of the scale-free equations (unit norm, normalised coordinates) for the
    Kruppa pairs' (F, e) or the cameras 2..n, by the route's own solver."""
    from selfcal._matrices import kruppa_blocks, quadric_blocks
    from selfcal._vech import vech
    from selfcal.images._linear import FOCAL_PRIORS
    from selfcal.images._quadric import quadric_starts
    from selfcal.images._scales import fit_scale_free

    if method == "kruppa":
        L, R = kruppa_blocks(*point)
        starts = np.stack([vech(np.diag([f * f, f * f, 1.0])) for f in FOCAL_PRIORS])[None]
    else:
        Pk = point[0]
        L, R = quadric_blocks(Pk)
        starts = quadric_starts(np.concatenate([np.eye(3, 4)[None], Pk])[None])[0]
    v = fit_scale_free(L[None], R[None], starts).v[0]
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("method", ["kruppa", "quadric"])
def test_the_scale_free_solutions_tangent_matches_central_differences(method: str) -> None:
    """The implicit derivative of the minimiser of sum_k sin^2 angle(L_k v, R_k v), against
    central differences of the minimiser itself (re-solved), on noisy data (a nonzero
    residual, where the Hessian's second-order terms count)."""
    from selfcal._matrices import kruppa_blocks, quadric_blocks
    from selfcal.images._reconstruct import projective_reconstruction

    x = _scene_points(0.5)
    K_N = normalizing_intrinsics(OTHER_RIG.width, OTHER_RIG.height)
    rng = np.random.default_rng(3)
    xn = _normalised(x)
    if method == "kruppa":
        pairs = image_pairs(5, "all")
        F = fundamental_from_points(xn[[p[0] - 1 for p in pairs]], xn[[p[1] - 1 for p in pairs]])
        e = epipole_from_fundamental(F)
        point: tuple[np.ndarray, ...] = (F / np.linalg.norm(F, axis=(-2, -1), keepdims=True), e)
        dF, de = rng.normal(size=F.shape), rng.normal(size=e.shape)
        direction: tuple[np.ndarray, ...] = (dF, de)
        L, R, dL, dR = cv._kruppa_blocks_tangent(point[0], dF[..., None], e, de[..., None])
    else:
        P_N, _, _ = projective_reconstruction(fundamental_from_points(x[0], x[1]), x, K_N)
        point = (P_N[1:],)
        dP = rng.normal(size=P_N[1:].shape)
        direction = (dP,)
        L, R, dR = cv._quadric_blocks_tangent(P_N[1:], dP[..., None])
        dL = None
        _ = quadric_blocks
    _ = kruppa_blocks
    v = _solved(method, point)
    dv = cv.stationary_tangent(v, L, R, dL, dR)[:, 0]
    def solved(*z: np.ndarray) -> np.ndarray:
        u = _solved(method, z)
        return u * np.sign(u @ v)

    fd = _central_many(solved, point, direction, STEP_H)
    # the solution is known up to scale: compare the components orthogonal to v
    project = np.eye(v.size) - np.outer(v, v)
    assert _rel(project @ dv, project @ fd) < STEP_FD_REL_TOL


def test_a_family_of_solutions_has_no_derivative() -> None:
    """Control of the implicit derivative: on a fixating capture the scale-free Kruppa
    equations have a family of solutions (critical for Kruppa with unknown scales, Sturm 2000),
    the Hessian is singular and the chain refuses to differentiate."""
    from selfcal._matrices import kruppa_blocks
    from selfcal._simulate import simulate

    sim = simulate(3, 1, 2, motion="fixating", pairs="all")
    # in the coordinates of K (C = I there), as the route solves them
    F = sim.K.T @ sim.F[0] @ sim.K
    e = sim.e[0] @ np.linalg.inv(sim.K).T
    F = F / np.linalg.norm(F, axis=(-2, -1), keepdims=True)
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    L, R = kruppa_blocks(F, e)
    from selfcal._vech import vech

    v = vech(np.eye(3))
    v = v / np.linalg.norm(v)
    _, _, dL, dR = cv._kruppa_blocks_tangent(F, np.ones(F.shape + (1,)), e, np.ones(e.shape + (1,)))
    with pytest.raises(ValueError, match="family of solutions"):
        cv.stationary_tangent(v, L, R, dL, dR)


def test_rank3_and_parameter_tangents_match_central_differences() -> None:
    rng = np.random.default_rng(4)
    A = rng.normal(size=(4, 3))
    Omega = A @ A.T + 1e-3 * np.diag([1.0, -1, 2, 1])
    dOmega = rng.normal(size=(4, 4))
    dOmega = dOmega + dOmega.T
    O3, dO3 = cv._rank3_tangent(Omega, dOmega[..., None])
    assert _rel(dO3[..., 0], _central(lambda Om: rank3_dual_quadric(Om)[0], Omega, dOmega, STEP_H)) < STEP_FD_REL_TOL
    K = np.array([[800.0, 2.0, 330], [0, 780, 230], [0, 0, 1]])
    C = 3.0 * K @ K.T
    dC = rng.normal(size=(3, 3)) * 1e3
    dC = dC + dC.T
    theta, dtheta = cv._parameters_tangent(C, dC[..., None])
    from selfcal._calibrate import intrinsics_from_conic

    def params(Cm: np.ndarray) -> np.ndarray:
        Km = intrinsics_from_conic(Cm)[0]
        return np.array([Km[0, 0], Km[1, 1], Km[0, 1], Km[0, 2], Km[1, 2]])

    assert np.allclose(theta, params(C), rtol=1e-14)
    assert _rel(dtheta[:, 0], _central(params, C, dC, STEP_H)) < STEP_FD_REL_TOL


@pytest.mark.parametrize(
    ("method", "normalized"),
    [("kruppa", True), ("quadric", True), ("quadric", False), ("quadric_rank3", True)],
)
def test_chain_jacobian_matches_central_differences(method: str, normalized: bool) -> None:
    """The whole chain, image points -> theta at the polished fixed point, on a few columns."""
    x = _scene_points(0.5)
    K_N = normalizing_intrinsics(OTHER_RIG.width, OTHER_RIG.height)
    pairs = image_pairs(5, "all")
    base = cv.parameters_jacobian(x, method, K_N, normalized=normalized, pairs=pairs)
    rng = np.random.default_rng(5)
    direction = rng.normal(size=x.shape)

    def theta(y: np.ndarray) -> np.ndarray:
        return cv.parameters_jacobian(y, method, K_N, normalized=normalized, pairs=pairs).theta

    fd = _central(theta, x, direction, CHAIN_H)
    assert _rel(base.jacobian @ direction.reshape(-1), fd) < CHAIN_FD_REL_TOL


def _covariance(**kw: object) -> np.ndarray:
    x = _scene_points(0.0)
    K_N = kw.pop("K_N", normalizing_intrinsics(OTHER_RIG.width, OTHER_RIG.height))
    method = kw.pop("method", "quadric")
    J = cv.parameters_jacobian(x, method, K_N, normalized=True, pairs=image_pairs(5, "all"), **kw).jacobian  # type: ignore[arg-type]
    return J @ J.T


def test_covariance_is_invariant_to_rescaling_the_reconstruction() -> None:
    base = _covariance()
    scaled = _covariance(camera_scales=np.array([2.0, 0.1, 5.0, 3.0]))
    assert _rel(scaled, base) < GAUGE_REL_TOL


def test_the_quadric_route_does_not_depend_on_the_reconstructions_frame() -> None:
    """The scale-free equations do not depend on the projective frame, and the linear step
    runs in the frame its own solution defines (the plane at infinity at (0, 0, 0, 1), the
    fourth coordinate balanced): moving the reconstruction to another frame (the same
    geometry) leaves K's covariance unchanged to rounding."""
    base = _covariance()
    for row in ([0.3, -0.2, 0.5, 2.0], [3.0, -2.0, 5.0, 0.1]):
        H = np.eye(4)
        H[3] = row
        assert _rel(_covariance(frame=H), base) < GAUGE_REL_TOL


def test_the_image_normalisation_changes_the_linear_steps_covariance() -> None:
    """The linear steps are not intrinsic estimators: Pollefeys' normalisation of the image
    weights the equations (row normalisation, the Frobenius angle of the residual), so another
    image size changes the first-order covariance of K by tens of percent (measured 9 % for
    Kruppa, 67 % for the quadric), while K itself is unchanged at zero noise. Control: the
    projective frame and the camera scales (tests above) leave it unchanged to rounding."""
    for method in ("kruppa", "quadric"):
        base = _covariance(method=method)
        other = _covariance(method=method, K_N=normalizing_intrinsics(1280, 960))
        assert _rel(other, base) > FRAME_EFFECT
