"""First-order propagation of pixel noise through the image-based self-calibration routes.

The linear routes of :mod:`selfcal.images._linear` are smooth maps from the image points ``x``
(n images of N points) to ``theta = (fx, fy, skew, u0, v0)``. Their Jacobian ``J = d theta / d x``
gives the first-order covariance ``sigma^2 J J^T`` of theta for isotropic, independent pixel
noise of standard deviation ``sigma`` (Hartley and Zisserman, sec. 5.2, "forward propagation of
covariance"; Förstner and Wrobel, ch. 2; Kanatani, "Statistical Optimization for Geometric
Computation", ch. 3).

``J`` is propagated forward, one tangent per pixel coordinate (arrays carry the directions on a
trailing axis ``D = 2 n N``), through every step of the chain (the two-view and reconstruction
steps in :mod:`selfcal.images._tangents`, the linear steps here):

* Hartley's normalising similarity, the eight-point design matrix and its null vector, the
  rank-2 projection of F (:mod:`selfcal.images._twoview`), the epipoles;
* the projective reconstruction: canonical cameras, DLT triangulation and resection (with the
  projective normalisation of the points, whose derivative is taken in the symmetric gauge
  ``dN = N E``, ``E = E^T``, which leaves the resected camera unchanged), the refinement rounds,
  the frame of camera 1 (:mod:`selfcal.images._reconstruct`);
* the coefficient blocks of A(s), B(s') (derivative kernels generated from SymPy,
  :mod:`selfcal._generated.jacobians`), the row normalisation, the scales;
* the scale / null-vector alternation at its fixed point ``v = Phi(v, data)``, differentiated
  implicitly: ``dv = (I - Phi_v)^-1 Phi_data``;
* the rank-3 projection of Omega* (first-order eigenvalue perturbation; ``"quadric_rank3"``
  takes the final B(s')'s null vector itself, as :func:`selfcal.calibrate_quadric` with
  ``enforce_rank3=True`` does where that null space is one-dimensional) and K from C (the
  inverse of the generated ``d vech(K K^T) / d theta``).

Every SVD null vector is differentiated as the eigenvector of ``M^T M`` with the smallest
eigenvalue: ``dv = -sum_{j != n} v_j (v_j^T dG v) / (lambda_j - lambda_n)``, ``dG = dM^T M +
M^T dM``; at a consistent system (``M v = 0``) this is ``dv = -M^+ dM v`` on the unit sphere.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._generated.jacobians import (
    conic_jacobian_from_intrinsics,
    kruppa_block_jacobian,
    quadric_block_jacobian,
)
from selfcal._geometry import homogeneous
from selfcal._matrices import kruppa_blocks, kruppa_matrix, quadric_blocks, quadric_matrix
from selfcal._validation import EPS
from selfcal._vech import unvech, vech
from selfcal.images._linear import (
    ALTERNATION_TOL,
    kruppa_linear,
    quadric_linear,
    rank3_dual_quadric,
)
from selfcal.images._tangents import (
    _rows_unit_tangent,
    _unit_tangent,
    epipole_tangent,
    fundamental_tangent,
    null_vector_tangent,
    reconstruction_tangent,
)

__all__ = [
    "ChainTangents",
    "FIXED_POINT_MAX_ITER",
    "FIXED_POINT_TOL",
    "NULLITY_TOL",
    "fixed_point_kruppa",
    "fixed_point_quadric",
    "null_vector_tangent",
    "parameters_jacobian",
]

#: A second singular value below ``NULLITY_TOL`` times the largest makes the null space of the
#: final A(s) or B(s') at least two-dimensional (a critical configuration: K is not determined,
#: and the first-order covariance is unbounded). The singular values of the row-normalised
#: matrices are computed to ~kappa(F, P) * eps with kappa of the epipolar geometry and the
#: reconstruction up to ~1e5 on the study's rigs; sqrt(eps) ~ 1.5e-8 stays above that floor.
NULLITY_TOL = float(np.sqrt(EPS))

#: Newton steps that polish the route's stopped alternation to its fixed point before it is
#: differentiated (the route stops at a thousandth of the statistical uncertainty; the implicit
#: derivative is that of the exact fixed point). Newton converges quadratically from there in
#: 2-5 steps (measured); 50 steps without settling mean there is no fixed point nearby.
FIXED_POINT_MAX_ITER = 50

#: The polishing stops when the null vector moves by less than this times the effective
#: condition number ``sigma_1 / sigma_(c-1)`` of the matrix: the rounding floor of its SVD
#: null vector (as :data:`selfcal.images._linear.ALTERNATION_TOL`).
FIXED_POINT_TOL = ALTERNATION_TOL


# ----------------------------------------------------------------------------- linear steps


def _kruppa_map(
    v: NDArray[np.float64], F: NDArray[np.float64], e: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One round of the Kruppa alternation: scales at v, then the null vector (sign of v)."""
    L, R = kruppa_blocks(F, e)
    Lv, Rv = L @ v, R @ v
    s = np.sum(Lv * Rv, -1) / np.sum(Rv * Rv, -1)
    A = kruppa_matrix(F, e, s)
    A = A / np.linalg.norm(A, axis=-1, keepdims=True)
    _, sv, Vt = np.linalg.svd(A, full_matrices=False)
    w = Vt[-1]
    return w * np.sign(w @ v), sv[0] / sv[-2]


def _quadric_map(
    v: NDArray[np.float64], Pk: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    Lb, R = quadric_blocks(Pk)
    Lv, Rv = Lb @ v, R @ v
    s = np.sum(Lv * Rv, -1) / np.sum(Rv * Rv, -1)
    B = quadric_matrix(Pk, s)
    B = B / np.linalg.norm(B, axis=-1, keepdims=True)
    _, sv, Vt = np.linalg.svd(B, full_matrices=False)
    w = Vt[-1]
    return w * np.sign(w @ v), sv[0] / sv[-2]


def _polish(step: Any, v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Newton's method on ``v = Phi(v)``: ``v <- v + (I - Phi_v)^-1 (Phi(v) - v)``, unit norm.

    ``step(v)`` returns ``(Phi(v), Phi_v, kappa)``; the route's own plain iteration converges
    linearly (slowly near critical motions), Newton's quadratically from its stopped iterate.
    """
    change = np.inf
    for _ in range(FIXED_POINT_MAX_ITER):
        w, dphi, kappa = step(v)
        change = float(np.max(np.abs(w - v)))
        if change <= FIXED_POINT_TOL * kappa:
            return w
        v = v + np.linalg.solve(np.eye(v.size) - dphi, w - v)
        v = v / np.linalg.norm(v)
    raise ValueError(
        f"images: the scale / null-vector alternation has no fixed point near the route's"
        f" estimate ({FIXED_POINT_MAX_ITER} Newton steps, last change {change:.1e}): there is"
        " nothing to differentiate"
    )


def fixed_point_kruppa(v: NDArray[np.float64], F: NDArray[np.float64], e: NDArray[np.float64]) -> NDArray[np.float64]:
    """The fixed point of the Kruppa alternation (unit F, e of one trial) reached from v."""
    m = F.shape[0]

    def step(u: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        w, dw, sv = _kruppa_map_tangent(F, np.zeros((m, 3, 3, 6)), e, np.zeros((m, 3, 6)), u, np.eye(6))
        return w, dw, float(sv[0] / sv[-2])

    return _polish(step, v)


def fixed_point_quadric(v: NDArray[np.float64], Pk: NDArray[np.float64]) -> NDArray[np.float64]:
    """The fixed point of the quadric alternation (cameras 2..n of one trial) reached from v."""
    m = Pk.shape[0]

    def step(u: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        w, dw, sv = _quadric_map_tangent(Pk, np.zeros((m, 3, 4, 10)), u, np.eye(10))
        return w, dw, float(sv[0] / sv[-2])

    return _polish(step, v)


def _check_nullity(sv: NDArray[np.float64], side: str) -> None:
    if sv[-2] <= NULLITY_TOL * sv[0]:
        raise ValueError(
            f"images: expected a motion that determines K but the {side} matrix has a null space"
            f" of dimension >= 2 (second-smallest singular value {sv[-2] / sv[0]:.1e} of the"
            " largest): a critical configuration"
        )


def _scales_tangent(
    Lv: NDArray[np.float64], Rv: NDArray[np.float64], dLv: NDArray[np.float64], dRv: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The least-squares scales ``s = (Lv . Rv) / (Rv . Rv)`` of every block (m,)
    (:func:`selfcal.images._linear` ``_scales``) and their tangents (m, D)."""
    RR = np.sum(Rv * Rv, -1)
    s = np.sum(Lv * Rv, -1) / RR
    ds = (
        np.einsum("kiD,ki->kD", dLv, Rv) + np.einsum("ki,kiD->kD", Lv, dRv)
        - 2 * s[:, None] * np.einsum("ki,kiD->kD", Rv, dRv)
    ) / RR[:, None]
    return s, ds


def _kruppa_map_tangent(
    F: NDArray[np.float64], dF: NDArray[np.float64], e: NDArray[np.float64], de: NDArray[np.float64],
    v: NDArray[np.float64], dv: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """One round of the Kruppa alternation ``w = Phi(v, F, e)`` (the sign of v) and its tangent,
    from the tangents of F (m, 3, 3, D), e (m, 3, D) and v (6, D); also the singular values."""
    m = F.shape[0]
    L, R = kruppa_blocks(F, e)
    JL = kruppa_block_jacobian(F, e, np.zeros(m)).reshape(m, 6, 6, 13)
    JR = -kruppa_block_jacobian(F, e, np.ones(m)).reshape(m, 6, 6, 13)[..., 9:12]
    dL = np.einsum("kijp,kpD->kijD", JL[..., :9], dF.reshape(m, 9, -1))
    dR = np.einsum("kijp,kpD->kijD", JR, de)
    Lv, Rv = L @ v, R @ v
    dLv = np.einsum("kijD,j->kiD", dL, v) + np.einsum("kij,jD->kiD", L, dv)
    dRv = np.einsum("kijD,j->kiD", dR, v) + np.einsum("kij,jD->kiD", R, dv)
    s, ds = _scales_tangent(Lv, Rv, dLv, dRv)
    blocks = L - s[:, None, None] * R
    dblocks = dL - s[:, None, None, None] * dR - ds[:, None, None, :] * R[..., None]
    A, dA = _rows_unit_tangent(blocks.reshape(6 * m, 6), dblocks.reshape(6 * m, 6, -1))
    w, dw, sv = null_vector_tangent(A, dA)
    sign = np.sign(w @ v)
    return w * sign, dw * sign, sv


def _kruppa_fixed_point_tangent(
    F: NDArray[np.float64], dF: NDArray[np.float64], e: NDArray[np.float64], de: NDArray[np.float64],
    v: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tangent of the Kruppa fixed point v (6,) from F (m, 3, 3), e (m, 3) and their tangents."""
    m, D = F.shape[0], dF.shape[-1]
    # directions: the data's D, then the six of v (implicit differentiation of v = Phi(v, data))
    dFa = np.concatenate([dF, np.zeros((m, 3, 3, 6))], axis=-1)
    dea = np.concatenate([de, np.zeros((m, 3, 6))], axis=-1)
    dva = np.concatenate([np.zeros((6, D)), np.eye(6)], axis=-1)
    _, dw, sv = _kruppa_map_tangent(F, dFa, e, dea, v, dva)
    _check_nullity(sv, "Kruppa")
    return v, np.asarray(np.linalg.solve(np.eye(6) - dw[:, D:], dw[:, :D]), dtype=np.float64)


def _quadric_map_tangent(
    Pk: NDArray[np.float64], dPk: NDArray[np.float64], v: NDArray[np.float64], dv: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """One round of the quadric alternation ``w = Phi(v, P_2..P_n)`` and its tangent, from the
    tangents of the cameras (m, 3, 4, D) and of v (10, D); also the singular values."""
    m = Pk.shape[0]
    Lb, R = quadric_blocks(Pk)
    JR = -quadric_block_jacobian(Pk, np.ones(m)).reshape(m, 6, 10, 13)[..., :12]
    dR = np.einsum("kijp,kpD->kijD", JR, dPk.reshape(m, 12, -1))
    Lv, Rv = Lb @ v, R @ v
    dLv = np.einsum("kij,jD->kiD", Lb, dv)
    dRv = np.einsum("kijD,j->kiD", dR, v) + np.einsum("kij,jD->kiD", R, dv)
    s, ds = _scales_tangent(Lv, Rv, dLv, dRv)
    blocks = Lb - s[:, None, None] * R
    dblocks = -s[:, None, None, None] * dR - ds[:, None, None, :] * R[..., None]
    B, dB = _rows_unit_tangent(blocks.reshape(6 * m, 10), dblocks.reshape(6 * m, 10, -1))
    w, dw, sv = null_vector_tangent(B, dB)
    sign = np.sign(w @ v)
    return w * sign, dw * sign, sv


def _quadric_fixed_point_tangent(
    Pk: NDArray[np.float64], dPk: NDArray[np.float64], v: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tangent of the quadric fixed point v (10,) from cameras 2..n (m, 3, 4) and tangents."""
    m, D = Pk.shape[0], dPk.shape[-1]
    dPa = np.concatenate([dPk, np.zeros((m, 3, 4, 10))], axis=-1)
    dva = np.concatenate([np.zeros((10, D)), np.eye(10)], axis=-1)
    _, dw, sv = _quadric_map_tangent(Pk, dPa, v, dva)
    _check_nullity(sv, "dual-quadric")
    return v, np.asarray(np.linalg.solve(np.eye(10) - dw[:, D:], dw[:, :D]), dtype=np.float64)


def _unvech_tangent(dv: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.moveaxis(unvech(np.moveaxis(dv, -1, 0)), 0, -1)


def _rank3_tangent(
    Omega: NDArray[np.float64], dOmega: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`selfcal.images._linear.rank3_dual_quadric` (value) and its first-order tangent."""
    O3, _ = rank3_dual_quadric(Omega)
    w, V = np.linalg.eigh(Omega)
    i = int(np.argmin(np.abs(w)))
    vi = V[:, i]
    coeff = np.einsum("aj,abD,b->jD", V, dOmega, vi)
    gap = w[i] - w
    gap[i] = np.inf
    dvi = V @ (coeff / gap[:, None])
    dwi = coeff[i]
    outer = vi[:, None, None] * dvi[None, :, :]
    dO3 = dOmega - dwi * (vi[:, None] * vi[None, :])[..., None] - w[i] * (outer + np.swapaxes(outer, 0, 1))
    sign = 1.0 if np.trace(Omega[:3, :3] - w[i] * np.outer(vi, vi)[:3, :3]) >= 0 else -1.0
    return O3, sign * dO3


def _parameters_tangent(C: NDArray[np.float64], dC: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """theta (5,) of ``C = lambda K K^T`` and its tangent (5, D), from dC (3, 3, D)."""
    from selfcal._calibrate import intrinsics_from_conic

    K, ok = intrinsics_from_conic(C)
    if not ok:
        raise ValueError("images: expected a positive definite conic C but the linear step gave none")
    theta = np.array([K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]])
    lam = C[2, 2]
    g = np.array([(K @ K.T)[a, b] for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))])
    G = conic_jacobian_from_intrinsics(theta)
    system = np.concatenate([lam * G, g[:, None]], axis=-1)
    dvech = dC[[0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2]]
    return theta, np.linalg.solve(system, dvech)[:5]


def _start(lin: Any, omega: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """The route's null vector (unit vech C, or vech Omega*) to polish from."""
    if not lin.valid[0]:
        raise ValueError("images: expected a positive definite conic C but the linear step gave none")
    v = vech(lin.K[0] @ lin.K[0].T) if omega is None else vech(omega)
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class ChainTangents:
    """The Jacobian of one trial and the conditioning it went through.

    Attributes
    ----------
    theta : ndarray (5,)
        ``(fx, fy, skew, u0, v0)`` at the differentiated fixed point.
    jacobian : ndarray (5, 2 n N)
        ``d theta / d x``, columns ordered like ``x.reshape(-1)`` (image, point, coordinate).
    """

    theta: NDArray[np.float64]
    jacobian: NDArray[np.float64]


def parameters_jacobian(
    x: NDArray[np.float64], method: str, K_N: NDArray[np.float64], *, normalized: bool,
    pairs: tuple[tuple[int, int], ...], start: NDArray[np.float64] | None = None,
    frame: NDArray[np.float64] | None = None, camera_scales: NDArray[np.float64] | None = None,
) -> ChainTangents:
    """``d theta / d x`` of one trial of the linear route ``method`` (``"kruppa"``, ``"quadric"``
    or ``"quadric_rank3"``).

    Parameters
    ----------
    x : ndarray (n, N, 2)
        Pixels.
    K_N : ndarray (3, 3)
        Pollefeys' normalising intrinsics of the route.
    normalized : bool
        The route runs in ``K_N^-1`` coordinates (True) or in pixels.
    pairs : tuple of (i, j)
        The Kruppa pairs (1-based).
    start : ndarray (6,), optional
        Kruppa only: the route's null vector ``vech(C)`` (the route's frame) to polish the fixed
        point from; by default the linear step is run again on the chain's own F and e.
    frame : ndarray (4, 4), optional
        Quadric only: move the reconstruction to another projective frame, ``P_k -> P_k H``
        (H must keep camera 1 = ``[I | 0]``: ``H = [[I, 0], [c^T, d]]``) before the linear step.
    camera_scales : ndarray (n - 1,), optional
        Quadric only: rescale cameras 2..n before the linear step.
    """
    n, N, _ = x.shape
    D = 2 * n * N
    dx = np.eye(D).reshape(n, N, 2, D)
    Kinv = np.linalg.inv(K_N)
    if method == "kruppa":
        i = [p[0] - 1 for p in pairs]
        j = [p[1] - 1 for p in pairs]
        # F of the pair (i, j) depends on images i and j only: 4N local directions, scattered
        local = np.eye(4 * N).reshape(2, N, 2, 4 * N)
        m = len(pairs)
        F, dF_local = fundamental_tangent(
            x[i], np.broadcast_to(local[0], (m, N, 2, 4 * N)),
            x[j], np.broadcast_to(local[1], (m, N, 2, 4 * N)),
        )
        dF = np.zeros((m, 3, 3, D))
        for k in range(m):
            dF[k, ..., 2 * N * i[k]: 2 * N * (i[k] + 1)] = dF_local[k, ..., : 2 * N]
            dF[k, ..., 2 * N * j[k]: 2 * N * (j[k] + 1)] = dF_local[k, ..., 2 * N:]
        e, de = epipole_tangent(F, dF)
        if normalized:
            F = K_N.T @ F @ K_N
            dF = np.einsum("ba,kbcD,cd->kadD", K_N, dF, K_N)
            e = e @ Kinv.T
            de = np.einsum("ab,kbD->kaD", Kinv, de)
        F, dF = _unit_tangent(F, dF, (-2, -1))
        e, de = _unit_tangent(e, de, (-1,))
        if start is None:
            start = _start(kruppa_linear(F[None], e[None], np.eye(3) if normalized else K_N @ K_N.T))
        v = fixed_point_kruppa(start / np.linalg.norm(start), F, e)
        v, dv = _kruppa_fixed_point_tangent(F, dF, e, de, v)
        C, dC = unvech(v), _unvech_tangent(dv)
    elif method in ("quadric", "quadric_rank3"):
        F12, dF12 = fundamental_tangent(x[0], dx[0], x[1], dx[1])
        xn = (homogeneous(x) @ Kinv.T)[..., :2]
        dxn = np.einsum("ab,vnbD->vnaD", Kinv[:2, :2], dx)
        P, dP = reconstruction_tangent(F12, dF12, xn, dxn, K_N)
        if not normalized:
            T = np.eye(4)
            T[:3, :3] = Kinv
            P = K_N @ P @ T
            dP = np.einsum("ab,kbcD,cd->kadD", K_N, dP, T)
            P[1:], dP[1:] = _unit_tangent(P[1:], dP[1:], (-2, -1))
        if frame is not None:
            H = np.asarray(frame, dtype=np.float64)
            P = P @ H
            dP = np.einsum("kabD,bc->kacD", dP, H)
            P[0] = np.eye(3, 4)
            dP[0] = 0.0
        if camera_scales is not None:
            scales = np.asarray(camera_scales, dtype=np.float64)
            P[1:] = P[1:] * scales[:, None, None]
            dP[1:] = dP[1:] * scales[:, None, None, None]
        # the route's linear step in this reconstruction's frame (the sign of a resected camera
        # 1 picks one of two frames related by diag(1, 1, 1, -1); K does not depend on it)
        lin = quadric_linear(P[None], np.eye(3) if normalized else K_N)
        assert lin.omega is not None
        v = fixed_point_quadric(_start(lin, lin.omega[0]), P[1:])
        v, dv = _quadric_fixed_point_tangent(P[1:], dP[1:], v)
        if method == "quadric":
            O3, dO3 = _rank3_tangent(unvech(v), _unvech_tangent(dv))
        else:
            # the final B(s') solved as by calibrate_quadric(..., enforce_rank3=True) with its
            # one-dimensional null space (a two-dimensional one, where the rank-3 constraint
            # picks the root, was refused above as critical): C is the null vector's own block
            O3, dO3 = unvech(v), _unvech_tangent(dv)
        C, dC = O3[:3, :3], dO3[:3, :3]
    else:
        raise ValueError(
            f"method: expected 'kruppa', 'quadric' or 'quadric_rank3' but got {method!r}"
        )
    if normalized:
        C = K_N @ C @ K_N.T
        dC = np.einsum("ab,bcD,dc->adD", K_N, dC, K_N)
    theta, dtheta = _parameters_tangent(C, dC)
    return ChainTangents(theta=theta, jacobian=dtheta)
