"""Forward tangents of the two-view and reconstruction steps of the image-based routes.

Each function returns a step's value, as :mod:`selfcal.images._twoview` and :mod:`selfcal.images._reconstruct`
compute it, and its tangent: arrays of tangents carry the perturbation directions on a trailing
axis ``D``. Every SVD null vector is differentiated as the eigenvector of ``M^T M`` of the
smallest eigenvalue, ``dv = -sum_{j != n} v_j (v_j^T dG v) / (lambda_j - lambda_n)`` with
``dG = dM^T M + M^T dM`` (at a consistent system, ``dv = -M^+ dM v`` on the unit sphere;
Golub and Van Loan, sec. 8.1); the projective normalisation of the resection in the symmetric
gauge ``dN = N E``, ``E = E^T``, which leaves the resected camera unchanged (Hartley and
Zisserman, sec. 4.4, 7.1, 9.5, 12.2).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import homogeneous
from selfcal._svd import thin_svd
from selfcal.images._reconstruct import RECONSTRUCTION_REFINEMENTS

__all__ = [
    "epipole_tangent",
    "fundamental_tangent",
    "left_null_tangent",
    "null_vector_tangent",
    "reconstruction_tangent",
]


def _tangent_matmul(A: NDArray[np.float64], dB: NDArray[np.float64]) -> NDArray[np.float64]:
    """``A @ dB`` for a tangent ``dB (..., k, c, D)``, ``A (..., r, k)``."""
    return np.einsum("...rk,...kcD->...rcD", A, dB)


def _matmul_tangent(dA: NDArray[np.float64], B: NDArray[np.float64]) -> NDArray[np.float64]:
    """``dA @ B`` for a tangent ``dA (..., r, k, D)``, ``B (..., k, c)``."""
    return np.einsum("...rkD,...kc->...rcD", dA, B)


def null_vector_tangent(
    M: NDArray[np.float64], dM: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The unit right singular vector of the smallest singular value and its tangent.

    Parameters
    ----------
    M : ndarray (..., r, c), r >= c
    dM : ndarray (..., r, c, D)

    Returns
    -------
    v : ndarray (..., c)
        ``np.linalg.svd(M)``'s last right singular vector (its sign).
    dv : ndarray (..., c, D)
        Its derivative (orthogonal to v).
    sv : ndarray (..., c)
        The singular values.
    """
    _, sv, Vt = thin_svd(M, compute_u=False)
    v = Vt[..., -1, :]
    Mv = np.einsum("...rc,...c->...r", M, v)
    dMv = np.einsum("...rcD,...c->...rD", dM, v)
    dMt_Mv = np.einsum("...rcD,...r->...cD", dM, Mv)
    return v, _null_tangent_from_products(M, sv, Vt, dMv, dMt_Mv), sv


def _null_tangent_from_products(
    M: NDArray[np.float64], sv: NDArray[np.float64], Vt: NDArray[np.float64],
    dMv: NDArray[np.float64], dMt_Mv: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The null vector's tangent from the two products it needs, ``dM v`` (..., r, D) and
    ``dM^T M v`` (..., c, D) (so a structured dM need not be formed)."""
    w = dMt_Mv + np.einsum("...rc,...rD->...cD", M, dMv)
    coeff = np.einsum("...jc,...cD->...jD", Vt, w)
    lam = sv**2
    gap = lam - lam[..., -1:]
    gap[..., -1] = np.inf
    return -np.einsum("...jc,...jD->...cD", Vt, coeff / gap[..., None])


def _unit_tangent(
    a: NDArray[np.float64], da: NDArray[np.float64], axes: tuple[int, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``a / ||a||`` over ``axes`` (negative, of the value) and its tangent."""
    norm = np.sqrt(np.sum(a * a, axis=axes, keepdims=True))
    u = a / norm
    letters = "ij"[: len(axes)]
    proj = np.einsum(f"...{letters},...{letters}D->...D", u, da)
    proj = proj.reshape(proj.shape[:-1] + (1,) * len(axes) + proj.shape[-1:])
    out = da - u[..., None] * proj
    out /= norm[..., None]
    return u, out


def _rows_unit_tangent(
    M: NDArray[np.float64], dM: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    return _unit_tangent(M, dM, (-1,))


def _cross(e: NDArray[np.float64]) -> NDArray[np.float64]:
    """``[e]_x`` for e (..., 3) or a tangent (..., 3, D) -> (..., 3, 3) or (..., 3, 3, D)."""
    z = np.zeros_like(e[..., 0])
    a, b, c = e[..., 0], e[..., 1], e[..., 2]
    return np.stack([np.stack([z, -c, b], -1), np.stack([c, z, -a], -1), np.stack([-b, a, z], -1)], -2)


def _cross_tangent(de: NDArray[np.float64]) -> NDArray[np.float64]:
    """``[de]_x`` for a tangent de (..., 3, D) -> (..., 3, 3, D)."""
    return np.moveaxis(_cross(np.moveaxis(de, -1, -2)), -3, -1)


# ----------------------------------------------------------------------------- two views


def _hartley_tangent(
    x: NDArray[np.float64], dx: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hartley's similarity T (..., 3, 3) of x (..., N, 2) and its tangent (..., 3, 3, D)."""
    c = x.mean(axis=-2)
    dc = dx.mean(axis=-3)
    off = x - c[..., None, :]
    r = np.linalg.norm(off, axis=-1)
    dr = np.einsum("...nk,...nkD->...nD", off, dx - dc[..., None, :, :]) / r[..., None]
    d = r.mean(axis=-1)
    dd = dr.mean(axis=-2)
    k = np.sqrt(2.0) / d
    dk = -(k / d)[..., None] * dd
    T = np.zeros(x.shape[:-2] + (3, 3))
    dT = np.zeros(x.shape[:-2] + (3, 3) + dx.shape[-1:])
    T[..., 0, 0] = T[..., 1, 1] = k
    T[..., 0, 2], T[..., 1, 2] = -k * c[..., 0], -k * c[..., 1]
    T[..., 2, 2] = 1.0
    dT[..., 0, 0, :] = dT[..., 1, 1, :] = dk
    dT[..., 0, 2, :] = -(dk * c[..., 0:1] + k[..., None] * dc[..., 0, :])
    dT[..., 1, 2, :] = -(dk * c[..., 1:2] + k[..., None] * dc[..., 1, :])
    return T, dT



def _homogeneous_tangent(dx: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.concatenate([dx, np.zeros(dx.shape[:-2] + (1,) + dx.shape[-1:])], axis=-2)


def fundamental_tangent(
    x_i: NDArray[np.float64], dx_i: NDArray[np.float64],
    x_j: NDArray[np.float64], dx_j: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The normalised eight-point F (..., 3, 3) of :func:`selfcal.images._twoview.fundamental_from_points`
    and its tangent (..., 3, 3, D), from points (..., N, 2) and their tangents (..., N, 2, D)."""
    Ti, dTi = _hartley_tangent(x_i, dx_i)
    Tj, dTj = _hartley_tangent(x_j, dx_j)
    hi, hj = homogeneous(x_i), homogeneous(x_j)
    dhi, dhj = _homogeneous_tangent(dx_i), _homogeneous_tangent(dx_j)
    pi = np.einsum("...ab,...nb->...na", Ti, hi)
    pj = np.einsum("...ab,...nb->...na", Tj, hj)
    dpi = np.einsum("...abD,...nb->...naD", dTi, hi) + np.einsum("...ab,...nbD->...naD", Ti, dhi)
    dpj = np.einsum("...abD,...nb->...naD", dTj, hj) + np.einsum("...ab,...nbD->...naD", Tj, dhj)
    N = pi.shape[-2]
    M = (pj[..., :, None] * pi[..., None, :]).reshape(pi.shape[:-1] + (9,))
    dM = (dpj[..., :, None, :] * pi[..., None, :, None] + pj[..., :, None, None] * dpi[..., None, :, :])
    dM = dM.reshape(pi.shape[:-2] + (N, 9) + dM.shape[-1:])
    f, df, _ = null_vector_tangent(M, dM)
    Fn = f.reshape(f.shape[:-1] + (3, 3))
    dFn = df.reshape(df.shape[:-2] + (3, 3) + df.shape[-1:])
    # rank 2: Fn (I - w w^T), w the right singular vector of the smallest singular value
    w, dw, _ = null_vector_tangent(Fn, dFn)
    Pw = np.eye(3) - w[..., :, None] * w[..., None, :]
    dPw = -(dw[..., :, None, :] * w[..., None, :, None] + w[..., :, None, None] * dw[..., None, :, :])
    F2 = Fn @ Pw
    dF2 = _matmul_tangent(dFn, Pw) + _tangent_matmul(Fn, dPw)
    TjT = np.swapaxes(Tj, -1, -2)
    F0 = TjT @ F2 @ Ti
    dF0 = (
        _matmul_tangent(np.swapaxes(dTj, -2, -3), F2 @ Ti)
        + _matmul_tangent(_tangent_matmul(TjT, dF2), Ti)
        + _tangent_matmul(TjT @ F2, dTi)
    )
    return _unit_tangent(F0, dF0, (-2, -1))


def left_null_tangent(
    F: NDArray[np.float64], dF: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit left null vector e (``e^T F = 0``, the sign of ``svd(F)``'s last left vector) and its
    tangent."""
    return null_vector_tangent(np.swapaxes(F, -1, -2), np.swapaxes(dF, -2, -3))[:2]


def epipole_tangent(
    F: NDArray[np.float64], dF: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`selfcal.images._twoview.epipole_from_fundamental` (e3 >= 0) and its tangent."""
    e, de = left_null_tangent(F, dF)
    sign = np.where(e[..., 2:3] < 0, -1.0, 1.0)
    return e * sign, de * sign[..., None]


# ----------------------------------------------------------------------------- reconstruction


def _triangulate_tangent(
    P: NDArray[np.float64], dP: NDArray[np.float64], x: NDArray[np.float64], dx: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`selfcal.images._reconstruct.triangulate` for one trial: P (v, 3, 4), x (v, N, 2).

    Per point, the 2v x 4 rows ``u P^3 - P^1``, ``w P^3 - P^2`` (row-normalised); as in
    :func:`_resect_tangent` only ``dM X`` and ``dM^T M X`` are formed.
    """
    u, w = x[..., 0], x[..., 1]  # (v, N)
    du, dw = dx[..., 0, :], dx[..., 1, :]  # (v, N, D)
    P1, P2, P3 = P[:, 0], P[:, 1], P[:, 2]  # (v, 4)
    dP1, dP2, dP3 = dP[:, 0], dP[:, 1], dP[:, 2]  # (v, 4, D)
    rows_u = u[..., None] * P3[:, None, :] - P1[:, None, :]  # (v, N, 4)
    rows_v = w[..., None] * P3[:, None, :] - P2[:, None, :]
    raw = np.moveaxis(np.concatenate([rows_u, rows_v], axis=0), 1, 0)  # (N, 2v, 4)
    norms = np.linalg.norm(raw, axis=-1)
    M = raw / norms[..., None]
    _, sv, Vt = thin_svd(M, compute_u=False)
    X = Vt[:, -1, :]  # (N, 4)
    coord = np.concatenate([u, w]).T  # (N, 2v)
    dcoord = np.moveaxis(np.concatenate([du, dw]), 1, 0)  # (N, 2v, D)
    P3_2 = np.concatenate([P3, P3])  # (2v, 4)
    dP3_2 = np.concatenate([dP3, dP3])  # (2v, 4, D)
    dPo = np.concatenate([dP1, dP2])  # (2v, 4, D): the P^1 / P^2 row of each
    v2 = P3_2.shape[0]

    def raw_dot(y: NDArray[np.float64]) -> NDArray[np.float64]:
        """``d raw_pr . y_pr`` (N, 2v, D) for per-row vectors y (N, 2v, 4)."""
        return (
            dcoord * np.einsum("ra,pra->pr", P3_2, y)[..., None]
            + coord[..., None] * np.einsum("raD,pra->prD", dP3_2, y)
            - np.einsum("raD,pra->prD", dPo, y)
        )

    def raw_sum(c: NDArray[np.float64]) -> NDArray[np.float64]:
        """``sum_r c_pr d raw_pr`` (N, 4, D) for c (N, 2v)."""
        return (
            np.einsum("pr,prD,ra->paD", c, dcoord, P3_2)
            + np.einsum("pr,raD->paD", c * coord, dP3_2)
            - np.einsum("pr,raD->paD", c, dPo)
        )

    a_dot = raw_dot(M)
    MX = np.einsum("pra,pa->pr", M, X)
    dMX = (raw_dot(np.broadcast_to(X[:, None, :], (X.shape[0], v2, 4))) - MX[..., None] * a_dot) / norms[..., None]
    c = MX / norms
    dMt_MX = raw_sum(c) - np.einsum("pra,prD->paD", M, c[..., None] * a_dot)
    dX = _null_tangent_from_products(M, sv, Vt, dMX, dMt_MX)
    return X, dX


def _resect_tangent(
    X: NDArray[np.float64], dX: NDArray[np.float64], x: NDArray[np.float64], dx: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`selfcal.images._reconstruct.resect` for one camera: X (N, 4), x (N, 2).

    The 2N x 12 DLT rows ``[Xn, 0, -u Xn]``, ``[0, Xn, -v Xn]`` (row-normalised) are never
    differentiated as a whole: the null vector's tangent needs only ``dM p`` and ``dM^T M p``,
    formed from ``dXn`` (N, 4, D) and the point tangents.
    """
    _, S, Wt = thin_svd(X, compute_u=False)
    N3 = Wt.T / S[None, :]
    dG = np.einsum("naD,nb->abD", dX, X)
    dG = dG + np.swapaxes(dG, 0, 1)
    E = -0.5 * np.einsum("ia,abD,bj->ijD", N3.T, dG, N3)
    dN3 = _tangent_matmul(N3, E)
    Xn = X @ N3
    dXn = _matmul_tangent(dX, N3) + _tangent_matmul(X, dN3)
    zero = np.zeros_like(Xn)
    u, w = x[:, 0:1], x[:, 1:2]
    du, dw = dx[:, 0, :], dx[:, 1, :]
    raw = np.concatenate(
        [np.concatenate([Xn, zero, -u * Xn], -1), np.concatenate([zero, Xn, -w * Xn], -1)]
    )
    norms = np.linalg.norm(raw, axis=-1)
    M = raw / norms[:, None]
    _, sv, Vt = thin_svd(M, compute_u=False)
    p = Vt[-1]
    N = X.shape[0]
    coord = np.concatenate([u[:, 0], w[:, 0]])
    dcoord = np.concatenate([du, dw])

    def raw_dot(y: NDArray[np.float64]) -> NDArray[np.float64]:
        """``d raw_r . y_r`` (2N, D) for per-row vectors y (2N, 12)."""
        y1 = np.where(np.arange(2 * N)[:, None] < N, y[:, 0:4], y[:, 4:8])
        y3 = y[:, 8:12]
        dXn2 = np.concatenate([dXn, dXn])
        Xn2 = np.concatenate([Xn, Xn])
        return np.einsum("raD,ra->rD", dXn2, y1 - coord[:, None] * y3) - dcoord * np.sum(
            Xn2 * y3, -1
        )[:, None]

    def raw_sum(c: NDArray[np.float64]) -> NDArray[np.float64]:
        """``sum_r c_r d raw_r`` (12, D)."""
        c1, c2 = c[:N], c[N:]
        b1 = np.einsum("n,naD->aD", c1, dXn)
        b2 = np.einsum("n,naD->aD", c2, dXn)
        b3 = -(
            np.einsum("n,nD,na->aD", c1, du, Xn) + np.einsum("n,naD->aD", c1 * u[:, 0], dXn)
            + np.einsum("n,nD,na->aD", c2, dw, Xn) + np.einsum("n,naD->aD", c2 * w[:, 0], dXn)
        )
        return np.concatenate([b1, b2, b3])

    # rows a = raw / n: da = (draw - a (a . draw)) / n
    a_dot = raw_dot(M)  # a_r . draw_r
    dMp = (raw_dot(np.broadcast_to(p, M.shape)) - (M @ p)[:, None] * a_dot) / norms[:, None]
    c = (M @ p) / norms
    dMt_Mp = raw_sum(c) - M.T @ (c[:, None] * a_dot)
    dp = _null_tangent_from_products(M, sv, Vt, dMp, dMt_Mp)
    P0 = p.reshape(3, 4) @ N3.T
    dP0 = _matmul_tangent(dp.reshape(3, 4, -1), N3.T) + _tangent_matmul(
        p.reshape(3, 4), np.swapaxes(dN3, 0, 1)
    )
    return _unit_tangent(P0, dP0, (-2, -1))


def _canonicalize_tangent(
    P: NDArray[np.float64], dP: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`selfcal.images._reconstruct.canonicalize` (normalize=True) for one trial, P (n, 3, 4)."""
    M, m = P[0, :, :3], P[0, :, 3]
    dM, dm = dP[0, :, :3], dP[0, :, 3]
    Minv = np.linalg.inv(M)
    dMinv = -np.einsum("ab,bcD,cd->adD", Minv, dM, Minv)
    G = np.zeros((4, 4))
    dG = np.zeros((4, 4, dP.shape[-1]))
    G[:3, :3] = Minv
    G[:3, 3] = -Minv @ m
    G[3, 3] = 1.0
    dG[:3, :3] = dMinv
    dG[:3, 3] = -np.einsum("abD,b->aD", dMinv, m) - Minv @ dm
    out = P @ G
    dout = _matmul_tangent(dP, G) + _tangent_matmul(P, dG)
    out, dout = _unit_tangent(out, dout, (-2, -1))
    out[0] = np.eye(3, 4)
    dout[0] = 0.0
    return out, dout


def reconstruction_tangent(
    F12: NDArray[np.float64], dF12: NDArray[np.float64],
    xn: NDArray[np.float64], dxn: NDArray[np.float64],
    K_N: NDArray[np.float64], *, refinements: int = RECONSTRUCTION_REFINEMENTS,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`selfcal.images._reconstruct.projective_reconstruction`'s ``P_N`` (n, 3, 4) and its tangent,
    one trial, from F12 in pixels and the normalised points ``xn`` (n, N, 2)."""
    FN = K_N.T @ F12 @ K_N
    dFN = np.einsum("ba,bcD,cd->adD", K_N, dF12, K_N)
    e, de = left_null_tangent(FN, dFN)
    P1 = np.eye(3, 4)
    P2 = np.concatenate([_cross(e) @ FN, e[:, None]], axis=-1)
    dP2 = np.concatenate(
        [_matmul_tangent(_cross_tangent(de), FN) + _tangent_matmul(_cross(e), dFN), de[:, None, :]],
        axis=-2,
    )
    D = dF12.shape[-1]
    X, dX = _triangulate_tangent(
        np.stack([P1, P2]), np.stack([np.zeros((3, 4, D)), dP2]), xn[:2], dxn[:2]
    )
    n = xn.shape[0]
    cams = [(P1, np.zeros((3, 4, D))), (P2, dP2)]
    cams += [_resect_tangent(X, dX, xn[k], dxn[k]) for k in range(2, n)]
    P_N = np.stack([c[0] for c in cams])
    dP_N = np.stack([c[1] for c in cams])
    for _ in range(refinements):
        X, dX = _triangulate_tangent(P_N, dP_N, xn, dxn)
        cams = [_resect_tangent(X, dX, xn[k], dxn[k]) for k in range(n)]
        P_N = np.stack([c[0] for c in cams])
        dP_N = np.stack([c[1] for c in cams])
    return _canonicalize_tangent(P_N, dP_N)
