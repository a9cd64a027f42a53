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
  :mod:`selfcal._generated.jacobians`);
* the solution ``v`` of the scale-free equations (:mod:`selfcal.images._scales`), a stationary
  point of ``Phi(v) = sum_k sin^2 angle(W L_k v, W R_k v)``, differentiated implicitly:
  ``H dv = -d(grad Phi)/d data``, with the exact Hessian ``H`` of Phi and the gauge
  ``v^T dv = 0`` (Phi does not depend on the scale of v, so H v = 0 and the system is
  bordered); on the quadric side also the frame of the linear step (:func:`selfcal.images.
  _linear.affine_frame`), which moves with the solution's plane at infinity;
* the least-squares scales at v, the row normalisation, the null vector of A(s) or B(s');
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

import numpy as np
from numpy.typing import NDArray

from selfcal._calibrate import intrinsics_from_conic
from selfcal._generated.jacobians import (
    conic_jacobian_from_intrinsics,
    kruppa_block_jacobian,
    quadric_block_jacobian,
)
from selfcal._geometry import homogeneous
from selfcal._matrices import kruppa_blocks, quadric_blocks
from selfcal._validation import EPS
from selfcal._vech import unvech
from selfcal.images._linear import (
    conic_congruence,
    kruppa_linear,
    quadric_congruence,
    vanishing_rows,
)
from selfcal.images._metric import calibrated_points
from selfcal.images._quadric import cameras_in_frame, quadric_linear, rank3_dual_quadric
from selfcal.images._scales import ISO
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
    "NULLITY_TOL",
    "null_vector_tangent",
    "parameters_jacobian",
    "stationary_tangent",
]

#: A second singular value below ``NULLITY_TOL`` times the largest makes the null space of the
#: final A(s) or B(s') at least two-dimensional (a critical configuration: K is not determined,
#: and the first-order covariance is unbounded). The singular values of the row-normalised
#: matrices are computed to ~kappa(F, P) * eps with kappa of the epipolar geometry and the
#: reconstruction up to ~1e5 on the study's rigs; sqrt(eps) ~ 1.5e-8 stays above that floor.
NULLITY_TOL = float(np.sqrt(EPS))

#: The bordered Hessian of the scale-free residual (c + 1 square) is singular when its
#: condition number exceeds 1 / ``HESSIAN_RTOL``: the derivative then keeps fewer than three
#: digits. A family of solutions (a critical capture) is refused by the route before; this
#: guards the chain itself. In pixel coordinates the residual weights the equations by their
#: units and the Hessian's condition number reaches ~1e8 on ordinary captures (measured).
HESSIAN_RTOL = 1024 * EPS


# ----------------------------------------------------------------------------- scale-free solution


def _angle_derivatives(
    a: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[NDArray[np.float64], ...]:
    """First and second derivatives of ``f(a, b) = sin^2 angle(a, b) = 1 - cos^2`` per block:
    ``f_a, f_b`` (m, 6) and ``f_aa, f_ab, f_bb`` (m, 6, 6)."""
    na = np.linalg.norm(a, axis=-1, keepdims=True)
    nb = np.linalg.norm(b, axis=-1, keepdims=True)
    ah, bh = a / na, b / nb
    cos = np.sum(ah * bh, axis=-1, keepdims=True)
    ga = (bh - cos * ah) / na  # d cos / d a
    gb = (ah - cos * bh) / nb
    eye = np.eye(a.shape[-1])
    outer = lambda u, w: u[..., :, None] * w[..., None, :]  # noqa: E731 - a one-line product
    c2 = cos[..., None]
    caa = -(outer(ah, ga) + outer(ga, ah)) / na[..., None] - c2 * (eye - outer(ah, ah)) / na[..., None] ** 2
    cbb = -(outer(bh, gb) + outer(gb, bh)) / nb[..., None] - c2 * (eye - outer(bh, bh)) / nb[..., None] ** 2
    cab = ((eye - outer(bh, bh)) / nb[..., None] - outer(ah, gb)) / na[..., None]
    return (
        -2 * cos * ga,
        -2 * cos * gb,
        -2 * (outer(ga, ga) + c2 * caa),
        -2 * (outer(ga, gb) + c2 * cab),
        -2 * (outer(gb, gb) + c2 * cbb),
    )


def stationary_tangent(
    v: NDArray[np.float64], L: NDArray[np.float64], R: NDArray[np.float64],
    dL: NDArray[np.float64] | None, dR: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Tangent (c, D) of a stationary point v (c,) of the scale-free residual
    ``Phi(v) = sum_k sin^2 angle(W L_k v, W R_k v)``, from the blocks' tangents.

    Parameters
    ----------
    v : ndarray (c,)
    L, R : ndarray (m, 6, c)
    dL : ndarray (m, 6, c, D) or None
        None: L does not depend on the data (the quadric side's ``[I_6 | 0]``).
    dR : ndarray (m, 6, c, D)

    Returns
    -------
    ndarray (c, D)
        ``dv``, from ``H dv = -d(grad Phi)`` with the exact Hessian H and the gauge
        ``v^T dv = 0``.
    """
    A = L * ISO[:, None]
    B = R * ISO[:, None]
    dB = dR * ISO[:, None, None]
    a, b = A @ v, B @ v
    fa, fb, faa, fab, fbb = _angle_derivatives(a, b)
    fba = np.swapaxes(fab, -1, -2)
    H = np.einsum("kic,kij,kjd->cd", A, faa, A) + np.einsum("kic,kij,kjd->cd", A, fab, B)
    H = H + np.einsum("kic,kij,kjd->cd", B, fba, A) + np.einsum("kic,kij,kjd->cd", B, fbb, B)
    db = np.einsum("kicD,c->kiD", dB, v)
    G = np.einsum("kicD,ki->cD", dB, fb)
    G = G + np.einsum("kic,kij,kjD->cD", A, fab, db) + np.einsum("kic,kij,kjD->cD", B, fbb, db)
    if dL is not None:
        dA = dL * ISO[:, None, None]
        da = np.einsum("kicD,c->kiD", dA, v)
        G = G + np.einsum("kicD,ki->cD", dA, fa)
        G = G + np.einsum("kic,kij,kjD->cD", A, faa, da) + np.einsum("kic,kij,kjD->cD", B, fba, da)
    # Jacobi scaling (D^-1 H D^-1, D = sqrt |diag H|): the unknowns' units (the quadric's
    # fourth coordinate, pixels) do not then count in the condition number
    c = v.size
    D = np.sqrt(np.abs(np.diag(H)))
    D = np.where(D > 0, D, 1.0)
    bordered = np.zeros((c + 1, c + 1))
    bordered[:c, :c] = H / np.outer(D, D)
    border = v / D
    bordered[:c, c] = bordered[c, :c] = border / np.linalg.norm(border)
    sv = np.linalg.svd(bordered, compute_uv=False)
    if sv[-1] <= HESSIAN_RTOL * sv[0]:
        raise ValueError(
            "images: expected a capture whose scale-free equations determine their solution but"
            f" the residual's Hessian is singular there (condition number {sv[0] / sv[-1]:.1e}):"
            " a family of solutions (critical configuration), nothing to differentiate"
        )
    rhs = np.concatenate([-G / D[:, None], np.zeros((1, G.shape[-1]))], axis=0)
    return np.asarray(np.linalg.solve(bordered, rhs)[:c] / D[:, None], dtype=np.float64)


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



def _linear_step_tangent(
    v: NDArray[np.float64], dv: NDArray[np.float64],
    L: NDArray[np.float64], R: NDArray[np.float64],
    dL: NDArray[np.float64] | None, dR: NDArray[np.float64], side: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The linear step at the scales of the solution v: the least-squares scales (Frobenius)
    and their tangents, the rows of ``L - s R`` normalised, their null vector (signed like v)
    and its tangent (c,), (c, D)."""
    D = dv.shape[-1]
    dL_v = np.zeros(L.shape[:-1] + (D,)) if dL is None else np.einsum("kicD,c->kiD", dL, v)
    a = (L @ v) * ISO
    b = (R @ v) * ISO
    da = (dL_v + np.einsum("kic,cD->kiD", L, dv)) * ISO[:, None]
    db = (np.einsum("kicD,c->kiD", dR, v) + np.einsum("kic,cD->kiD", R, dv)) * ISO[:, None]
    s, ds = _scales_tangent(a, b, da, db)
    m, _, c = L.shape
    blocks = L - s[:, None, None] * R
    dblocks = -s[:, None, None, None] * dR - ds[:, None, None, :] * R[..., None]
    if dL is not None:
        dblocks = dblocks + dL
    # a vanishing row carries no equation (selfcal.images._linear.vanishing_rows)
    gone = vanishing_rows(L[None], R[None], s[None])[0]
    blocks = np.where(gone[..., None], 0.0, blocks)
    dblocks = np.where(gone[..., None, None], 0.0, dblocks)
    with np.errstate(invalid="ignore", divide="ignore"):  # the zero rows stay 0
        M, dM = _rows_unit_tangent(blocks.reshape(6 * m, c), dblocks.reshape(6 * m, c, D))
    M, dM = np.where(np.isfinite(M), M, 0.0), np.where(np.isfinite(dM), dM, 0.0)
    w, dw, sv = null_vector_tangent(M, dM)
    _check_nullity(sv, side)
    sign = 1.0 if w @ v >= 0 else -1.0
    return w * sign, dw * sign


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


@dataclass(frozen=True)
class ChainTangents:
    """The Jacobian of one trial and the conditioning it went through.

    Attributes
    ----------
    theta : ndarray (5,)
        ``(fx, fy, skew, u0, v0)`` at the differentiated solution.
    jacobian : ndarray (5, 2 n N)
        ``d theta / d x``, columns ordered like ``x.reshape(-1)`` (image, point, coordinate).
    """

    theta: NDArray[np.float64]
    jacobian: NDArray[np.float64]




def _kruppa_blocks_tangent(
    F: NDArray[np.float64], dF: NDArray[np.float64], e: NDArray[np.float64], de: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Kruppa's blocks L, R (m, 6, 6) and their tangents (m, 6, 6, D)."""
    m = F.shape[0]
    L, R = kruppa_blocks(F, e)
    JL = kruppa_block_jacobian(F, e, np.zeros(m)).reshape(m, 6, 6, 13)
    JR = -kruppa_block_jacobian(F, e, np.ones(m)).reshape(m, 6, 6, 13)[..., 9:12]
    dL = np.einsum("kijp,kpD->kijD", JL[..., :9], dF.reshape(m, 9, -1))
    dR = np.einsum("kijp,kpD->kijD", JR, de)
    return L, R, dL, dR


def _quadric_blocks_tangent(
    Pk: NDArray[np.float64], dPk: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The dual quadric's blocks L (constant), R (m, 6, 10) and R's tangent (m, 6, 10, D)."""
    m = Pk.shape[0]
    L, R = quadric_blocks(Pk)
    JR = -quadric_block_jacobian(Pk, np.ones(m)).reshape(m, 6, 10, 13)[..., :12]
    return L, R, np.einsum("kijp,kpD->kijD", JR, dPk.reshape(m, 12, -1))


def _frame_tangent(
    P: NDArray[np.float64], dP: NDArray[np.float64], H: NDArray[np.float64],
    db: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Tangent (4, 4, D) of :func:`selfcal.images._linear.affine_frame` ``H = [[I, 0], [-b^T,
    d]]`` from the cameras' tangent and the plane's: ``d^2 = mean_k |Q_k|_F^2 / (3 |m_k|^2)``
    with ``Q_k = M_k - m_k b^T``."""
    b = -H[3, :3]
    d = H[3, 3]
    M, m = P[1:, :, :3], P[1:, :, 3]
    dM, dm = dP[1:, :, :3], dP[1:, :, 3]
    Q = M - m[..., None] * b
    dQ = dM - dm[:, :, None, :] * b[None, None, :, None] - m[:, :, None, None] * db[None, None]
    SQ, Sm = np.sum(Q * Q, axis=(-2, -1)), np.sum(m * m, axis=-1)
    ratio = SQ / (3 * Sm)
    dratio = ratio[:, None] * (
        2 * np.einsum("kij,kijD->kD", Q, dQ) / SQ[:, None] - 2 * np.einsum("ki,kiD->kD", m, dm) / Sm[:, None]
    )
    dH = np.zeros((4, 4, dP.shape[-1]))
    dH[3, :3] = -db
    dH[3, 3] = np.mean(dratio, axis=0) / (2 * d)
    return dH


def _cameras_in_frame_tangent(
    P: NDArray[np.float64], dP: NDArray[np.float64], H: NDArray[np.float64], dH: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`selfcal.images._linear.cameras_in_frame` for one trial (n, 3, 4) and its
    tangent (n, 3, 4, D)."""
    moved = P @ H
    dmoved = np.einsum("kabD,bc->kacD", dP, H) + np.einsum("kab,bcD->kacD", P, dH)
    out, dout = _unit_tangent(moved[1:], dmoved[1:], (-2, -1))
    return (
        np.concatenate([np.eye(3, 4)[None], out], axis=0),
        np.concatenate([np.zeros((1,) + dout.shape[1:]), dout], axis=0),
    )


def _kruppa_chain(
    x: NDArray[np.float64], K_N: NDArray[np.float64], normalized: bool,
    pairs: tuple[tuple[int, int], ...], solution: NDArray[np.float64] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """C (3, 3) of the Kruppa route in the route's frame and its tangent (3, 3, D)."""
    n, N, _ = x.shape
    D = 2 * n * N
    i = [p[0] - 1 for p in pairs]
    j = [p[1] - 1 for p in pairs]
    # F of the pair (i, j) depends on images i and j only: 4N local directions, scattered;
    # F from the points in the route's frame, as the route computes it
    # (selfcal.images._route.linear_route)
    frame = np.linalg.inv(K_N)[:2, :2] if normalized else np.eye(2)
    y = calibrated_points(x, K_N) if normalized else x
    local = np.einsum("ab,vnbD->vnaD", frame, np.eye(4 * N).reshape(2, N, 2, 4 * N))
    m = len(pairs)
    F, dF_local = fundamental_tangent(
        y[i], np.broadcast_to(local[0], (m, N, 2, 4 * N)),
        y[j], np.broadcast_to(local[1], (m, N, 2, 4 * N)),
    )
    dF = np.zeros((m, 3, 3, D))
    for k in range(m):
        dF[k, ..., 2 * N * i[k]: 2 * N * (i[k] + 1)] = dF_local[k, ..., : 2 * N]
        dF[k, ..., 2 * N * j[k]: 2 * N * (j[k] + 1)] = dF_local[k, ..., 2 * N:]
    e, de = epipole_tangent(F, dF)
    F, dF = _unit_tangent(F, dF, (-2, -1))
    e, de = _unit_tangent(e, de, (-1,))
    # F, e in the route's frame: normalised coordinates, or pixels
    # stage 1 in normalised coordinates whatever the route's frame (selfcal.images._linear)
    K0 = np.eye(3) if normalized else K_N
    Kinv = np.linalg.inv(K0)
    F_N, dF_N = _unit_tangent(K0.T @ F @ K0, np.einsum("ba,kbcD,cd->kadD", K0, dF, K0), (-2, -1))
    e_N, de_N = _unit_tangent(e @ Kinv.T, np.einsum("ab,kbD->kaD", Kinv, de), (-1,))
    T6 = conic_congruence(K0)
    if solution is None:
        solution = kruppa_linear(F[None], e[None], K0).solution[0]
    v_N = np.linalg.solve(T6, solution)
    v_N = v_N / np.linalg.norm(v_N)
    L_N, R_N, dL_N, dR_N = _kruppa_blocks_tangent(F_N, dF_N, e_N, de_N)
    dv_N = stationary_tangent(v_N, L_N, R_N, dL_N, dR_N)
    L, R, dL, dR = _kruppa_blocks_tangent(F, dF, e, de)
    w, dw = _linear_step_tangent(T6 @ v_N, T6 @ dv_N, L, R, dL, dR, "Kruppa")
    return unvech(w), _unvech_tangent(dw)


def _quadric_chain(
    x: NDArray[np.float64], K_N: NDArray[np.float64], normalized: bool, method: str,
    frame: NDArray[np.float64] | None, camera_scales: NDArray[np.float64] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """C (3, 3) of the dual-quadric route in the route's frame and its tangent (3, 3, D)."""
    n, N, _ = x.shape
    D = 2 * n * N
    dx = np.eye(D).reshape(n, N, 2, D)
    Kinv = np.linalg.inv(K_N)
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
        G = np.asarray(frame, dtype=np.float64)
        P = P @ G
        dP = np.einsum("kabD,bc->kacD", dP, G)
        P[0] = np.eye(3, 4)
        dP[0] = 0.0
    if camera_scales is not None:
        scales = np.asarray(camera_scales, dtype=np.float64)
        P[1:] = P[1:] * scales[:, None, None]
        dP[1:] = dP[1:] * scales[:, None, None, None]
    # the route's solution and frame on this reconstruction (the sign of a resected camera 1
    # picks one of two frames related by diag(1, 1, 1, -1); K does not depend on it)
    K0 = np.eye(3) if normalized else K_N
    G = np.eye(4)
    G[:3, :3] = K0
    Ginv = np.linalg.inv(G)
    lin = quadric_linear(P[None], K0)
    assert lin.frame is not None
    H = lin.frame[0]
    H_int = Ginv @ H @ G
    # stage 1 in normalised coordinates: the cameras K0^-1 P G, scaled to unit norm
    P_int, dP_int = _cameras_in_frame_tangent(
        np.linalg.inv(K0) @ P @ G, np.einsum("ab,kbcD,cd->kadD", np.linalg.inv(K0), dP, G),
        np.eye(4), np.zeros((4, 4, D)),
    )
    P_affine = cameras_in_frame(P_int[None], H_int[None])[0]
    v = np.linalg.solve(quadric_congruence(K0), lin.solution[0])
    v = v / np.linalg.norm(v)
    # the solution's plane at infinity in the affine frame is 0; with H held, its tangent is
    # the original plane's tangent over d (planes map by H^T)
    _, dP_held = _cameras_in_frame_tangent(P_int, dP_int, H_int, np.zeros((4, 4, D)))
    L, R, dR_held = _quadric_blocks_tangent(P_affine[1:], dP_held[1:])
    dv_held = stationary_tangent(v, L, R, None, dR_held)
    Omega, dOmega = unvech(v), _unvech_tangent(dv_held)
    db = -H_int[3, 3] * np.linalg.solve(Omega[:3, :3], dOmega[:3, 3])
    dH_int = _frame_tangent(P_int, dP_int, H_int, db)
    _, dP_affine = _cameras_in_frame_tangent(P_int, dP_int, H_int, dH_int)
    _, _, dR = _quadric_blocks_tangent(P_affine[1:], dP_affine[1:])
    dv = stationary_tangent(v, L, R, None, dR)
    # the linear step in the route's frame G H G^-1 (selfcal.images._linear.quadric_linear)
    dH = np.einsum("ab,bcD,cd->adD", G, dH_int, Ginv)
    P_route, dP_route = _cameras_in_frame_tangent(P, dP, H, dH)
    L, R, dR = _quadric_blocks_tangent(P_route[1:], dP_route[1:])
    T10 = quadric_congruence(K0)
    w, dw = _linear_step_tangent(T10 @ v, T10 @ dv, L, R, None, dR, "dual-quadric")
    if method == "quadric":
        O3, dO3 = _rank3_tangent(unvech(w), _unvech_tangent(dw))
    else:
        # the final B(s') solved as by calibrate_quadric(..., enforce_rank3=True) with its
        # one-dimensional null space (a two-dimensional one, where the rank-3 constraint picks
        # the root, was refused above as critical): C is the null vector's own block
        O3, dO3 = unvech(w), _unvech_tangent(dw)
    return O3[:3, :3], dO3[:3, :3]


def parameters_jacobian(
    x: NDArray[np.float64], method: str, K_N: NDArray[np.float64], *, normalized: bool,
    pairs: tuple[tuple[int, int], ...], solution: NDArray[np.float64] | None = None,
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
    solution : ndarray (6,), optional
        Kruppa only: the route's solution of the scale-free equations (``vech C`` in the route's
        frame, :attr:`selfcal.images.LinearResult.solution`); by default the linear step is run
        again on the chain's own F and e.
    frame : ndarray (4, 4), optional
        Quadric only: move the reconstruction to another projective frame, ``P_k -> P_k H``
        (H must keep camera 1 = ``[I | 0]``: ``H = [[I, 0], [c^T, d]]``) before the linear step.
    camera_scales : ndarray (n - 1,), optional
        Quadric only: rescale cameras 2..n before the linear step.
    """
    if method == "kruppa":
        C, dC = _kruppa_chain(x, K_N, normalized, pairs, solution)
    elif method in ("quadric", "quadric_rank3"):
        C, dC = _quadric_chain(x, K_N, normalized, method, frame, camera_scales)
    else:
        raise ValueError(
            f"method: expected 'kruppa', 'quadric' or 'quadric_rank3' but got {method!r}"
        )
    if normalized:
        C = K_N @ C @ K_N.T
        dC = np.einsum("ab,bcD,dc->adD", K_N, dC, K_N)
    theta, dtheta = _parameters_tangent(C, dC)
    return ChainTangents(theta=theta, jacobian=dtheta)
