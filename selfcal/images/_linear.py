"""Self-calibration from estimated epipolar geometry and a projective reconstruction, with the
scale factors estimated (not given, unlike the paper's section 3.3).

* Kruppa (eq. (1) and (2)): ``F C F^T = s [e']_x C [e']_x^T`` per pair, ``C = K K^T`` constant.
  Linear step: the scale of each pair estimated from the current C (a prior to start:
  Pollefeys' ``K_N``), then ``x`` = the null vector of the row-normalised ``A(s)``, repeated
  until the scales settle (block coordinate descent of ``sum_k ||(L_k - s_k R_k) x||^2``).
* Absolute dual quadric (eq. (3) and (4)): ``P_k Omega* P_k^T = s'_k C`` with camera 1 =
  ``[I | 0]``, so ``C`` = the upper-left 3x3 block of ``Omega*``. Linear step: Pollefeys'
  linear equations (zero skew, principal point at the centre, unit aspect, focal near ``w + h``,
  as soft weighted constraints; Pollefeys et al. IJCV 2004, sec. 5.3) give a first ``Omega*``,
  then the same scale/null-vector alternation on the row-normalised ``B(s')``, then rank-3
  enforcement (the eigenvalue of smallest magnitude set to 0).
* Nonlinear refinement of each with :func:`scipy.optimize.least_squares` on its own
  scale-free residuals (each side divided by its Frobenius norm, so the scale is eliminated):
  over the five entries of K for Kruppa, over K and the plane at infinity for the quadric.
  The minimiser is SciPy's trust-region method ``"trf"`` (without bounds: a Levenberg-Marquardt
  trust region whose subproblem is solved exactly from an SVD of the Jacobian), not MINPACK's
  ``"lm"``: see :data:`REFINE_METHOD`.

The "normalised" variants run the same code in Pollefeys' normalised image coordinates
``x_N = K_N^-1 x`` (``F_N = K_N^T F K_N``, ``e'_N = K_N^-1 e'``, ``P_N = K_N^-1 P``) and map
the result back, ``C = K_N C_N K_N^T``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from selfcal._calibrate import intrinsics_from_conic
from selfcal._geometry import cross_matrix
from selfcal._linalg import row_normalize
from selfcal._matrices import kruppa_blocks, kruppa_matrix, quadric_blocks, quadric_matrix
from selfcal._validation import EPS, as_array
from selfcal._vech import unvech, vech

__all__ = [
    "LinearResult",
    "Refinement",
    "kruppa_linear",
    "quadric_linear",
    "rank3_dual_quadric",
    "refine_kruppa",
    "refine_quadric",
    "intrinsics_error",
    "kruppa_residuals",
    "quadric_residuals",
    "plane_from_dual_quadric",
    "ALTERNATION_MAX_ITER",
    "ALTERNATION_TOL",
    "POLLEFEYS_WEIGHTS",
    "REFINE_METHOD",
]

#: Most rounds of the scale / null-vector alternation. Measured on the rigs of the experiment:
#: at zero noise the scales settle to ALTERNATION_TOL in 10-60 rounds from the prior; a trial
#: that has not settled by then is reported as "not converged".
ALTERNATION_MAX_ITER = 200

#: The alternation stops when no scale changes by more than ``ALTERNATION_TOL * kappa`` in a
#: round, ``kappa`` = the effective condition number of the current matrix: the null vector,
#: and so the scales (ratios of its quadratic forms), are known only to ~kappa * eps, and 64 eps
#: covers the few rounded operations between them.
ALTERNATION_TOL = 64 * EPS

#: ... plus this fraction of ``sigma_min / sigma_(c-1)``: with noisy data the null vector, and
#: so the scales, are determined only to about that relative amount (Wedin's bound: the data
#: inconsistency sigma_min over the gap sigma_(c-1)); changes a thousand times smaller than the
#: statistical uncertainty do not matter. At zero noise sigma_min is at rounding level and the
#: first term rules.
ALTERNATION_STAT = 1e-3

#: Weights of Pollefeys' soft linear constraints on ``omega*_k = P_k Omega* P_k^T`` in normalised
#: image coordinates (IJCV 2004, eq. (14)): (w11-w33)/9, (w22-w33)/9 (focal within a factor 3 of
#: w + h), (w11-w22)/0.2 (aspect ratio within 20%), w12/0.1 (skew), w13/0.1, w23/0.1 (principal
#: point within 10% of the image size from the centre).
POLLEFEYS_WEIGHTS: dict[str, float] = {
    "focal": 1 / 9,
    "aspect": 1 / 0.2,
    "skew": 1 / 0.1,
    "principal": 1 / 0.1,
}

#: The minimiser of the refinement, :func:`scipy.optimize.least_squares` ``method``. Not
#: ``"lm"``: the C port of MINPACK in the installed SciPy (1.17.1) reads past the end of the
#: Jacobian. Its ``qrfac`` recomputes a pivot column's norm as ``enorm(m - j, a + (j + 1) +
#: lda k)``, one element more than the column holds below row j (seen in the binary; valgrind:
#: "invalid read of size 8, 0 bytes after a block of size 1536", the 24 x 8 quadric Jacobian).
#: The recomputation runs when a column nearly cancels (a near-degenerate Jacobian); for the
#: last column the extra element is whatever the heap holds there, so the same seed gave
#: different refined quadric results from run to run (an off-by-one in MINPACK is fixed
#: upstream by scipy/scipy#24323). ``"trf"`` is NumPy and LAPACK code without it; with the
#: tolerances below it reaches the same minima (measured on the paper's rig at 1 and 2 px:
#: the converged Kruppa costs agree with ``"lm"`` to a relative 3e-13).
REFINE_METHOD = "trf"

#: Tolerances of the nonlinear refinement (relative change of parameters and cost): the
#: residuals are differences of unit-norm matrices, computed to ~10 eps; 1e4 eps stops the
#: iteration once it is at the rounding floor of a problem with a condition number up to
#: ~1e3, and makes the zero-noise solution exact to ~1e-12. Only ``ftol`` and ``xtol`` are
#: used: ``"trf"``'s ``gtol`` bounds the absolute gradient ``||J^T r||_inf`` (MINPACK's is a
#: scale-free cosine), which in pixel units is tiny far from the minimum (measured: stops at
#: 1e-3 relative error in K at zero noise), so it is switched off (``gtol=None``).
REFINE_TOL = 1e4 * EPS

#: Evaluations of the residual (and Jacobian) allowed per refinement. Measured on the rigs of
#: the experiment (default run): median 6-9 evaluations, 90th percentile 15-53, except the
#: pixel-coordinate quadric on the paper's rig, badly scaled, whose median reaches the cap.
#: 100 bounds the run time; a refinement stopped there keeps its last iterate and is
#: reported as not converged.
REFINE_MAX_NFEV = 100

#: Largest |eigenvalue| of a rank-3-enforced Omega* of the wrong sign, relative to the largest,
#: still accepted as rounding: the eigenvalues of a symmetric 4x4 are accurate to ~4 eps ||.||.
PSD_TOL = 64 * EPS

# sqrt(2) on the off-diagonal entries of vech: ||iso * vech(M)|| = ||M||_F
_ISO3 = np.array([1.0, np.sqrt(2), np.sqrt(2), 1.0, np.sqrt(2), 1.0])


@dataclass(frozen=True)
class LinearResult:
    """Outcome of a linear step, batched over trials.

    Attributes
    ----------
    K : ndarray (T, 3, 3)
        Intrinsics (NaN where the conic is not positive definite).
    valid : ndarray (T,) of bool
        C (and Omega*, quadric side) positive semi-definite with C definite.
    converged : ndarray (T,) of bool
        The scale alternation settled within :data:`ALTERNATION_MAX_ITER` rounds.
    iterations : ndarray (T,) of int
    matrix : ndarray (T, r, c)
        The final row-normalised coefficient matrix ``A(s)`` or ``B(s')`` (the matrix whose
        null vector was taken, and whose condition number is the "estimated" one).
    scales : ndarray (T, m)
        The estimated scales.
    omega : ndarray (T, 4, 4) or None
        Rank-3 dual quadric (quadric side), in the variant's frame.
    """

    K: NDArray[np.float64]
    valid: NDArray[np.bool_]
    converged: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    matrix: NDArray[np.float64]
    scales: NDArray[np.float64]
    omega: NDArray[np.float64] | None = None


def _align(v: NDArray[np.float64], previous: NDArray[np.float64]) -> NDArray[np.float64]:
    sign = np.where(np.einsum("...i,...i->...", v, previous) < 0, -1.0, 1.0)
    return v * sign[..., None]


def _null_vector(M: NDArray[np.float64], previous: NDArray[np.float64]) -> NDArray[np.float64]:
    _, _, Vt = np.linalg.svd(M, full_matrices=False)
    return _align(Vt[..., -1, :], previous)


def _scales(Lv: NDArray[np.float64], Rv: NDArray[np.float64]) -> NDArray[np.float64]:
    """argmin_s ||Lv - s Rv|| per pair: (Lv . Rv) / (Rv . Rv)."""
    return np.einsum("...i,...i->...", Lv, Rv) / np.einsum("...i,...i->...", Rv, Rv)


def _alternate(
    build: Any, Lv_of: Any, Rv_of: Any, v: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[Any], NDArray[Any]]:
    """Scale / null-vector alternation on the trials still moving.

    ``build(s, idx)`` is the row-normalised matrix of trials ``idx`` at scales ``s``;
    ``Lv_of(v, idx)``, ``Rv_of(v, idx)`` the two sides of every block at null vectors ``v``.
    A trial stops when no scale changes by more than
    ``ALTERNATION_TOL * kappa + ALTERNATION_STAT * sigma_min / sigma_(c-1)`` (see the constants).
    """
    T = v.shape[0]
    everyone = np.arange(T)
    converged = np.zeros(T, dtype=bool)
    iterations = np.zeros(T, dtype=np.int64)
    v = v.copy()
    s = _scales(Lv_of(v, everyone), Rv_of(v, everyone))
    for it in range(1, ALTERNATION_MAX_ITER + 1):
        idx = np.flatnonzero(~converged)
        if idx.size == 0:
            break
        _, sv, Vt = np.linalg.svd(build(s[idx], idx), full_matrices=False)
        v[idx] = _align(Vt[..., -1, :], v[idx])
        s_new = _scales(Lv_of(v[idx], idx), Rv_of(v[idx], idx))
        change = np.max(np.abs(s_new - s[idx]) / np.abs(s_new), axis=-1)
        s[idx] = s_new
        iterations[idx] = it
        floor = ALTERNATION_TOL * sv[..., 0] / sv[..., -2] + ALTERNATION_STAT * sv[..., -1] / sv[..., -2]
        converged[idx] = change <= floor
    M = build(s, everyone)
    v = _null_vector(M, v)
    return v, s, M, converged, iterations


def kruppa_linear(F: Any, e: Any, C0: Any) -> LinearResult:
    """Linear Kruppa calibration with the pair scales estimated (see the module docstring).

    Parameters
    ----------
    F : array_like (T, m, 3, 3)
        Fundamental matrices of m pairs (any scale).
    e : array_like (T, m, 3)
        Their epipoles ``e'`` (``e'^T F = 0``, any scale).
    C0 : array_like (3, 3)
        Prior conic starting the scale estimates (``K_N K_N^T``, or I in normalised coordinates).
    """
    F = as_array(F, "F", (None, None, 3, 3), allow_object=False)
    e = as_array(e, "e", (None, None, 3), allow_object=False)
    F = F / np.linalg.norm(F, axis=(-2, -1), keepdims=True)
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    L, R = kruppa_blocks(F, e)
    x0 = np.broadcast_to(vech(as_array(C0, "C0", (3, 3), allow_object=False)), (F.shape[0], 6))
    x0 = x0 / np.linalg.norm(x0, axis=-1, keepdims=True)
    x, s, A, converged, iterations = _alternate(
        lambda s, idx: row_normalize(kruppa_matrix(F[idx], e[idx], s)),
        lambda x, idx: (L[idx] @ x[:, None, :, None])[..., 0],
        lambda x, idx: (R[idx] @ x[:, None, :, None])[..., 0],
        x0,
    )
    K, ok = intrinsics_from_conic(unvech(x))
    return LinearResult(K=K, valid=ok, converged=converged, iterations=iterations, matrix=A, scales=s)


def rank3_dual_quadric(Omega: Any) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Nearest rank-3 symmetric matrix (..., 4, 4), signed so that trace(C) > 0, and PSD flag.

    The eigenvalue of smallest magnitude is set to 0 (the closest rank-3 matrix in the
    Frobenius norm); the flag is whether the other three have one sign (to :data:`PSD_TOL`).
    """
    Omega = as_array(Omega, "Omega", (4, 4), allow_object=False)
    w, V = np.linalg.eigh(0.5 * (Omega + np.swapaxes(Omega, -1, -2)))
    smallest = np.argmin(np.abs(w), axis=-1)
    w = w.copy()
    np.put_along_axis(w, smallest[..., None], 0.0, axis=-1)
    O3 = (V * w[..., None, :]) @ np.swapaxes(V, -1, -2)
    sign = np.where(np.trace(O3[..., :3, :3], axis1=-2, axis2=-1) < 0, -1.0, 1.0)
    O3 = O3 * sign[..., None, None]
    ws = w * sign[..., None]
    scale = np.max(np.abs(ws), axis=-1, keepdims=True)
    psd = np.all(ws >= -PSD_TOL * scale, axis=-1)
    return O3, psd


def _pollefeys_rows(P: NDArray[np.float64], K0: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pollefeys' weighted linear rows (T, 6n, 10) on y from all n cameras (T, n, 3, 4)."""
    _, R = quadric_blocks(np.linalg.inv(K0) @ P)  # R y = vech(omega) in (11,12,13,22,23,33)
    w = POLLEFEYS_WEIGHTS
    rows = np.stack(
        [
            w["focal"] * (R[..., 0, :] - R[..., 5, :]),
            w["focal"] * (R[..., 3, :] - R[..., 5, :]),
            w["aspect"] * (R[..., 0, :] - R[..., 3, :]),
            w["skew"] * R[..., 1, :],
            w["principal"] * R[..., 2, :],
            w["principal"] * R[..., 4, :],
        ],
        axis=-2,
    )
    return rows.reshape(P.shape[0], -1, 10)


def quadric_linear(P: Any, K0: Any) -> LinearResult:
    """Linear dual-quadric calibration with the camera scales estimated (module docstring).

    Parameters
    ----------
    P : array_like (T, n, 3, 4)
        Projective cameras of all n views, camera 1 = ``[I | 0]``.
    K0 : array_like (3, 3)
        The prior of Pollefeys' soft constraints (``K_N`` in pixels, I in normalised
        coordinates).
    """
    P = as_array(P, "P", (None, None, 3, 4), allow_object=False)
    if not np.array_equal(P[:, 0], np.broadcast_to(np.eye(3, 4), P[:, 0].shape)):
        raise ValueError("P: expected camera 1 = [I | 0] (the frame of eq. (3)) but it is not")
    K0 = as_array(K0, "K0", (3, 3), allow_object=False)
    Pk = P[:, 1:]
    _, R = quadric_blocks(Pk)
    y0 = _null_vector(_pollefeys_rows(P, K0), np.ones((P.shape[0], 10)))
    y0 = y0 * np.where(y0[:, 5:6] < 0, -1.0, 1.0)
    y, s, B, converged, iterations = _alternate(
        lambda s, idx: row_normalize(quadric_matrix(Pk[idx], s)),
        lambda y, idx: np.broadcast_to(y[:, None, :6], (idx.size,) + R.shape[1:-1]),
        lambda y, idx: (R[idx] @ y[:, None, :, None])[..., 0],
        y0,
    )
    O3, psd = rank3_dual_quadric(unvech(y))
    K, ok = intrinsics_from_conic(O3[..., :3, :3])
    ok &= psd
    K[~ok] = np.nan
    return LinearResult(
        K=K, valid=ok, converged=converged, iterations=iterations, matrix=B, scales=s, omega=O3
    )


# vech positions in a flattened 3x3 and the sqrt 2 weights of the off-diagonal entries
_VECH_FLAT = np.array([0, 1, 2, 4, 5, 8])
# dK / dtheta for theta = (fx, fy, skew, u, v): unit matrices at (0,0), (1,1), (0,1), (0,2), (1,2)
_DK = np.zeros((5, 3, 3))
for _j, (_a, _b) in enumerate(((0, 0), (1, 1), (0, 1), (0, 2), (1, 2))):
    _DK[_j, _a, _b] = 1.0


def _upper(theta: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[theta[0], theta[2], theta[3]], [0.0, theta[1], theta[4]], [0.0, 0.0, 1.0]])


def _theta(K: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]])


def _conic_and_derivatives(theta: NDArray[np.float64]) -> tuple[NDArray[Any], NDArray[Any]]:
    """C = K K^T (3, 3) and dC/dtheta (5, 3, 3)."""
    K = _upper(theta)
    DKKt = _DK @ K.T
    return K @ K.T, DKKt + np.swapaxes(DKKt, -1, -2)


def _unit_and_derivative(
    M: NDArray[np.float64], dM: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """U = M / ||M||_F (..., 3, 3) and dU for derivatives dM (p, ..., 3, 3)."""
    norm = np.sqrt(np.einsum("...ij,...ij->...", M, M))[..., None, None]
    U = M / norm
    dU = dM / norm - U * np.einsum("...ij,...ij->...", U, dM)[..., None, None] / norm
    return U, dU


def _iso_rows(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """(..., 3, 3) -> (..., 6): vech with sqrt 2 on the off-diagonal entries (an isometry)."""
    return M.reshape(M.shape[:-2] + (9,))[..., _VECH_FLAT] * _ISO3


@dataclass(frozen=True)
class Refinement:
    """Outcome of one nonlinear refinement.

    Attributes
    ----------
    K : ndarray (3, 3)
        The last iterate's intrinsics (canonical factor of ``C = K K^T``; NaN if not finite).
    valid : bool
        K is finite with C positive definite.
    converged : bool
        ``least_squares`` reported convergence (status > 0: the ``ftol`` or ``xtol`` test of
        :data:`REFINE_TOL`) within :data:`REFINE_MAX_NFEV` evaluations.
    nfev : int
    """

    K: NDArray[np.float64]
    valid: bool
    converged: bool
    nfev: int


def _finish_refinement(theta: NDArray[np.float64], fit: Any) -> Refinement:
    if not np.all(np.isfinite(theta)):
        return Refinement(np.full((3, 3), np.nan), False, False, int(fit.nfev))
    K = _upper(theta)
    K, ok = intrinsics_from_conic(K @ K.T)
    return Refinement(K, bool(ok), bool(fit.status > 0), int(fit.nfev))


def kruppa_residuals(
    theta: NDArray[np.float64], F: NDArray[np.float64], E: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Scale-free Kruppa residuals (6m,) and their Jacobian (6m, 5) at K = K(theta).

    Pair k: ``iso(U(F_k C F_k^T) - U(E_k C E_k^T))`` with ``U(M) = M / ||M||_F``, ``E_k =
    [e'_k]_x``, ``C = K K^T``; ``iso`` is vech with sqrt 2 on the off-diagonal entries.
    """
    C, dC = _conic_and_derivatives(theta)
    Ft, Et = np.swapaxes(F, -1, -2), np.swapaxes(E, -1, -2)
    A = F @ C @ Ft
    B = E @ C @ Et
    dA = F[None] @ dC[:, None] @ Ft[None]  # (5, m, 3, 3)
    dB = E[None] @ dC[:, None] @ Et[None]
    UA, dUA = _unit_and_derivative(A, dA)
    UB, dUB = _unit_and_derivative(B, dB)
    r = _iso_rows(UA - UB).ravel()
    J = _iso_rows(dUA - dUB).reshape(5, -1).T
    return r, J


def quadric_residuals(
    p: NDArray[np.float64], P: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Scale-free dual-quadric residuals (6(n-1),) and Jacobian (6(n-1), 8) at (K, b) = p.

    ``Omega* = G C G^T`` with ``G = [I; -b^T]`` (so ``Omega* = [[C, -C b], [-b^T C, b^T C b]]``,
    rank 3, PSD), ``C = K K^T``; camera k: ``X_k = P_k Omega* P_k^T = Q_k C Q_k^T`` with
    ``Q_k = M_k - m_k b^T`` (``P_k = [M_k | m_k]``); residual ``iso(U(X_k) - U(C))``.
    """
    C, dC = _conic_and_derivatives(p[:5])
    b = p[5:]
    M, m = P[:, :, :3], P[:, :, 3]
    Q = M - m[:, :, None] * b[None, None, :]
    Qt = np.swapaxes(Q, -1, -2)
    X = Q @ C @ Qt
    dX_theta = Q[None] @ dC[:, None] @ Qt[None]  # (5, k, 3, 3)
    # dQ/db_i = -m e_i^T: dX = dQ C Q^T + Q C dQ^T
    QC = Q @ C  # (k, 3, 3)
    dXb = -np.einsum("ka,kdi->kiad", m, QC)  # [k, i, a, d] = -m_a (Q C)_{d i}
    dXb = dXb + np.swapaxes(dXb, -1, -2)
    dX = np.concatenate([dX_theta, np.moveaxis(dXb, 1, 0)], axis=0)  # (8, k, 3, 3)
    UX, dUX = _unit_and_derivative(X, dX)
    UC, dUC = _unit_and_derivative(C, dC)
    dUC8 = np.concatenate([dUC, np.zeros((3, 3, 3))], axis=0)  # (8, 3, 3)
    r = _iso_rows(UX - UC[None]).ravel()
    J = _iso_rows(dUX - dUC8[:, None]).reshape(8, -1).T
    return r, J


def _least_squares(fun: Any, start: NDArray[np.float64]) -> Any:
    cache: dict[str, Any] = {}

    def residual(q: NDArray[np.float64]) -> NDArray[np.float64]:
        r, J = fun(q)
        cache["x"], cache["J"] = q.copy(), J
        return r

    def jacobian(q: NDArray[np.float64]) -> NDArray[np.float64]:
        if "x" not in cache or not np.array_equal(cache["x"], q):
            residual(q)
        return cache["J"]

    return least_squares(
        residual, start, jac=jacobian, method=REFINE_METHOD, x_scale="jac",
        xtol=REFINE_TOL, ftol=REFINE_TOL, gtol=None, max_nfev=REFINE_MAX_NFEV,
    )


def refine_kruppa(F: Any, e: Any, K_init: Any) -> Refinement:
    """Trust-region least squares (:data:`REFINE_METHOD`) on the scale-free Kruppa residuals
    of one trial (:func:`kruppa_residuals`, analytic Jacobian), over the five entries of K.

    Parameters
    ----------
    F, e : array_like (m, 3, 3), (m, 3)
    K_init : array_like (3, 3)

    Returns
    -------
    Refinement
    """
    F = as_array(F, "F", (None, 3, 3), allow_object=False)
    F = F / np.linalg.norm(F, axis=(-2, -1), keepdims=True)
    e = as_array(e, "e", (None, 3), allow_object=False)
    E = cross_matrix(e / np.linalg.norm(e, axis=-1, keepdims=True))
    fit = _least_squares(lambda q: kruppa_residuals(q, F, E), _theta(np.asarray(K_init, float)))
    return _finish_refinement(fit.x, fit)


def refine_quadric(P: Any, K_init: Any, b_init: Any) -> Refinement:
    """Trust-region least squares (:data:`REFINE_METHOD`) on the scale-free dual-quadric
    residuals of one trial (:func:`quadric_residuals`, analytic Jacobian), over K and the plane
    at infinity (b, 1).

    Parameters
    ----------
    P : array_like (n-1, 3, 4)
        Cameras 2..n (camera 1 = [I | 0]).
    K_init : array_like (3, 3)
    b_init : array_like (3,)
    """
    P = as_array(P, "P", (None, 3, 4), allow_object=False)
    start = np.concatenate([_theta(np.asarray(K_init, dtype=float)), np.asarray(b_init, float)])
    fit = _least_squares(lambda q: quadric_residuals(q, P), start)
    return _finish_refinement(fit.x[:5], fit)


def plane_from_dual_quadric(Omega: Any) -> NDArray[np.float64]:
    """``b`` (..., 3) with ``Omega*[:3, 3] = -C b`` (the plane at infinity is (b, 1))."""
    Omega = as_array(Omega, "Omega", (4, 4), allow_object=False)
    return -np.linalg.solve(Omega[..., :3, :3], Omega[..., :3, 3:4])[..., 0]


def intrinsics_error(K_hat: Any, K: Any) -> dict[str, NDArray[np.float64]]:
    """Errors of the five parameters (pixels) and their RMS relative to the mean focal length.

    Returns
    -------
    dict of ndarray (...)
        ``fx, fy, skew, u, v``: signed errors ``K_hat - K`` in pixels (NaN where K_hat is
        NaN); ``relative``: ``sqrt(mean of the five squared errors) / ((fx + fy) / 2)``.
    """
    K_hat = np.asarray(K_hat, dtype=float)
    K = np.asarray(K, dtype=float)
    d = K_hat - K
    out = {
        "fx": d[..., 0, 0],
        "fy": d[..., 1, 1],
        "skew": d[..., 0, 1],
        "u": d[..., 0, 2],
        "v": d[..., 1, 2],
    }
    stack = np.stack(list(out.values()), axis=-1)
    focal = 0.5 * (K[..., 0, 0] + K[..., 1, 1])
    out["relative"] = np.sqrt(np.mean(stack**2, axis=-1)) / focal
    return out
