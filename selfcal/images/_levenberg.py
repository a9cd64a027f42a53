"""The Levenberg-Marquardt iteration of the metric bundle adjustment, for many draws at once.

Hartley and Zisserman, "Multiple View Geometry", 2nd ed., appendix A6.2 (Marquardt's scaling:
the damping times the diagonal of the column-scaled normal equations) with Nielsen's update of
the damping (Madsen, Nielsen and Tingleff, "Methods for non-linear least squares problems",
2004, sec. 3.2), every step from the reduced camera system (:mod:`selfcal.images._schur`). The
iterates of T draws of one capture are stacked and iterated together; each draw keeps its own
damping, its own visibility, its own floor and stops by its own rule, so each ends where its
own iteration would (:mod:`selfcal.images._bundle` states the results). The gauge is the
fixed one: camera 1 = ``[I | 0]``, ``|t_2| = 1``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from selfcal._validation import EPS
from selfcal.images._schur import (
    PARAMS,
    NormalSystem,
    free_slots,
    jacobian_blocks,
    newton_step,
    normal_system,
    project,
    quadratic_form,
    rotations_from_vectors,
    schur_step,
    tangent_bases,
)
from selfcal.images._schur_root import (
    singular_value_range,
    square_root,
)

__all__ = [
    "MAX_ITERATIONS",
    "STEP_FLOOR_FACTOR",
    "PRECHECK_RTOL",
    "DAMPING_START",
    "DAMPING_MIN",
    "DAMPING_MAX",
    "COST_ROUNDING_FACTOR",
    "Iterates",
    "apply_steps",
    "residuals",
    "scaled_singular_values",
    "levenberg_marquardt",
]

#: Cap on Levenberg-Marquardt iterations (accepted and rejected steps). Measured at 0.5 px
#: noise from the linear Kruppa start: median 14 iterations (OTHER_RIG of
#: :mod:`selfcal.beyond._scene`) and 28 (PAPER_RIG), one start 23 % off in f took 112; starts
#: off by more than ~60 % in f end in other minima, which a cap of 1000 does not change. A run
#: that has not stopped by the cap is reported as not converged.
MAX_ITERATIONS = 200

#: Stop rule: the undamped Gauss-Newton step, each parameter's change measured in pixels (the
#: step times the Jacobian's column norm), is below ``STEP_FLOOR_FACTOR * eps * kappa * max |x|``
#: (max |x| over the seen coordinates), and it is taken as the last step. ``eps * max |x|`` is
#: the rounding of a projected pixel; the conditioning ``kappa`` of the column-scaled Jacobian
#: carries it into the parameters (the rounding floor of the steps measured at the minimum:
#: ~0.1 eps kappa max |x|); the factor leaves room for the ~sqrt(2 n N) rounded terms of each
#: normal equation. Gauss-Newton
#: contracts the remaining error by the residuals' relative curvature (measured 1e-3 .. 4e-2 per
#: step at 0.5 px), so after that step the estimate is within ~10 eps kappa max |x| of the
#: minimum.
STEP_FLOOR_FACTOR = 256

#: The conditioning needed by the stop rule (the extreme singular values of the scaled
#: Jacobian) is computed only once a step is below ``sqrt(eps) * max |x|``: far above any floor
#: the rule cannot fire. It is kept for the later iterates while they stay within this
#: distance (the sum of the step sizes since) of the one it was computed at: the Jacobian, and
#: with it the condition number, then changes by ~1e-8 relative, nothing next to the factor
#: of :data:`STEP_FLOOR_FACTOR`.
PRECHECK_RTOL = float(np.sqrt(EPS))

#: Levenberg-Marquardt damping (Marquardt's scaling: ``lambda`` times the diagonal of
#: ``J^T J``, H&Z A6.2) at the start; it then follows Nielsen's gain-ratio rule.
DAMPING_START = 1e-3
#: Floor of the damping: below ~eps relative to the unit diagonal it no longer changes the step.
DAMPING_MIN = EPS
#: Damping above this (relative to the unit diagonal) means no descent direction was found:
#: the step is ~1e-12 of the gradient step, below any rounding floor.
DAMPING_MAX = 1e12

#: A step is accepted when it lowers the cost ``||r||^2``, or raises it by no more than the
#: cost's own rounding: every residual is a difference of pixels of magnitude <= max |x|, so
#: it carries ~eps max |x| of rounding and the cost ``2 ||r|| sqrt(m) eps max |x|`` (m
#: residuals, ``2 n N`` when every point is seen in every image); the factor 4 covers the few
#: operations of a projection. Near the minimum the cost cannot
#: resolve steps above the rounding floor of the parameters (its change is quadratic in the
#: step), so this rounding, not eps times the cost, decides there.
COST_ROUNDING_FACTOR = 4


def apply_steps(
    theta: NDArray[np.float64],
    R: NDArray[np.float64],
    t: NDArray[np.float64],
    X: NDArray[np.float64],
    step_c: NDArray[np.float64],
    step_p: NDArray[np.float64],
    basis: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Apply gauge-fixed steps of T draws: camera steps (T, P_c) in the fixed gauge's slots
    (:func:`selfcal.images._schur.free_slots`), point steps (T, N, 3); the intrinsics' step
    through ``basis`` (T, 5, 5) where priors hold or tie them."""
    T, n = R.shape[:2]
    slots = np.zeros((T, PARAMS + 6 * n))
    slots[:, free_slots(n, "fixed")] = step_c
    cam = slots[:, PARAMS:].reshape(T, n, 6)
    R = rotations_from_vectors(cam[..., :3]) @ R
    t2 = t[:, 1] + np.einsum("tab,tb->ta", tangent_bases(t[:, 1]), cam[:, 1, 3:5])
    t = t + cam[..., 3:]
    t[:, 1] = t2 / np.linalg.norm(t2, axis=-1, keepdims=True)
    if basis is not None:
        return theta + np.einsum("tab,tb->ta", basis, slots[:, :PARAMS]), R, t, X + step_p
    return theta + slots[:, :PARAMS], R, t, X + step_p


@dataclasses.dataclass
class Iterates:
    """The iterates of T draws."""

    theta: NDArray[np.float64]  # (T, 5)
    R: NDArray[np.float64]  # (T, n, 3, 3)
    t: NDArray[np.float64]  # (T, n, 3)
    X: NDArray[np.float64]  # (T, N, 3), zero where a point is not kept
    basis: NDArray[np.float64] | None = None  # (T, 5, 5): the priors' (jacobian_blocks)


def residuals(
    theta: NDArray[np.float64],
    R: NDArray[np.float64],
    t: NDArray[np.float64],
    X: NDArray[np.float64],
    x: NDArray[np.float64],
    seen: NDArray[np.bool_],
) -> NDArray[np.float64]:
    """Projected minus observed pixels (T, n, N, 2), zero where unseen (x zero there too)."""
    pix, _, _ = project(theta, R, t, X, seen)
    return np.where(seen[..., None], pix - x, 0.0)


def _basis(s: Iterates, idx: NDArray[np.intp]) -> NDArray[np.float64] | None:
    return None if s.basis is None else s.basis[idx]


def _system(s: Iterates, idx: NDArray[np.intp], r: NDArray[np.float64], seen: NDArray[np.bool_],
            kept: NDArray[np.bool_]) -> NormalSystem:
    blocks = jacobian_blocks(s.theta[idx], s.R[idx], s.t[idx], s.X[idx], seen[idx], basis=_basis(s, idx))
    return normal_system(blocks, r[idx], free_slots(s.R.shape[1], "fixed"), kept[idx])


def scaled_singular_values(
    s: Iterates, idx: NDArray[np.intp], seen: NDArray[np.bool_], kept: NDArray[np.bool_]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Largest and smallest singular values of the column-scaled, gauge-fixed Jacobians of the
    draws ``idx`` at their iterates."""
    blocks = jacobian_blocks(s.theta[idx], s.R[idx], s.t[idx], s.X[idx], seen[idx], basis=_basis(s, idx))
    free = free_slots(s.R.shape[1], "fixed")
    system = normal_system(blocks, np.zeros(seen[idx].shape + (2,)), free, kept[idx])
    return singular_value_range(square_root(blocks, free, system.dc, system.dp, seen[idx]), kept[idx])


def _largest(step_c: NDArray[np.float64], step_p: NDArray[np.float64]) -> NDArray[np.float64]:
    """max |step| of each draw (NaN when the step is)."""
    T = step_c.shape[0]
    both = np.concatenate([np.abs(step_c), np.abs(step_p).reshape(T, 3 * step_p.shape[1])], axis=1)
    return np.asarray(np.max(both, axis=1), dtype=np.float64)


def levenberg_marquardt(
    x: NDArray[np.float64],
    seen: NDArray[np.bool_],
    kept: NDArray[np.bool_],
    s: Iterates,
    cap: int,
) -> tuple[NDArray[np.float64], NDArray[np.int_], NDArray[np.bool_]]:
    """Levenberg-Marquardt of T draws at once, each with its own damping, floor and stop (the
    rules of the single adjustment, draw by draw); updates ``s`` in place and returns the
    residuals (T, n, N, 2), the iterations and the stop flags (T,)."""
    T = x.shape[0]
    scale = np.max(np.abs(x), axis=(1, 2, 3))
    m = 2 * seen.sum(axis=(1, 2))
    r = residuals(s.theta, s.R, s.t, s.X, x, seen)
    cost = np.einsum("tkja,tkja->t", r, r)
    damping, growth = np.full(T, DAMPING_START), np.full(T, 2.0)
    converged, accepted = np.zeros(T, dtype=bool), np.ones(T, dtype=bool)
    iterations = np.zeros(T, dtype=int)
    floor = np.full(T, np.nan)  # NaN: not computed near the current iterate
    moved = np.zeros(T)  # the scaled distance travelled since the floor was computed
    system: NormalSystem | None = None
    while True:
        act = np.flatnonzero((iterations < cap) & ~converged & (damping <= DAMPING_MAX))
        if act.size == 0:
            break
        fresh = act[accepted[act]]
        if fresh.size:
            update = _system(s, fresh, r, seen, kept)
            if system is None:
                system = NormalSystem(*(np.zeros((T,) + getattr(update, f.name).shape[1:])
                                        for f in dataclasses.fields(update)))
            system.put(fresh, update)
            floor[fresh[moved[fresh] > PRECHECK_RTOL * scale[fresh]]] = np.nan
        assert system is not None
        iterations[act] += 1
        sub = system.take(act)
        lam = damping[act]
        step_c, step_p = schur_step(sub, lam)
        size = _largest(step_c, step_p)
        pre = np.isnan(floor[act]) & (size <= PRECHECK_RTOL * scale[act])
        if np.any(pre):
            idx = act[pre]
            largest, smallest = scaled_singular_values(s, idx, seen, kept)
            with np.errstate(divide="ignore"):
                kappa = np.where(smallest > 0, largest / smallest, np.inf)
            floor[idx] = STEP_FLOOR_FACTOR * EPS * scale[idx] * kappa
            moved[idx] = 0.0
        # a damped step may be shorter than the Gauss-Newton step: the floor is reached when
        # the undamped step is at the floor; it is taken as the last step (a step the cost
        # cannot resolve leaves the estimate where it is, at the floor as well)
        near = np.flatnonzero(~np.isnan(floor[act]) & (size <= floor[act]))
        if near.size:
            newton_c, newton_p = newton_step(sub.take(near))
            final = _largest(newton_c, newton_p) <= floor[act[near]]
            chosen = near[final]
            step_c[chosen], step_p[chosen] = newton_c[final], newton_p[final]
            converged[act[chosen]] = True
        theta, R, t, X = apply_steps(
            s.theta[act], s.R[act], s.t[act], s.X[act], step_c / sub.dc, step_p / sub.dp, _basis(s, act)
        )
        new_r = residuals(theta, R, t, X, x[act], seen[act])
        new_cost = np.einsum("tkja,tkja->t", new_r, new_r)
        rounding = COST_ROUNDING_FACTOR * EPS * scale[act] * np.sqrt(cost[act] * m[act])
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(new_cost) & (new_cost <= cost[act] + rounding)
        linear, quad = quadratic_form(sub, step_c, step_p)
        predicted = -(2 * linear + quad)
        with np.errstate(divide="ignore", invalid="ignore"):
            # a decrease the cost cannot resolve: the linear model is trusted at this scale
            gain = np.where(predicted > rounding, (cost[act] - new_cost) / predicted, 1.0)
        # Nielsen's update (Madsen, Nielsen and Tingleff, "Methods for non-linear least squares
        # problems", 2004, sec. 3.2): smooth in the gain ratio
        lowered = np.maximum(lam * np.maximum(1 / 3, 1 - (2 * gain - 1) ** 3), DAMPING_MIN)
        damping[act] = np.where(ok, lowered, lam * growth[act])
        growth[act] = np.where(ok, 2.0, 2 * growth[act])
        accepted[act] = ok
        took = act[ok]
        s.theta[took], s.R[took], s.t[took], s.X[took] = theta[ok], R[ok], t[ok], X[ok]
        r[took], cost[took] = new_r[ok], new_cost[ok]
        moved[took] += _largest(step_c[ok], step_p[ok])
    return r, iterations, converged
