"""Nonlinear refinement of the linear self-calibration steps on their scale-free residuals.

Each route's residual divides both sides of every equation by their Frobenius norms, which
eliminates the scales: Kruppa's ``U(F_k C F_k^T) - U([e'_k]_x C [e'_k]_x^T)`` over the five
entries of K (paper eq. (1), (2)); the dual quadric's ``U(P_k Omega* P_k^T) - U(C)`` over K and
the plane at infinity, with ``Omega* = [[C, -C b], [-b^T C, b^T C b]]`` rank 3 and
semi-definite by construction (eq. (3), (4); Triggs, CVPR 1997). The minimiser is
:func:`scipy.optimize.least_squares`'s trust-region method ``"trf"`` with the analytic
Jacobians below (see :data:`REFINE_METHOD`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from selfcal._calibrate import intrinsics_from_conic
from selfcal._geometry import cross_matrix
from selfcal._validation import EPS, as_array
from selfcal.images._scales import DEGENERATE_CONIC

__all__ = [
    "Refinement",
    "kruppa_residuals",
    "quadric_residuals",
    "refine_kruppa",
    "refine_quadric",
    "REFINE_METHOD",
    "REFINE_TOL",
    "REFINE_MAX_NFEV",
]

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

# sqrt(2) on the off-diagonal entries of vech: ||iso * vech(M)|| = ||M||_F
_ISO3 = np.array([1.0, np.sqrt(2), np.sqrt(2), 1.0, np.sqrt(2), 1.0])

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
        K is finite with C positive definite and, where the refinement was given the frame of
        its coordinates, C in normalised coordinates is not the degenerate conic of a point
        (:data:`selfcal.images._scales.DEGENERATE_CONIC`: a focal length below ~1e-3 of the
        image size, which the scale-free residuals admit where the optical axes meet, as the
        linear step's do).
    converged : bool
        ``least_squares`` reported convergence (status > 0: the ``ftol`` or ``xtol`` test of
        :data:`REFINE_TOL`) within :data:`REFINE_MAX_NFEV` evaluations.
    nfev : int
    """

    K: NDArray[np.float64]
    valid: bool
    converged: bool
    nfev: int


def _is_camera(K: NDArray[np.float64], frame: NDArray[np.float64]) -> bool:
    """Whether the conic of K, in the coordinates that ``frame`` normalises, has eigenvalues
    within :data:`DEGENERATE_CONIC` of each other (a camera's conic, not a point's)."""
    K_n = np.linalg.solve(frame, K)
    w = np.linalg.eigvalsh(K_n @ K_n.T)
    return bool(w[0] >= DEGENERATE_CONIC * w[-1])


def _finish_refinement(theta: NDArray[np.float64], fit: Any, frame: NDArray[np.float64] | None) -> Refinement:
    if not np.all(np.isfinite(theta)):
        return Refinement(np.full((3, 3), np.nan), False, False, int(fit.nfev))
    K = _upper(theta)
    K, ok = intrinsics_from_conic(K @ K.T)
    valid = bool(ok) and (frame is None or _is_camera(K, frame))
    return Refinement(K, valid, bool(fit.status > 0), int(fit.nfev))


def _frame(frame: Any) -> NDArray[np.float64] | None:
    if frame is None:
        return None
    frame = as_array(frame, "frame", (3, 3), allow_object=False)
    if not (frame[0, 0] > 0 and frame[1, 1] > 0 and frame[2, 2] == 1 and np.all(np.tril(frame, -1) == 0)):
        raise ValueError(
            "frame: expected upper-triangular intrinsics with positive focal lengths and K33 = 1"
            f" but got {frame.tolist()}"
        )
    return np.asarray(frame, dtype=np.float64)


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


def refine_kruppa(F: Any, e: Any, K_init: Any, *, frame: Any = None) -> Refinement:
    """Trust-region least squares (:data:`REFINE_METHOD`) on the scale-free Kruppa residuals
    of one trial (:func:`kruppa_residuals`, analytic Jacobian), over the five entries of K.

    Parameters
    ----------
    F, e : array_like (m, 3, 3), (m, 3)
    K_init : array_like (3, 3)
    frame : array_like (3, 3), optional
        The intrinsics that normalise the coordinates of F: the identity for normalised
        coordinates, :func:`selfcal.images.normalizing_intrinsics` of the image for pixels.
        Given, a refined K whose conic is a point's there is not valid (``Refinement.valid``);
        without it only the conic's definiteness is judged.

    Returns
    -------
    Refinement
    """
    F = as_array(F, "F", (None, 3, 3), allow_object=False)
    F = F / np.linalg.norm(F, axis=(-2, -1), keepdims=True)
    e = as_array(e, "e", (None, 3), allow_object=False)
    E = cross_matrix(e / np.linalg.norm(e, axis=-1, keepdims=True))
    fit = _least_squares(lambda q: kruppa_residuals(q, F, E), _theta(np.asarray(K_init, float)))
    return _finish_refinement(fit.x, fit, _frame(frame))


def refine_quadric(P: Any, K_init: Any, b_init: Any, *, frame: Any = None) -> Refinement:
    """Trust-region least squares (:data:`REFINE_METHOD`) on the scale-free dual-quadric
    residuals of one trial (:func:`quadric_residuals`, analytic Jacobian), over K and the plane
    at infinity (b, 1).

    Parameters
    ----------
    P : array_like (n-1, 3, 4)
        Cameras 2..n (camera 1 = [I | 0]).
    K_init : array_like (3, 3)
    b_init : array_like (3,)
    frame : array_like (3, 3), optional
        The intrinsics that normalise the coordinates of P (as :func:`refine_kruppa`).

    Returns
    -------
    Refinement
    """
    P = as_array(P, "P", (None, 3, 4), allow_object=False)
    start = np.concatenate([_theta(np.asarray(K_init, dtype=float)), np.asarray(b_init, float)])
    fit = _least_squares(lambda q: quadric_residuals(q, P), start)
    return _finish_refinement(fit.x[:5], fit, _frame(frame))
