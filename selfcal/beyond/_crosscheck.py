"""Cross-check with PoseLib: focal length from one fundamental matrix in the special case of zero
skew, unit aspect ratio and a known principal point (Bougnoux's formula, in PoseLib as
``focals_from_fundamental``), against selfcal's Kruppa route restricted to that case.

selfcal's route: with the principal point moved to the origin, ``C = diag(f^2, f^2, 1)``, and
the Kruppa residual of the main experiment (:func:`selfcal.images._linear.kruppa_residuals`)
is minimised over f alone (Levenberg-Marquardt), started from the linear solution of
``(L - s R)(f^2 a + b) = 0`` in the unknowns ``(f^2, s, s f^2)`` (``a = vech(diag(1, 1, 0))``,
``b = vech(diag(0, 0, 1))``), exact at zero noise.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from selfcal._geometry import cross_matrix
from selfcal._matrices import kruppa_blocks
from selfcal._validation import as_array
from selfcal.images._refine import REFINE_TOL, kruppa_residuals
from selfcal.images._twoview import epipole_from_fundamental

__all__ = [
    "focal_from_fundamental_kruppa",
    "focals_from_fundamental_poselib",
    "focal_condition_number",
    "FD_STEP",
]

_A = np.array([1.0, 0.0, 0.0, 1.0, 0.0, 0.0])  # vech(diag(1, 1, 0))
_B = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # vech(diag(0, 0, 1))


def _centred(F: NDArray[np.float64], pp: NDArray[np.float64]) -> NDArray[np.float64]:
    T = np.eye(3)
    T[:2, 2] = pp
    G = T.T @ F @ T
    return G / np.linalg.norm(G)


def focal_from_fundamental_kruppa(F: Any, principal_point: Any) -> tuple[float, bool]:
    """selfcal's focal length (pixels) from one F (3, 3), shared by both views.

    Parameters
    ----------
    F : array_like (3, 3)
        ``x_2^T F x_1 = 0``, pixels.
    principal_point : array_like (2,)
        Known principal point of both views (pixels).

    Returns
    -------
    f : float
        NaN when no positive f^2 is found.
    ok : bool
        Converged with f^2 > 0.
    """
    F = as_array(F, "F", (3, 3), allow_object=False)
    pp = as_array(principal_point, "principal_point", (2,), allow_object=False)
    G = _centred(F, pp)
    e = epipole_from_fundamental(G)
    L, R = kruppa_blocks(G, e)
    M = np.stack([L @ _A, -(R @ _B), -(R @ _A)], axis=-1)
    u, *_ = np.linalg.lstsq(M, -(L @ _B), rcond=None)
    if not (np.isfinite(u[0]) and u[0] > 0):
        return float("nan"), False
    E = cross_matrix(e)[None]

    def fun(q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        r, J = kruppa_residuals(np.array([q[0], q[0], 0.0, 0.0, 0.0]), G[None], E)
        return r, (J[:, 0] + J[:, 1])[:, None]

    # MINPACK ("lm") is safe here, unlike in _methods.REFINE_METHOD: with one unknown its qrfac
    # never recomputes a column norm (that loop runs over the columns after the pivot), so the
    # read past the Jacobian cannot happen
    fit = least_squares(
        lambda q: fun(q)[0], np.array([np.sqrt(u[0])]), jac=lambda q: fun(q)[1], method="lm",
        xtol=REFINE_TOL, ftol=REFINE_TOL, gtol=REFINE_TOL,
    )
    f = abs(float(fit.x[0]))
    return f, bool(fit.status > 0 and np.isfinite(f) and f > 0)


def focals_from_fundamental_poselib(F: Any, principal_point: Any) -> tuple[float, float]:
    """PoseLib's ``focals_from_fundamental(F, pp1, pp2)``: the focal lengths (f1, f2) of the
    two views (NaN where PoseLib reports none: its f^2 <= 0)."""
    import poselib

    F = as_array(F, "F", (3, 3), allow_object=False)
    pp = as_array(principal_point, "principal_point", (2,), allow_object=False).reshape(2, 1)
    cam1, cam2 = poselib.focals_from_fundamental(np.ascontiguousarray(F), pp, pp)
    out = []
    for cam in (cam1, cam2):
        f = float(cam.focal())
        out.append(f if np.isfinite(f) and f > 0 else float("nan"))
    return out[0], out[1]


def focal_condition_number(F: Any, principal_point: Any) -> float:
    """Componentwise relative condition number of PoseLib's (geometric-mean) focal length with
    respect to the entries of F: ``sum_k |df/dF_k| |F_k| / f``.

    Rounding perturbs each entry of F relative to itself (a pixel-coordinate F has entries
    spanning several decades), so this is the factor between the relative rounding of F and the
    relative error of f. Derivatives by central differences with step ``FD_STEP * |F_k|``.
    """
    F = as_array(F, "F", (3, 3), allow_object=False)
    f1, f2 = focals_from_fundamental_poselib(F, principal_point)
    f = np.sqrt(f1 * f2)
    if not np.isfinite(f):
        return float("nan")
    total = 0.0
    for k in range(9):
        h = FD_STEP * abs(F.flat[k])
        if h == 0:
            continue
        D = np.zeros((3, 3))
        D.flat[k] = h
        a = np.sqrt(np.prod(focals_from_fundamental_poselib(F + D, principal_point)))
        b = np.sqrt(np.prod(focals_from_fundamental_poselib(F - D, principal_point)))
        total += abs((a - b) / (2 * h)) * abs(F.flat[k])
    return float(total / f)


#: Finite-difference step relative to |F_k|: eps^(1/3) ~ 6e-6 balances the O(h^2) truncation
#: error of central differences against the O(eps / h) rounding error.
FD_STEP = float(np.cbrt(np.finfo(np.float64).eps))
