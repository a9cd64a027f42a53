"""The scales of the self-calibration equations, estimated by solving the scale-free equations.

Each equation of the paper holds only up to an unknown scale: Kruppa's pair k (eq. (1), (2)),
``F_k C F_k^T = s_k [e'_k]_x C [e'_k]_x^T``, and the dual quadric's camera k (eq. (3), (4)),
``P_k Omega* P_k^T = s'_k C`` with ``C = Omega*[:3, :3]`` (camera 1 = ``[I | 0]``). With the
unknowns ``v = vech(C)`` or ``vech(Omega*)`` and the blocks ``L_k v``, ``R_k v`` of the
coefficient matrices (:func:`selfcal.kruppa_blocks`, :func:`selfcal.quadric_blocks`), equation
k says that the two symmetric matrices ``L_k v`` and ``R_k v`` are parallel. Its scale-free
residual is the sine of the angle between them (Frobenius inner product),

    r_k(v) = a_k / |a_k| - cos_k b_k / |b_k|,   |r_k| = sin angle(a_k, b_k),

with ``a_k = W L_k v``, ``b_k = W R_k v`` and ``W`` the isometry from vech to the Frobenius
norm (sqrt 2 on the off-diagonal entries). It does not depend on the scale of v, of any F_k,
e'_k or P_k, nor on the scales s_k, which it eliminates; it vanishes exactly for the conics
(dual quadrics) that satisfy every equation with some scales (Hartley, "Kruppa's equations
derived from the fundamental matrix", PAMI 1997, and Lourakis and Deriche's simplified Kruppa
equations eliminate the scale the same way; Triggs, "Autocalibration and the absolute
quadric", CVPR 1997, minimises the dual quadric's scale-free residual).

The scales are those of the minimiser ``v`` of ``sum_k |r_k(v)|^2`` subject to ``|vech C| = 1``
(C is not zero for any camera): each ``s_k`` is the least-squares scale ``<a_k, b_k> /
|b_k|^2`` of its equation at ``v``. The minimum is found by Levenberg-Marquardt (an exact
trust-region subproblem from the SVD of the column-scaled Jacobian, Nielsen's damping rule;
Madsen, Nielsen and Tingleff, "Methods for non-linear least squares problems", 2004, sec. 3.2)
from several starts, keeping the one of least residual: the residual is not convex, and from
one start a few percent of drawn captures end in a local minimum. At zero noise the true C
(Omega*) is a zero of the residual and, on a capture that is not critical, the only one; the
iteration converges to it quadratically, to the rounding of the data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from selfcal._fused import fused_chain, resolve_backend
from selfcal._generated_chain import MAX_COLS
from selfcal._svd import thin_svd
from selfcal._validation import EPS
from selfcal._vech import unvech

__all__ = [
    "ScaleFit",
    "block_scales",
    "fit_scale_free",
    "scale_free_residual",
    "scale_free_residuals",
    "scale_free_singular_values",
    "MAX_ITERATIONS",
]

#: The isometry from vech (c11, c12, c13, c22, c23, c33) to the Frobenius norm of the matrix.
ISO = np.array([1.0, np.sqrt(2), np.sqrt(2), 1.0, np.sqrt(2), 1.0])

#: Entries of v whose norm is fixed to 1: the conic C, the first six unknowns on both sides
#: (v = vech C for Kruppa; the upper-left block of Omega* on the quadric side). Fixing the norm
#: of C, not of all of v, keeps the quadric's trivial zero away: ``C = 0, s'_k = 0`` satisfies
#: every row of B(s') but no camera has a zero image of the absolute conic.
CONIC = slice(0, 6)

#: Cap on Levenberg-Marquardt iterations (accepted and rejected steps) from one start.
#: Measured on drawn general captures (3-8 images, 60 points): the start that wins takes a
#: median of 8 iterations at zero noise, the 99th percentile about 40; a start that has not
#: stopped by the cap is reported as not converged (it may still be kept if no start did
#: better).
MAX_ITERATIONS = 100

#: Stop rule, for a solution (zero residual): the undamped Gauss-Newton step (in the
#: column-scaled variables, where every column of the Jacobian has unit norm) is below
#: ``STEP_FLOOR_FACTOR * eps * kappa``, with ``kappa`` the condition number of the
#: column-scaled Jacobian: the residuals are computed to ~eps each, so the step is determined
#: only to ~eps kappa; the factor covers the ~6m rounded terms of each inner product. That
#: step is taken as the last one.
STEP_FLOOR_FACTOR = 256

#: Stop rule, for a least-squares minimum (noisy data): the residual's component in the range
#: of the Jacobian, ``|U^T r|`` (the square root of the decrease the Gauss-Newton step
#: predicts), is below ``STATIONARY_FACTOR * eps * |r|``: the residual is orthogonal to every
#: direction of descent to the rounding of its own entries, a stationary point (MINPACK's
#: gradient test, More et al. 1980, as a cosine). Measured at 0.5 px: the cosine falls by
#: about three orders per iteration, from 7e-10 to 1e-15 in the last step.
STATIONARY_FACTOR = 256

#: Stop rule, for a least-squares minimum whose cost cannot resolve the remaining descent: the
#: decrease the Gauss-Newton step predicts, ``|U^T r|^2``, is within the cost's rounding
#: (:data:`COST_ROUNDING_FACTOR`), so no step can be seen to lower the cost. At a minimum of
#: large residual (noisy data, ``|r|`` ~ 1e-2) the Gauss-Newton steps do not contract there
#: and, every one accepted within that rounding, they wander along the valley: measured on
#: 1,000 noisy draws of the paper's rig at 0.5 px, 12 % of the starts ran to
#: :data:`MAX_ITERATIONS` with costs equal to 1e-12 relative after 2,000 more iterations, 48 %
#: of all iterations. The point is then known only to the radius of the cost's rounding
#: (:func:`_resolution`), which the comparison of two starts' minima allows for.
RESOLVED_DECREASE = 1.0

#: Levenberg-Marquardt damping: ``mu`` times the largest squared singular value of the
#: column-scaled Jacobian; ``mu`` starts here and follows Nielsen's gain-ratio rule.
DAMPING_START = 1e-3
#: Damping above this (relative) means no descent direction was found: the step is ~1e-12 of
#: the gradient step, below any rounding floor, and the iteration stops (not converged).
DAMPING_MAX = 1e12

#: Singular values of the column-scaled Jacobian below this fraction of the largest are
#: treated as zero in the Gauss-Newton step (its minimum-norm solution): they are at the
#: rounding level of ~6m rounded terms, so the step along them is rounding noise. On a capture
#: whose solutions form a family (the dual quadric of a fixating capture, resolved afterwards
#: by the rank-3 constraint) this lets the iteration stop on the family.
TRUNCATION = 1024 * EPS

#: Two starts' residuals (root mean square sine) closer than this are the same minimum reached
#: to the rounding of the chain (sqrt(eps): half the digits); the kept start is then one whose
#: iteration met its stop rule.
RESIDUAL_TIE = float(np.sqrt(EPS))

#: Two starts' solutions farther apart than this (unit conics, Euclidean, up to sign) are two
#: minima: each iteration stops at its minimum's rounding floor (~1e-13 here), so the same
#: minimum reached twice agrees far below it, but for the radius to which a point stopped by
#: :data:`RESOLVED_DECREASE` is determined: each start's radius is added to this (measured at
#: 0.5 px on the paper's rig: 102 of 1,000 dual-quadric draws reach one minimum from two starts
#: 1e-6 to 1e-5 apart, their residuals equal to 2e-12 relative).
DISTINCT_MINIMA = 1e-6

#: A column of the residual's Jacobian whose norm is below this times sqrt(m) (m equations, each
#: contributing a change of order 1 to its unit-vector residual when v turns by a unit angle)
#: is a direction in which the residual does not move at all: it is left at its size, not
#: scaled to unit norm with the others, and counts towards the family of solutions. Measured:
#: ~1e-13 for the conic's directions on a pure translation (every conic solves it), at least
#: 0.8 on drawn general captures.
DEAD_COLUMN = float(np.sqrt(EPS))

#: A solution whose conic C has eigenvalues of one sign but more than this factor apart (in
#: normalised coordinates) is no camera's: the conic of a camera of focal length f (in units
#: of the image size) has eigenvalues ~f^2, f^2 and 1, so this is f < 1e-3, a field of view
#: above 179.8 degrees. It is the rank-1 conic ``p p^T`` of a point, which solves the
#: equations when every optical axis passes through one point (all cameras see it at their
#: principal point): measured residual 6e-17 on such a draw, below the true conic's. Such a
#: minimum, or one whose conic is not definite (the equations do not know that C = K K^T),
#: is neither kept, while a start reached a camera's conic, nor counted as a rival.
DEGENERATE_CONIC = 1e-6

#: A step is accepted when it lowers the cost, or raises it by no more than the cost's own
#: rounding (each residual is a difference of unit vectors, computed to ~eps): at the rounding
#: floor the cost cannot tell steps apart.
COST_ROUNDING_FACTOR = 64


@dataclass(frozen=True)
class ScaleFit:
    """The minimiser of the scale-free residual, batched over problems.

    Attributes
    ----------
    v : ndarray (T, c)
        ``vech C`` (c = 6) or ``vech Omega*`` (c = 10) with ``|vech C| = 1``: the start of least
        residual after its iteration.
    residual : ndarray (T,)
        Its scale-free residual: the root mean square over the equations of the sine of the
        angle between their two sides (0 for an exact solution).
    converged : ndarray (T,) of bool
        The kept start's iteration met a stop rule (:data:`STEP_FLOOR_FACTOR`,
        :data:`STATIONARY_FACTOR`, :data:`RESOLVED_DECREASE`).
    iterations : ndarray (T,) of int
        Its iterations.
    start : ndarray (T,) of int
        Index of the kept start.
    rival : ndarray (T, c)
        The best of the other minima the starts' iterations stopped at (NaN when every start
        that met its stop rule reached the kept one, :data:`DISTINCT_MINIMA`).
    rival_residual : ndarray (T,)
        Its residual (inf when there is none).
    """

    v: NDArray[np.float64]
    residual: NDArray[np.float64]
    converged: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    start: NDArray[np.int64]
    rival: NDArray[np.float64]
    rival_residual: NDArray[np.float64]


def _sides(
    v: NDArray[np.float64], L: NDArray[np.float64], R: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``W L_k v`` and ``W R_k v`` (..., m, 6) for v (..., c), L and R (..., m, 6, c)."""
    a = np.einsum("...kic,...c->...ki", L, v) * ISO
    b = np.einsum("...kic,...c->...ki", R, v) * ISO
    return a, b


def block_scales(v: NDArray[np.float64], L: NDArray[np.float64], R: NDArray[np.float64]) -> NDArray[np.float64]:
    """The least-squares scale ``<a_k, b_k> / |b_k|^2`` (Frobenius) of every equation (..., m)."""
    a, b = _sides(v, L, R)
    return np.einsum("...ki,...ki->...k", a, b) / np.einsum("...ki,...ki->...k", b, b)


def _chain_residuals(
    v: NDArray[np.float64], L: NDArray[np.float64], R: NDArray[np.float64], jacobian: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None] | None:
    """The fused chain's residuals (and Jacobian) on the C backend (the NumPy operations in
    their order, one problem at a time: the same values to the rounding of the sums); None
    where it does not serve (the NumPy backend, shapes that broadcast, object arrays)."""
    if (
        v.dtype != np.float64 or L.dtype != np.float64 or R.dtype != np.float64
        or L.shape != R.shape or L.shape[:-3] != v.shape[:-1] or v.shape[-1] > MAX_COLS
        or resolve_backend(None) != "c"
    ):
        return None
    return fused_chain().scale_free(v, L, R, jacobian=jacobian)


def _unit_sides(
    v: NDArray[np.float64], L: NDArray[np.float64], R: NDArray[np.float64]
) -> tuple[NDArray[np.float64], ...]:
    """The unit sides ``a_k / |a_k|``, ``b_k / |b_k|``, their norms, cosines and the
    residuals ``r_k`` (see :func:`scale_free_residuals`)."""
    a, b = _sides(v, L, R)
    with np.errstate(invalid="ignore", divide="ignore"):
        na = np.linalg.norm(a, axis=-1, keepdims=True)
        nb = np.linalg.norm(b, axis=-1, keepdims=True)
        ah, bh = a / na, b / nb
    cos = np.sum(ah * bh, axis=-1, keepdims=True)
    return ah, bh, na, nb, cos, ah - cos * bh


def scale_free_residuals(
    v: NDArray[np.float64], L: NDArray[np.float64], R: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The scale-free residuals and their Jacobian (see the module docstring).

    Parameters
    ----------
    v : ndarray (..., c)
    L, R : ndarray (..., m, 6, c)
        The two sides' blocks of every equation.

    Returns
    -------
    r : ndarray (..., m, 6)
        ``a_k / |a_k| - cos_k b_k / |b_k|`` (NaN where a side vanishes).
    J : ndarray (..., m, 6, c)
        ``d r / d v``.
    """
    chained = _chain_residuals(v, L, R, jacobian=True)
    if chained is not None:
        r_c, J_c = chained
        assert J_c is not None
        return r_c, J_c
    ah, bh, na, nb, cos, r = _unit_sides(v, L, R)
    WL = L * ISO[:, None]
    WR = R * ISO[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        # d ah = (I - ah ah^T) W L / |a|, likewise for bh
        dah = (WL - ah[..., None] * np.einsum("...ki,...kic->...kc", ah, WL)[..., None, :]) / na[..., None]
        dbh = (WR - bh[..., None] * np.einsum("...ki,...kic->...kc", bh, WR)[..., None, :]) / nb[..., None]
    dcos = np.einsum("...ki,...kic->...kc", bh, dah) + np.einsum("...ki,...kic->...kc", ah, dbh)
    J = dah - cos[..., None] * dbh - bh[..., None] * dcos[..., None, :]
    return r, J


def scale_free_residual(v: NDArray[np.float64], L: NDArray[np.float64], R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Root mean square over the equations of the sine between their two sides (...,)."""
    r, _ = scale_free_residuals(v, L, R)
    return np.sqrt(np.mean(np.sum(r * r, axis=-1), axis=-1))


def _normalised(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v[..., CONIC], axis=-1, keepdims=True)


def _tangent_basis(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal basis (..., c, c - 1) of the tangent space of ``|v[CONIC]| = 1`` at v.

    The conic part: columns 2..6 of the Householder reflection taking ``u = v[CONIC]`` to a
    multiple of e_1 (orthonormal and orthogonal to u); the other entries are free.
    """
    c = v.shape[-1]
    u = v[..., CONIC] / np.linalg.norm(v[..., CONIC], axis=-1, keepdims=True)
    w = u.copy()
    w[..., 0] += np.where(u[..., 0] >= 0, 1.0, -1.0)
    H = np.eye(6) - 2 * w[..., :, None] * w[..., None, :] / np.sum(w * w, axis=-1)[..., None, None]
    B = np.zeros(v.shape[:-1] + (c, c - 1))
    B[..., :6, :5] = H[..., :, 1:]
    B[..., 6:, 5:] = np.eye(c - 6)
    return B


def _flat(r: NDArray[np.float64], J: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Residuals (P, 6m) and Jacobian (P, 6m, c) of problems (P, m, 6, ...)."""
    P = r.shape[0]
    return r.reshape(P, -1), J.reshape(P, -1, J.shape[-1])


def _resolution(
    rounding: NDArray[np.float64], least: NDArray[np.float64], whole: NDArray[np.bool_], D: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Radius (P,) in v of the points whose cost the linear model puts within ``rounding`` of
    the stopping point's: ``|J_t d|^2 <= rounding`` with ``J_t = (J_t / D) D`` gives ``|d| <=
    sqrt(rounding) / (S_min D_min)``, ``least`` = S_min the least kept singular value of the
    column-scaled Jacobian; infinite unless every singular value is kept (``whole``; else a
    family: the point along it is not determined)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = np.sqrt(rounding) / (least * np.min(D, axis=-1))
    return np.where(whole, radius, np.inf)


def _trial(
    v: NDArray[np.float64], B: NDArray[np.float64], scaled: NDArray[np.float64],
    D: NDArray[np.float64], L: NDArray[np.float64], R: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The point after a step (column-scaled variables), its residuals and cost (the Jacobian
    is computed only where the step is kept)."""
    scaled = np.where(np.isfinite(scaled), scaled, 0.0)
    v_new = _normalised(v + np.einsum("pab,pb->pa", B, scaled / D))
    chained = _chain_residuals(v_new, L, R, jacobian=False)
    r_new = (chained[0] if chained is not None else _unit_sides(v_new, L, R)[-1]).reshape(v_new.shape[0], -1)
    cost_new = np.sum(r_new * r_new, axis=-1)
    return v_new, r_new, np.where(np.isfinite(cost_new), cost_new, np.inf)


def _levenberg_marquardt(
    L: NDArray[np.float64], R: NDArray[np.float64], v0: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_], NDArray[np.int64], NDArray[np.float64]]:
    """Minimise ``sum |r_k|^2`` over v for every problem: v0 (P, c), L and R (P, m, 6, c).

    Every iteration tries the Gauss-Newton step and the damped step and keeps the one of
    lower cost: near a solution the Gauss-Newton step converges quadratically, while
    Nielsen's rule lowers the damping by at most a factor 3 a step and, in a narrow valley
    (condition numbers ~1e4 in pixel coordinates), holds it above the valley's curvature for
    hundreds of steps (measured: 5 % decrease a step at 0.65 gain).

    Returns the last accepted v, its cost, whether the stop rule was met, the iterations, and
    the radius within which the stopping point is determined (:func:`_resolution`; NaN where
    no stop rule was met).
    """
    P, c = v0.shape
    v = _normalised(v0)
    r, J = _flat(*scale_free_residuals(v, L, R))
    cost = np.sum(r * r, axis=-1)
    cost = np.where(np.isfinite(cost), cost, np.inf)
    mu = np.full(P, DAMPING_START)
    nu = np.full(P, 2.0)
    converged = np.zeros(P, dtype=bool)
    stopped = ~np.isfinite(cost)
    iterations = np.zeros(P, dtype=np.int64)
    resolution = np.full(P, np.nan)
    for _ in range(MAX_ITERATIONS):
        idx = np.flatnonzero(~(converged | stopped))
        if idx.size == 0:
            break
        iterations[idx] += 1
        # the active problems' blocks, gathered once for the iteration's two trials (no copy
        # while every problem is active)
        Li, Ri = (L, R) if idx.size == P else (L[idx], R[idx])
        B = _tangent_basis(v[idx])
        Jt = J[idx] @ B
        D = np.linalg.norm(Jt, axis=-2)
        D = np.where(D > 0, D, 1.0)
        U, S, Vt = thin_svd(Jt / D[:, None, :])
        assert U is not None
        Ur = np.einsum("pri,pr->pi", U, r[idx])
        kept = S > TRUNCATION * S[:, :1]
        least = np.min(np.where(kept, S, np.inf), axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = S[:, 0] / least
            gauss_newton = -np.einsum("pij,pi->pj", Vt, np.where(kept, Ur / S, 0.0))
        rounding = COST_ROUNDING_FACTOR * EPS * (np.sqrt(cost[idx]) + EPS)
        last = (
            (np.linalg.norm(gauss_newton, axis=-1) <= STEP_FLOOR_FACTOR * EPS * kappa)
            | (np.linalg.norm(Ur, axis=-1) <= STATIONARY_FACTOR * EPS * np.sqrt(cost[idx]))
            | (np.sum(Ur * Ur, axis=-1) <= RESOLVED_DECREASE * rounding)
        )
        damped = -np.einsum("pij,pi->pj", Vt, Ur * S / (S**2 + mu[idx, None] * S[:, :1] ** 2))
        gn = _trial(v[idx], B, gauss_newton, D, Li, Ri)
        dm = _trial(v[idx], B, damped, D, Li, Ri)
        take_gn = last | (gn[2] <= dm[2])
        v_new, r_new, cost_new = (
            np.where(take_gn[(slice(None),) + (None,) * (a.ndim - 1)], a, b) for a, b in zip(gn, dm, strict=True)
        )
        accept = cost_new <= cost[idx] + rounding
        # Nielsen's rule on the damped step's gain ratio; a Gauss-Newton success lowers it by 3
        moved = S * np.einsum("pij,pj->pi", Vt, np.where(np.isfinite(damped), damped, 0.0))
        predicted = -(2 * np.sum(Ur * moved, axis=-1) + np.sum(moved**2, axis=-1))
        with np.errstate(divide="ignore", invalid="ignore"):
            gain = (cost[idx] - dm[2]) / predicted
        good = (dm[2] <= cost[idx] + rounding) & (predicted > 0) & (gain > 0)
        factor = np.maximum(1 / 3, 1 - (2 * np.where(good, gain, 0.0) - 1) ** 3)
        mu_idx = np.where(accept & take_gn, mu[idx] / 3, np.where(good, mu[idx] * factor, mu[idx] * nu[idx]))
        nu[idx] = np.where(accept, 2.0, nu[idx] * 2)
        mu[idx] = mu_idx
        keep = idx[accept]
        v[keep], r[keep], cost[keep] = v_new[accept], r_new[accept], cost_new[accept]
        if keep.size:
            J[keep] = _flat(*scale_free_residuals(v[keep], Li[accept], Ri[accept]))[1]
        converged[idx[last]] = True
        resolution[idx[last]] = _resolution(rounding[last], least[last], np.all(kept[last], axis=-1), D[last])
        stopped[idx[~last & ~accept & (mu_idx > DAMPING_MAX)]] = True
    return v, cost, converged, iterations, resolution


def scale_free_singular_values(
    v: NDArray[np.float64], L: NDArray[np.float64], R: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Singular values (T, c - 1), largest first, of the scale-free residual's Jacobian at v
    (T, c) on the tangent space of ``|vech C| = 1``, its columns scaled to unit norm (so that
    the units of the unknowns do not count) but for those in which the residual does not move
    (:data:`DEAD_COLUMN`), which stay 0: as many at the rounding level as the solutions'
    family has dimensions at a solution (none on a capture that determines it)."""
    _, J = _flat(*scale_free_residuals(v, L, R))
    Jt = np.where(np.isfinite(J), J, 0.0) @ _tangent_basis(v)
    D = np.linalg.norm(Jt, axis=-2, keepdims=True)
    alive = D > DEAD_COLUMN * np.sqrt(L.shape[-3])
    scaled = np.where(alive, Jt / np.where(alive, D, 1.0), 0.0)
    return np.asarray(np.linalg.svd(scaled, compute_uv=False), dtype=np.float64)


def _admissible(v: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether the conic ``v[CONIC]`` of every solution (P, c) can be a camera's: definite
    (eigenvalues of one sign) and not degenerate (:data:`DEGENERATE_CONIC`)."""
    w = np.linalg.eigvalsh(unvech(v[..., CONIC]))
    magnitude = np.abs(w)
    one_sign = (w.min(axis=-1) > 0) | (w.max(axis=-1) < 0)
    return np.asarray(one_sign & (magnitude.min(axis=-1) >= DEGENERATE_CONIC * magnitude.max(axis=-1)), dtype=bool)


def fit_scale_free(
    L: NDArray[np.float64], R: NDArray[np.float64], starts: NDArray[np.float64]
) -> ScaleFit:
    """The minimiser of the scale-free residual from several starts (module docstring).

    Parameters
    ----------
    L, R : ndarray (T, m, 6, c)
        The blocks of the m equations of T problems (c = 6: Kruppa, c = 10: dual quadric).
    starts : ndarray (T, S, c)
        S starts per problem (any scale; ``vech C`` must not vanish).

    Returns
    -------
    ScaleFit
        The start of least residual after its iteration (of those within
        :data:`RESIDUAL_TIE` of it, the first whose iteration met its stop rule), among the
        camera conics (definite, not degenerate: :data:`DEGENERATE_CONIC`) where a start
        reached one.
    """
    T, S, c = starts.shape
    m = L.shape[-3]
    Lp = np.broadcast_to(L[:, None], (T, S) + L.shape[1:]).reshape((T * S,) + L.shape[1:])
    Rp = np.broadcast_to(R[:, None], (T, S) + R.shape[1:]).reshape((T * S,) + R.shape[1:])
    v, cost, converged, iterations, resolution = _levenberg_marquardt(Lp, Rp, starts.reshape(T * S, c))
    cost = cost.reshape(T, S)
    residual = np.sqrt(cost / m)
    # a camera's conic only (definite, not degenerate), unless no start reached one
    admissible = _admissible(v).reshape(T, S)
    any_admissible = np.any(admissible & np.isfinite(residual), axis=1, keepdims=True)
    residual = np.where(admissible | ~any_admissible, residual, np.inf)
    converged = converged.reshape(T, S)
    # the first converged start among those within RESIDUAL_TIE of the lowest, else the lowest
    good = converged & (residual <= np.min(residual, axis=1, keepdims=True) + RESIDUAL_TIE)
    best = np.where(np.any(good, axis=1), np.argmax(good, axis=1), np.argmin(residual, axis=1))
    rows = np.arange(T)
    finite = np.isfinite(residual[rows, best])
    pick = rows * S + best
    kept = v.reshape(T, S, c)[rows, best]
    u = v.reshape(T, S, c)
    apart = np.minimum(
        np.linalg.norm(u - kept[:, None], axis=-1), np.linalg.norm(u + kept[:, None], axis=-1)
    )
    # a rival is another minimum: a start whose iteration stopped at a stationary point farther
    # from the kept one than the two stopping points are determined (0 where not determined)
    known = np.nan_to_num(resolution.reshape(T, S), nan=0.0)
    with np.errstate(over="ignore"):  # two radii near the largest float: no rival
        reach = DISTINCT_MINIMA + known + known[rows, best][:, None]
    other = np.where((apart > reach) & converged & admissible, residual, np.inf)
    second = np.argmin(other, axis=1)
    rival_residual = other[rows, second]
    rival = np.where(np.isfinite(rival_residual)[:, None], u[rows, second], np.nan)
    return ScaleFit(
        v=v[pick],
        residual=np.where(finite, residual[rows, best], np.nan),
        converged=converged[rows, best] & finite,
        iterations=iterations[pick],
        start=best.astype(np.int64),
        rival=rival,
        rival_residual=rival_residual,
    )
