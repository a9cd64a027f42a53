"""The priors practitioners use: zero skew, unit aspect ratio (square pixels), a known principal
point, imposed on the linear routes' scale-free equations as hard constraints.

Pollefeys, Koch and Van Gool ("Self-calibration and metric reconstruction in spite of varying
and unknown intrinsic camera parameters", IJCV 1999; Pollefeys et al., IJCV 2004, sec. 5.3)
write these priors as linear equations on the image of the dual quadric ``omega*_k = P_k
Omega* P_k^T`` in normalised image coordinates whose origin is the principal point: zero skew
``omega*_12 = 0``, the principal point at the origin ``omega*_13 = omega*_23 = 0``, square
pixels ``omega*_11 = omega*_22``; they hold with no scale, so they are linear in Omega*
(:func:`pollefeys_linear`, with the priors as heavily weighted rows and the focal length's as
Pollefeys' soft ones). A known principal point reduces Kruppa's equations to the focal lengths
(Bougnoux, ICCV 1998; PoseLib's ``focals_from_fundamental`` for one pair).

Here the priors are exact: the scale-free equations (:mod:`selfcal.images._scales`) are solved
over the intrinsics the priors leave free, ``C = K K^T`` (Kruppa) or ``Omega* = H diag(K K^T, 0)
H^T`` with ``H = [[I, 0], [-b^T, 1]]`` (the dual quadric of the plane at infinity ``(b, 1)``,
rank 3 by construction), by Levenberg-Marquardt with the analytic Jacobian (SciPy's MINPACK
``lm``) from several starts: Pollefeys' linear solution, the focal lengths of
:data:`~selfcal.images._linear.FOCAL_PRIORS` and the route's own linear solution where it has
one. At zero noise, on a capture the priors describe, the true K is a zero of the residual.
The solution's family is judged on the Jacobian in the free intrinsics (a capture critical for
the five intrinsics is often not critical for fewer: a known principal point resolves the
fixating and orbital families).

The frame is Pollefeys' ``K_N`` of the image with its origin at the prior's principal point
(the image centre where none is given): zero skew and square pixels are the same there as in
pixels, and a known principal point is ``(0, 0)``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._calibrate import intrinsics_from_conic
from selfcal._matrices import kruppa_blocks, quadric_blocks
from selfcal._validation import EPS
from selfcal._vech import unvech, vech
from selfcal.images._linear import (
    FOCAL_PRIORS,
    LinearResult,
    consistent_with,
    judged_status,
    rows_normalised,
    unit_rows,
)
from selfcal.images._quadric import (
    POLLEFEYS_WEIGHTS,
    affine_frame,
    cameras_in_frame,
    dual_quadric_from_conic,
    plane_from_dual_quadric,
)
from selfcal.images._scales import (
    DEAD_COLUMN,
    DISTINCT_MINIMA,
    RESIDUAL_TIE,
    ScaleFit,
    block_scales,
    scale_free_residuals,
)

__all__ = [
    "MIN_FOCAL",
    "PARAMETER_NAMES",
    "PRIOR_ROW_WEIGHT",
    "Priors",
    "checked_priors",
    "free_basis",
    "intrinsics_basis",
    "intrinsics_on_priors",
    "pollefeys_linear",
    "prior_frame",
    "prior_intrinsics",
    "prior_linear",
    "priors_from_text",
]

#: ``(fx, fy, skew, u0, v0)``, the order of ``params``.
PARAMETER_NAMES = ("fx", "fy", "skew", "u0", "v0")

#: Weight of a prior's rows in :func:`pollefeys_linear` against Pollefeys' soft rows (weights
#: 1/9 to 10, :data:`selfcal.images._quadric.POLLEFEYS_WEIGHTS`): four orders above them, so
#: that the null vector satisfies the priors to ~1e-4 of the soft rows' residual, far below
#: any noise, while the system's conditioning stays ~1e5 (a start, refined exactly after).
PRIOR_ROW_WEIGHT = 1e3

#: A solution with a focal length below this fraction of ``w + h`` (a horizontal field of view
#: above ~140 degrees for a 4:3 image) is no camera's that self-calibration can find: measured
#: on the temple ring and the model house with a known principal point, every start of the
#: Kruppa equations ends at f = 0.014 and 0.076 (w + h) (true 1.36 and 0.47): the conic tends
#: to the point conic of the principal point, which solves the equations when the optical axes
#: (nearly) meet, as the rank-1 conic does without priors
#: (:data:`selfcal.images._scales.DEGENERATE_CONIC`). Such a minimum is "not definite".
MIN_FOCAL = 0.1

#: MINPACK's tolerances (relative reduction of the cost, of the step, and the gradient's
#: cosine): a few eps, the stop of :mod:`selfcal.images._scales` (at zero noise the iteration
#: converges quadratically to the rounding of the data).
LM_TOLERANCE = 4 * EPS

#: Function evaluations of one start (MINPACK's ``maxfev``): the free intrinsics and the plane
#: at infinity are at most 8 unknowns; a start that has not stopped after this many is not
#: converged.
LM_EVALUATIONS = 400


@dataclasses.dataclass(frozen=True)
class Priors:
    """What is known of the intrinsics before self-calibration.

    Attributes
    ----------
    zero_skew : bool
        ``skew = 0``.
    square_pixels : bool
        Unit aspect ratio, ``fx = fy``.
    principal_point : (float, float) or None
        The principal point ``(u0, v0)`` in pixels, when known.
    """

    zero_skew: bool = False
    square_pixels: bool = False
    principal_point: tuple[float, float] | None = None

    @property
    def names(self) -> tuple[str, ...]:
        """The priors as the command line writes them."""
        out = []
        if self.zero_skew:
            out.append("zero-skew")
        if self.square_pixels:
            out.append("square-pixels")
        if self.principal_point is not None:
            out.append(f"principal-point={self.principal_point[0]:g},{self.principal_point[1]:g}")
        return tuple(out)

    @property
    def empty(self) -> bool:
        return not (self.zero_skew or self.square_pixels or self.principal_point is not None)


def checked_priors(priors: Any) -> Priors | None:
    """``priors`` as :class:`Priors` (None, or one without a prior, is None), or an error."""
    if priors is None:
        return None
    if not isinstance(priors, Priors):
        raise TypeError(f"priors: expected None or selfcal.images.Priors but got {type(priors).__name__}")
    if priors.principal_point is not None:
        try:
            u, v = (float(c) for c in priors.principal_point)
        except (TypeError, ValueError):
            raise ValueError(
                f"priors.principal_point: expected (u0, v0) in pixels but got {priors.principal_point!r}"
            ) from None
        if not (np.isfinite(u) and np.isfinite(v)):
            raise ValueError(f"priors.principal_point: expected finite pixels but got {priors.principal_point!r}")
        priors = dataclasses.replace(priors, principal_point=(u, v))
    return None if priors.empty else priors


def priors_from_text(items: Iterable[str]) -> Priors:
    """The priors of the command line: ``zero-skew``, ``square-pixels``, ``principal-point=U,V``
    (numbers read by ``float``, nothing evaluated)."""
    zero_skew = square = False
    point: tuple[float, float] | None = None
    for item in items:
        text = str(item).strip()
        if text == "zero-skew":
            zero_skew = True
        elif text == "square-pixels":
            square = True
        elif text.startswith("principal-point="):
            parts = text.split("=", 1)[1].split(",")
            try:
                u, v = (float(p) for p in parts)
            except ValueError:
                raise ValueError(
                    f"--prior: expected principal-point=U,V with two numbers (pixels) but got {text!r}"
                ) from None
            if not (np.isfinite(u) and np.isfinite(v)):
                raise ValueError(f"--prior: expected a finite principal point but got {text!r}")
            point = (u, v)
        else:
            raise ValueError(
                f"--prior: expected zero-skew, square-pixels or principal-point=U,V but got {text!r}"
            )
    return Priors(zero_skew=zero_skew, square_pixels=square, principal_point=point)


def prior_frame(priors: Priors, image_size: tuple[float, float]) -> NDArray[np.float64]:
    """Pollefeys' ``K_N`` (3, 3) of the image with its origin at the prior's principal point
    (the image centre where none is given): ``[[w + h, 0, u], [0, w + h, v], [0, 0, 1]]``."""
    w, h = float(image_size[0]), float(image_size[1])
    u, v = priors.principal_point if priors.principal_point is not None else (w / 2, h / 2)
    return np.array([[w + h, 0.0, u], [0.0, w + h, v], [0.0, 0.0, 1.0]])


def prior_intrinsics(priors: Priors | None, image_size: tuple[float, float], focal: float = 1.0) -> NDArray[np.float64]:
    """The intrinsics of the priors alone (3, 3): focal length ``focal (w + h)``, no skew,
    square pixels, the principal point the prior's or the image centre (practitioners' start
    of a bundle adjustment when nothing better is known)."""
    K0 = prior_frame(priors if priors is not None else Priors(), image_size)
    return np.asarray(K0 @ np.diag([focal, focal, 1.0]), dtype=np.float64)


def free_basis(priors: Priors) -> NDArray[np.float64]:
    """The basis Z (5, p) of the intrinsics ``(fx, fy, skew, u0, v0)`` the priors leave free:
    ``params = params_0 + Z free`` (square pixels tie fy to fx; the others hold a parameter)."""
    columns = []
    columns.append(np.array([1.0, 1.0, 0, 0, 0]) if priors.square_pixels else np.eye(5)[0])
    if not priors.square_pixels:
        columns.append(np.eye(5)[1])
    if not priors.zero_skew:
        columns.append(np.eye(5)[2])
    if priors.principal_point is None:
        columns.extend([np.eye(5)[3], np.eye(5)[4]])
    return np.stack(columns, axis=1)


def intrinsics_basis(priors: Priors | None) -> NDArray[np.float64] | None:
    """The bundle adjustment's basis (5, 5) of the intrinsics' steps, ``theta += basis @ step``
    (:func:`selfcal.images._schur.jacobian_blocks`): a zero column holds its parameter (zero
    skew, the principal point), square pixels make fx's column move fy too and hold fy's;
    None without priors (all five free)."""
    if priors is None:
        return None
    basis = np.eye(5)
    if priors.square_pixels:
        basis[1, 0] = 1.0
        basis[1, 1] = 0.0
    if priors.zero_skew:
        basis[2, 2] = 0.0
    if priors.principal_point is not None:
        basis[3, 3] = basis[4, 4] = 0.0
    return basis


def intrinsics_on_priors(K: NDArray[np.float64], priors: Priors | None) -> NDArray[np.float64]:
    """K (3, 3) moved onto the priors: skew 0, fx = fy = their mean, the known principal point."""
    if priors is None:
        return K
    K = np.array(K, dtype=np.float64)
    if priors.square_pixels:
        K[0, 0] = K[1, 1] = 0.5 * (K[0, 0] + K[1, 1])
    if priors.zero_skew:
        K[0, 1] = 0.0
    if priors.principal_point is not None:
        K[0, 2], K[1, 2] = priors.principal_point
    return K


def _intrinsics(theta: NDArray[np.float64], Z: NDArray[np.float64]) -> NDArray[np.float64]:
    fx, fy, skew, u, v = Z @ theta
    return np.array([[fx, skew, u], [0.0, fy, v], [0.0, 0.0, 1.0]])


def _conic_derivatives(K: NDArray[np.float64]) -> NDArray[np.float64]:
    """``d vech(K K^T) / d (fx, fy, skew, u0, v0)`` (6, 5)."""
    a, s, u = K[0]
    b, v = K[1, 1], K[1, 2]
    return np.array(
        [
            [2 * a, 0.0, 2 * s, 2 * u, 0.0],
            [0.0, s, b, v, u],
            [0.0, 0.0, 0.0, 1.0, 0.0],
            [0.0, 2 * b, 0.0, 0.0, 2 * v],
            [0.0, 0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
        ]
    )


def _omega(C: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    H = np.eye(4)
    H[3, :3] = -b
    D = np.zeros((4, 4))
    D[:3, :3] = C
    return np.asarray(H @ D @ H.T, dtype=np.float64)


class _Problem:
    """The scale-free residual in the free intrinsics (and, for the quadric, the plane)."""

    def __init__(self, L: NDArray[np.float64], R: NDArray[np.float64], Z: NDArray[np.float64], quadric: bool):
        self.L, self.R, self.Z, self.quadric = L, R, Z, quadric
        self.p = Z.shape[1]

    def vector(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        K = _intrinsics(theta[: self.p], self.Z)
        C = K @ K.T
        if not self.quadric:
            return np.asarray(vech(C), dtype=np.float64)
        return np.asarray(vech(_omega(C, theta[self.p :])), dtype=np.float64)

    def derivative(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        K = _intrinsics(theta[: self.p], self.Z)
        dC = _conic_derivatives(K) @ self.Z  # (6, p)
        if not self.quadric:
            return dC
        b = theta[self.p :]
        C = K @ K.T
        cols = [vech(_omega(unvech(dC[:, i]), b)) for i in range(self.p)]
        H = np.eye(4)
        H[3, :3] = -b
        D = np.zeros((4, 4))
        D[:3, :3] = C
        for i in range(3):
            dH = np.zeros((4, 4))
            dH[3, i] = -1.0
            dO = dH @ D @ H.T + H @ D @ dH.T
            cols.append(vech(dO))
        return np.stack(cols, axis=1)

    def residual(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        # an iterate far out (a start that diverges) overflows the blocks' norms: its residuals
        # are NaN and count as the largest sine, 1
        with np.errstate(over="ignore", invalid="ignore"):
            r, _ = scale_free_residuals(self.vector(theta)[None], self.L[None], self.R[None])
        return np.asarray(np.nan_to_num(r[0].reshape(-1), nan=1.0), dtype=np.float64)

    def jacobian(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        with np.errstate(over="ignore", invalid="ignore"):
            _, J = scale_free_residuals(self.vector(theta)[None], self.L[None], self.R[None])
        J = np.nan_to_num(J[0].reshape(-1, J.shape[-1]))
        return np.asarray(J @ self.derivative(theta), dtype=np.float64)

    def singular_values(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """The reference and the priors' singular values (p' + 1,): first the largest singular
        value of the residual's Jacobian over every direction of v (the tangent space of its
        ray: the residual does not depend on v's scale), then those of the Jacobian over the
        directions the free intrinsics move v in (orthonormalised, the ray's part removed).
        Unscaled, in the prior's normalised coordinates (entries of order 1): with one or two
        free intrinsics, column scaling would make every gap 1 and hide a flat valley."""
        v = self.vector(theta)
        _, J = scale_free_residuals(v[None], self.L[None], self.R[None])
        J = np.nan_to_num(J[0].reshape(-1, J.shape[-1]))
        ray = v / np.linalg.norm(v)
        U_full, _, _ = np.linalg.svd(ray[:, None], full_matrices=True)
        tangent = U_full[:, 1:]
        D = self.derivative(theta)
        D = D - ray[:, None] * (ray @ D)[None, :]
        U, S, _ = np.linalg.svd(D, full_matrices=False)
        Q = U[:, S > DEAD_COLUMN * S[0]] if S[0] > 0 else U[:, :0]
        reference = np.linalg.svd(J @ tangent, compute_uv=False)[:1]
        return np.asarray(np.concatenate([reference, np.linalg.svd(J @ Q, compute_uv=False)]), dtype=np.float64)


def _solve(problem: _Problem, start: NDArray[np.float64]) -> tuple[NDArray[np.float64], float, bool, int]:
    import scipy.optimize

    try:
        out = scipy.optimize.least_squares(
            problem.residual, start, jac=problem.jacobian, method="lm", x_scale="jac",
            ftol=LM_TOLERANCE, xtol=LM_TOLERANCE, gtol=LM_TOLERANCE, max_nfev=LM_EVALUATIONS,
        )
    except (ValueError, np.linalg.LinAlgError):
        return start, float("inf"), False, 0
    cost = float(np.sum(out.fun**2))
    return np.asarray(out.x, dtype=np.float64), cost, bool(out.status > 0), int(out.nfev)


def _free_from_intrinsics(K: NDArray[np.float64], Z: NDArray[np.float64]) -> NDArray[np.float64]:
    """The free parameters (p,) nearest to K's in the prior's frame (least squares in Z; the
    held ones are 0 there)."""
    params = np.array([K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]])
    return np.asarray(np.linalg.lstsq(Z, params, rcond=None)[0], dtype=np.float64)


def pollefeys_linear(P: NDArray[np.float64], priors: Priors) -> NDArray[np.float64]:
    """Pollefeys' linear dual quadric ``vech(Omega*)`` (10,) from cameras P (n, 3, 4) in the
    prior's frame (:func:`prior_frame`; camera 1 = ``[I | 0]``): the priors' rows on every
    ``omega*_k`` weighted by :data:`PRIOR_ROW_WEIGHT`, Pollefeys' soft rows for the rest
    (IJCV 2004, eq. (14)), the null vector."""
    _, R = quadric_blocks(P)  # R y = vech(omega*_k), (11, 12, 13, 22, 23, 33)
    w = POLLEFEYS_WEIGHTS
    hard = PRIOR_ROW_WEIGHT
    rows = [
        w["focal"] * (R[:, 0] - R[:, 5]),
        w["focal"] * (R[:, 3] - R[:, 5]),
        (hard if priors.square_pixels else w["aspect"]) * (R[:, 0] - R[:, 3]),
        (hard if priors.zero_skew else w["skew"]) * R[:, 1],
        (hard if priors.principal_point is not None else w["principal"]) * R[:, 2],
        (hard if priors.principal_point is not None else w["principal"]) * R[:, 4],
    ]
    M = np.concatenate(rows, axis=0)
    _, _, Vt = np.linalg.svd(M, full_matrices=False)
    y = Vt[-1]
    return np.asarray(y * (1.0 if y[5] >= 0 else -1.0), dtype=np.float64)


def _definite_intrinsics(C: NDArray[np.float64]) -> NDArray[np.float64] | None:
    K, ok = intrinsics_from_conic(C)
    return np.asarray(K, dtype=np.float64) if bool(ok) else None


def prior_linear(
    method: str,
    priors: Priors,
    K0: NDArray[np.float64],
    route_frame: NDArray[np.float64],
    *,
    F: NDArray[np.float64] | None = None,
    e: NDArray[np.float64] | None = None,
    P: NDArray[np.float64] | None = None,
    inconsistency: float,
    linear: LinearResult | None = None,
) -> LinearResult:
    """A route's linear step with the priors (module docstring), for one trial.

    Parameters
    ----------
    method : {"kruppa", "quadric", "quadric_rank3"}
        The rank-3 route is the quadric's: ``Omega*`` has rank 3 by construction here.
    priors : Priors
    K0 : ndarray (3, 3)
        The prior's frame in pixels (:func:`prior_frame`).
    route_frame : ndarray (3, 3)
        The route's frame in pixels (``K_N`` when it runs normalised, else I): the result's
        ``K`` and the conic part of ``solution`` are expressed in it, as a route's are.
    F, e : ndarray (m, 3, 3), (m, 3)
        Kruppa: the pairs' F and epipoles in the route's frame.
    P : ndarray (n, 3, 4)
        Dual quadric: the reconstruction's cameras in the route's frame, camera 1 = ``[I | 0]``.
    inconsistency : float
        The data's inconsistency the residual is judged against.
    linear : LinearResult, optional
        The route's own linear step on the same data: its solution's K, where definite, is
        one more start.
    """
    Z = free_basis(priors)
    p = Z.shape[1]
    quadric = method != "kruppa"
    K_starts: list[tuple[str, NDArray[np.float64]]] = [
        (f"f={f:g}", np.diag([f, f, 1.0])) for f in FOCAL_PRIORS
    ]
    # the prior's coordinates y0 = K0^-1 x against the route's y = route_frame^-1 x: y = M y0
    M = np.linalg.inv(route_frame) @ K0
    M0 = np.linalg.inv(M)
    if linear is not None and np.all(np.isfinite(linear.solution[0, :6])):
        K_lin = _definite_intrinsics(unvech(linear.solution[0, :6]))
        if K_lin is not None:
            K_lin = M0 @ K_lin
            K_starts.append(("linear", K_lin / K_lin[2, 2]))
    if not quadric:
        assert F is not None and e is not None
        F_n = unit_rows(M.T @ F @ M, (-2, -1))
        e_n = unit_rows(e @ M0.T, (-1,))
        L, R = kruppa_blocks(F_n, e_n)
        problem = _Problem(L, R, Z, quadric=False)
        starts = [(name, _free_from_intrinsics(K, Z)) for name, K in K_starts]
        m = F.shape[0]
        dof = 2 * m - p
    else:
        assert P is not None
        G = np.eye(4)
        G[:3, :3] = M
        P_n = cameras_in_frame((M0 @ P @ G)[None], np.eye(4)[None])[0]
        y_pol = pollefeys_linear(P_n, priors)
        omega_pol = unvech(y_pol)
        planes: list[tuple[str, NDArray[np.float64], NDArray[np.float64]]] = []
        K_pol = _definite_intrinsics(omega_pol[:3, :3])
        if K_pol is not None:
            planes.append(("pollefeys", K_pol / K_pol[2, 2], plane_from_dual_quadric(omega_pol)))
        for name, K in K_starts:
            C = K @ K.T
            y = dual_quadric_from_conic(P_n[None], C[None])[0]
            planes.append((name, K, plane_from_dual_quadric(unvech(y))))
        starts = [
            (name, np.concatenate([_free_from_intrinsics(K, Z), b]))
            for name, K, b in planes
            if np.all(np.isfinite(b))
        ]
        k = P.shape[0] - 1
        dof = 5 * k - (p + 3)
        m = k
    solutions = []
    for name, theta0 in starts:
        if quadric:
            # solved in the reconstruction's frame, then again in the affine frame of that
            # solution (the plane at infinity at (0, 0, 0, 1)), where Omega*'s last column is
            # of the size of C (as selfcal.images._quadric.quadric_linear does)
            first = _Problem(*quadric_blocks(P_n[1:]), Z, quadric=True)
            theta, _, _, evals = _solve(first, theta0)
            H = affine_frame(unvech(first.vector(theta))[None], P_n[None])
            P_h = cameras_in_frame(P_n[None], H)[0]
            problem = _Problem(*quadric_blocks(P_h[1:]), Z, quadric=True)
            Hinv = np.linalg.inv(H[0])
            omega_h = Hinv @ unvech(first.vector(theta)) @ Hinv.T
            b_h = plane_from_dual_quadric(omega_h) if abs(np.linalg.det(omega_h[:3, :3])) > 0 else np.zeros(3)
            theta, cost, ok, more = _solve(problem, np.concatenate([theta[:p], b_h]))
            solutions.append((name, theta, cost, ok, evals + more, problem, H[0]))
        else:
            theta, cost, ok, evals = _solve(problem, theta0)
            solutions.append((name, theta, cost, ok, evals, problem, None))
    admissible = []
    for item in solutions:
        K = _intrinsics(item[1][:p], Z)
        admissible.append(bool(np.isfinite(item[2]) and K[0, 0] >= MIN_FOCAL and K[1, 1] >= MIN_FOCAL))
    residuals = np.array([np.sqrt(s[2] / m) if a else np.inf for s, a in zip(solutions, admissible, strict=True)])
    if not np.any(np.isfinite(residuals)):
        residuals = np.array([np.sqrt(s[2] / m) for s in solutions])
    best_value = np.min(residuals)
    near = [i for i, r in enumerate(residuals) if r <= best_value + RESIDUAL_TIE and solutions[i][3]]
    best = near[0] if near else int(np.argmin(residuals))
    name, theta, cost, converged, evals, problem, H = solutions[best]
    v = problem.vector(theta)
    v = v / np.linalg.norm(v[:6])
    rival_residual = np.inf
    rival = np.full(v.shape, np.nan)
    for i, (_, th, _, ok, _, pr, H_i) in enumerate(solutions):
        if i == best or not ok or not np.isfinite(residuals[i]):
            continue
        u = pr.vector(th)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if H is not None and H_i is not None:
                # each start's dual quadric is solved in its own affine frame: compare them in
                # the kept one's, Omega*_kept-frame = (H^-1 H_i) Omega*_i (H^-1 H_i)^T
                T = np.linalg.solve(H, H_i)
                u = vech(T @ unvech(u) @ T.T)
            u = u / np.linalg.norm(u[:6])
            # a conic part vanishing against the plane's: as far apart as can be (inf)
            apart = min(np.linalg.norm(u - v), np.linalg.norm(u + v))
        if not np.all(np.isfinite(u)):  # a start's frame at infinity: no minimum to compare
            continue
        if apart > DISTINCT_MINIMA and residuals[i] < rival_residual:
            rival_residual, rival = float(residuals[i]), u
    sv = problem.singular_values(theta)
    residual = float(np.sqrt(cost / m))
    fit = ScaleFit(
        v=v[None], residual=np.array([residual]), converged=np.array([converged]),
        iterations=np.array([evals]), start=np.array([best]), rival=rival[None],
        rival_residual=np.array([rival_residual]),
    )
    noise = np.array([float(inconsistency)])
    consistent = consistent_with(fit, noise)
    K_n = _intrinsics(theta[:p], Z)
    definite = np.array([bool(K_n[0, 0] >= MIN_FOCAL and K_n[1, 1] >= MIN_FOCAL)])
    status, family = judged_status(sv[None], fit, consistent, definite, noise, 0, m, max(dof, 1))
    # the route's frame: K = M K_n; the conic part of the solution likewise
    K_route = M @ K_n
    K_route = K_route / K_route[2, 2]
    GM = np.eye(4)
    GM[:3, :3] = M
    if quadric:
        Hm = np.eye(4) if H is None else H
        omega = Hm @ unvech(v) @ Hm.T
        solution = vech(GM @ omega @ GM.T)
        rival_route = vech(GM @ Hm @ unvech(rival) @ Hm.T @ GM.T) if np.all(np.isfinite(rival)) else rival
        L_s, R_s = problem.L, problem.R
    else:
        solution = vech(M @ unvech(v) @ M.T)
        rival_route = vech(M @ unvech(rival) @ M.T) if np.all(np.isfinite(rival)) else rival
        L_s, R_s = problem.L, problem.R
    s = block_scales(v[None], L_s[None], R_s[None])
    A = rows_normalised(L_s[None], R_s[None], s)
    ok = status == "ok"
    K_out = np.where(ok[:, None, None], K_route[None], np.nan)
    return LinearResult(
        K=K_out, valid=ok, status=status, family=family, converged=fit.converged,
        consistent=consistent, iterations=fit.iterations, residual=fit.residual,
        singular_values=sv[None], solution=np.asarray(solution, dtype=np.float64)[None],
        rival=np.asarray(rival_route, dtype=np.float64)[None], rival_residual=fit.rival_residual,
        start=(f"priors {name}",), matrix=A, scales=s,
    )

