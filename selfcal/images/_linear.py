"""The linear self-calibration steps from estimated epipolar geometry or a projective
reconstruction, with the scale factors estimated (not given, unlike the paper's section 3.3).

Each step has two stages:

1. **The scales.** The scale-free equations are solved (:mod:`selfcal.images._scales`): the
   conic C (Kruppa, eq. (1), (2)) or the dual quadric Omega* (eq. (3), (4)) that minimises the
   sum over the equations of the squared sine between their two sides, from several starts,
   keeping the least residual. Each equation's scale is then its least-squares scale there.
2. **The paper's linear step at those scales.** ``x`` = the null vector of the row-normalised
   ``A(s)`` (Kruppa), or ``y`` = that of the row-normalised ``B(s')`` followed by the rank-3
   projection of Omega* (the eigenvalue of least magnitude set to 0), and K from C.

At zero noise the scales of stage 1 are the true ones on every capture that is not critical,
so stage 2 returns the true K to the rounding of the data. A capture whose scale-free equations
have a family of solutions (a critical motion: the residual's Jacobian is singular there) or
whose best solution does not fit the data within their noise is reported, not solved.

The dual-quadric step lives in :mod:`selfcal.images._quadric`.

Starts. Kruppa: the conics ``diag(f^2, f^2, 1)`` of a camera with focal length ``f`` (times
``K0``, the route's prior: Pollefeys' ``K_N`` in pixels, I in normalised coordinates) for every
``f`` of :data:`FOCAL_PRIORS`. Dual quadric: Pollefeys' linear equations (zero skew, principal
point at the centre, unit aspect, focal length ``f``, as soft weighted constraints; Pollefeys et
al., IJCV 2004, sec. 5.3) for every ``f`` of :data:`FOCAL_PRIORS`, and the dual quadric of the
conic that solves the scale-free Kruppa equations of the reconstruction's own cameras (the plane
at infinity and the scales then follow by linear least squares).

The "normalised" variants run the same code in Pollefeys' normalised image coordinates
``x_N = K_N^-1 x`` (``F_N = K_N^T F K_N``, ``e'_N = K_N^-1 e'``, ``P_N = K_N^-1 P``) and map
the result back, ``C = K_N C_N K_N^T``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._calibrate import intrinsics_from_conic
from selfcal._matrices import PURE_TRANSLATION_TOL, kruppa_blocks
from selfcal._svd import thin_svd
from selfcal._validation import EPS, as_array
from selfcal._vech import unvech, vech
from selfcal.images._scales import (
    ScaleFit,
    block_scales,
    fit_scale_free,
    scale_free_singular_values,
)

__all__ = [
    "LinearResult",
    "consistent_with",
    "conic_congruence",
    "inconsistency_of",
    "intrinsics_error",
    "judged_status",
    "kruppa_linear",
    "kruppa_scale_fit",
    "quadric_congruence",
    "rows_normalised",
    "signed_null_vector",
    "unit_rows",
    "vanishing_rows",
    "FOCAL_PRIORS",
    "RESIDUAL_FLOOR",
    "RESIDUAL_NOISE_FACTOR",
    "FAMILY_GAP",
    "NEAR_CRITICAL_MARGIN",
    "STATUSES",
]

#: Why a linear step gave no K (``LinearResult.status``), in the order they are judged.
STATUSES = (
    "ok", "critical", "near-critical", "ambiguous", "not converged", "inconsistent",
    "not definite",
)

#: Focal lengths of the starts, relative to the prior's (Pollefeys' ``w + h``): a factor 2
#: apart, they put every focal length from ~0.18 to ~2.8 (w + h) (a 14 mm to a 170 mm lens on a
#: full-frame sensor) within a factor sqrt(2) of a start. Measured on drawn general captures
#: (3-8 images, focal lengths 0.28-1.1 (w + h)): from the single start f = 1 the Kruppa step
#: ends in a local minimum on 2 % of them, the quadric step on 12 %; from these four starts
#: (and, for the quadric, the Kruppa conic's start) on none.
FOCAL_PRIORS = (0.25, 0.5, 1.0, 2.0)


#: A scale-free residual (root mean square sine) below sqrt(eps) is at the rounding level of
#: the chain: measured at zero noise on drawn general captures, the true solution's residual is
#: 1e-14 .. 2e-13, the local minima's above 1e-6.
RESIDUAL_FLOOR = float(np.sqrt(EPS))

#: With noise, the solution fits the data when its residual is at most this many times the
#: data's inconsistency: the root mean square of Wedin's relative perturbation of the null
#: vectors the equations come from, ``sigma_min / sigma_(c-1)`` of the Hartley-normalised
#: eight-point systems of the pairs (Kruppa, :func:`selfcal.images.epipolar_inconsistency`)
#: or of the resection systems of cameras 2..n (dual quadric, :func:`selfcal.images.
#: resection_inconsistency`). Measured on 450 drawn general captures at 0.1 to 2 px: the
#: minimum's residual is a median 0.53 (Kruppa) and 0.94 (dual quadric) times the
#: inconsistency, at most 1.48 and 3.15, so a factor 5 leaves margin; a residual far above
#: it is no solution of the equations.
RESIDUAL_NOISE_FACTOR = 5.0

#: The scale-free equations' solutions form a family (a critical capture) when singular values
#: of their Jacobian at the solution fall below this fraction of the largest (columns scaled to
#: unit norm, normalised coordinates): measured on drawn captures of the critical families at
#: zero noise, 2e-17 to 5e-12; one microradian out of a family (departure 1e-6), above 3e-7.
#: sqrt(eps) lies between: a family to half the digits counts as one.
FAMILY_GAP = float(np.sqrt(EPS))

#: A capture is near-critical for the scale-free equations when the gap that separates their
#: solution from a family (the smallest singular value over the largest) is at most this many
#: times the data's inconsistency: the noise then can close it (Wedin: the solution moves by
#: ~ inconsistency / gap). Measured on 1,920 drawn captures per route near the fixating,
#: orbital and planar families and general ones at 0.1 to 2 px: with inconsistency / gap in
#: [0.5, 1) the median error of K is 33 % (Kruppa) and 40 % (dual quadric), in [1, 2) 57 % and
#: 90 %, above 5 96 % and 100 %, against 0.5 % and 0.4 % below 0.03: from a gap as small as
#: the noise on, K is of the size of its own error.
NEAR_CRITICAL_MARGIN = 1.0

#: The data cannot choose between two minima of the scale-free residual when the second's
#: extra cost ``sum_k |r_k|^2`` is below this quantile (chi-square, one degree of freedom, 95 %)
#: times the first's cost per degree of freedom (the residuals' own variance): a
#: likelihood-ratio test of one extra parameter would not tell them apart. The degrees of
#: freedom are the independent scalar equations less the unknowns: two per Kruppa pair less
#: five, five per camera 2..n less nine on the quadric side. A rival that is itself a solution
#: (residual below :data:`RESIDUAL_FLOOR`) always ties. Measured on a converging capture (every
#: camera looking at the scene, 0.5 px): a near-degenerate conic of focal length 75 px fits
#: with residual 0.01493, the true one (852 px against 820) with 0.01517: a tie; on another
#: (5 images, 10 pairs), 0.01998 against the true one's 0.01617: told apart.
AMBIGUITY_QUANTILE = 3.841458820694124



@dataclass(frozen=True)
class LinearResult:
    """Outcome of a linear step, batched over trials.

    Attributes
    ----------
    K : ndarray (T, 3, 3)
        Intrinsics (NaN where not ``valid``).
    valid : ndarray (T,) of bool
        ``status == "ok"``.
    status : ndarray (T,) of str
        ``"ok"`` or the first reason of :data:`STATUSES` that there is no K: ``"critical"`` (the
        scale-free equations' solutions form a family: ``family`` > 0, or > 1 for the rank-3
        route), ``"near-critical"`` (their gap is within :data:`NEAR_CRITICAL_MARGIN` of the
        data's inconsistency), ``"ambiguous"`` (another minimum of the residual, ``rival``,
        fits as well, :data:`AMBIGUITY_QUANTILE`), ``"not converged"``, ``"inconsistent"``
        (not ``consistent``),
        ``"not definite"`` (C, or on the quadric side the rank-3 Omega*, is not definite).
    family : ndarray (T,) of int
        Dimension of the scale-free equations' family of solutions through the kept one (the
        singular values below :data:`FAMILY_GAP` of the largest).
    converged : ndarray (T,) of bool
        The scale-free equations' iteration met its stop rule from the kept start.
    consistent : ndarray (T,) of bool
        The kept solution's residual is at the rounding level (:data:`RESIDUAL_FLOOR`) or within
        :data:`RESIDUAL_NOISE_FACTOR` of the data's inconsistency: it solves the equations.
    iterations : ndarray (T,) of int
        Iterations of the kept start.
    residual : ndarray (T,)
        The scale-free residual (root mean square sine over the equations) of the kept solution.
    rival : ndarray (T, c)
        The best other minimum the starts reached (the route's frame; NaN where there is none).
    rival_residual : ndarray (T,)
        Its residual (inf where there is none).
    singular_values : ndarray (T, c - 1)
        Singular values of the scale-free residual's Jacobian there (in normalised
        coordinates), largest first: those at the rounding level count the dimensions of a
        family of solutions (a critical capture). With priors (:mod:`selfcal.images._priors`)
        the reference and then the free intrinsics' (T, p + 1).
    solution : ndarray (T, c)
        The solution of the scale-free equations (``vech C`` or ``vech Omega*``, the route's
        frame) whose scales were taken.
    start : tuple of str
        The start each trial kept (``"f=0.5"``: the prior with that focal length; ``"kruppa"``:
        the quadric started from the Kruppa conic).
    matrix : ndarray (T, r, c)
        The final row-normalised coefficient matrix ``A(s)`` or ``B(s')`` at the estimated
        scales (the matrix whose null vector was taken, and whose condition number is the
        "estimated" one).
    scales : ndarray (T, m)
        The estimated scales.
    omega : ndarray (T, 4, 4) or None
        Rank-3 dual quadric (quadric side), in the frame of the reconstruction.
    frame : ndarray (T, 4, 4) or None
        Quadric side: the change of frame ``H`` (:func:`affine_frame`) of the linear step:
        ``matrix`` and ``solution`` belong to the cameras :func:`cameras_in_frame` ``(P, H)``.
    """

    K: NDArray[np.float64]
    valid: NDArray[np.bool_]
    status: NDArray[np.str_]
    family: NDArray[np.int64]
    converged: NDArray[np.bool_]
    consistent: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    residual: NDArray[np.float64]
    singular_values: NDArray[np.float64]
    solution: NDArray[np.float64]
    rival: NDArray[np.float64]
    rival_residual: NDArray[np.float64]
    start: tuple[str, ...]
    matrix: NDArray[np.float64]
    scales: NDArray[np.float64]
    omega: NDArray[np.float64] | None = None
    frame: NDArray[np.float64] | None = None

    @property
    def gap(self) -> NDArray[np.float64]:
        """Smallest over largest singular value (T,) of the scale-free residual's Jacobian."""
        sv = self.singular_values
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(sv[:, 0] > 0, sv[:, -1] / sv[:, 0], 0.0)


def conic_congruence(K0: NDArray[np.float64]) -> NDArray[np.float64]:
    """The matrix T (6, 6) with ``vech(K0 C K0^T) = T vech(C)`` for every symmetric C."""
    basis = unvech(np.eye(6))
    return np.stack([vech(K0 @ b @ K0.T) for b in basis], axis=-1)


def quadric_congruence(K0: NDArray[np.float64]) -> NDArray[np.float64]:
    """The matrix T (10, 10) with ``vech(G Omega G^T) = T vech(Omega)``, ``G = diag(K0, 1)``."""
    G = np.eye(4)
    G[:3, :3] = K0
    basis = unvech(np.eye(10))
    return np.stack([vech(G @ b @ G.T) for b in basis], axis=-1)


def vanishing_rows(
    L: NDArray[np.float64], R: NDArray[np.float64], s: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Whether each row of every block ``L_k - s_k R_k`` (T, m, 6) vanishes to rounding: its
    norm at most :data:`selfcal._matrices.PURE_TRANSLATION_TOL` of the size of the block's
    two terms (``max |L_k| + |s_k| max |R_k|``; a row's own terms may be rounding too). Such a row holds for every C and carries no equation: a pure
    translation's Kruppa pair (``F = [e']_x``) vanishes whole, an epipole along a coordinate
    axis empties three rows of its block. Its entries are rounding, which row normalisation
    would blow up to a unit row of noise."""
    size = np.abs(L).max(axis=(-2, -1)) + np.abs(s) * np.abs(R).max(axis=(-2, -1))
    rows = np.linalg.norm(L - s[..., None, None] * R, axis=-1)
    size = size[..., None]
    return np.asarray(rows <= PURE_TRANSLATION_TOL * size, dtype=bool)


def rows_normalised(
    L: NDArray[np.float64], R: NDArray[np.float64], s: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The stacked blocks ``L_k - s_k R_k`` (T, m, 6, c) as the matrix (T, 6m, c), every row
    of unit norm (the paper's row normalisation, :func:`selfcal.row_normalize`); a vanishing
    row (:func:`vanishing_rows`) is 0."""
    blocks = L - s[..., None, None] * R
    blocks = np.where(vanishing_rows(L, R, s)[..., None], 0.0, blocks)
    M = blocks.reshape(blocks.shape[0], -1, blocks.shape[-1])
    norms = np.linalg.norm(M, axis=-1, keepdims=True)
    return M / np.where(norms > 0, norms, 1.0)


def signed_null_vector(M: NDArray[np.float64], previous: NDArray[np.float64]) -> NDArray[np.float64]:
    """The SVD null vector of M (T, r, c), signed like ``previous`` (T, c)."""
    _, _, Vt = thin_svd(M, compute_u=False)
    v = Vt[..., -1, :]
    sign = np.where(np.einsum("...i,...i->...", v, previous) < 0, -1.0, 1.0)
    return v * sign[..., None]


def consistent_with(
    fit: ScaleFit, inconsistency: NDArray[np.float64] | None
) -> NDArray[np.bool_]:
    bound = np.full(fit.residual.shape, RESIDUAL_FLOOR)
    if inconsistency is not None:
        bound = bound + RESIDUAL_NOISE_FACTOR * np.asarray(inconsistency, dtype=np.float64)
    return np.asarray(fit.residual <= bound, dtype=bool)


def inconsistency_of(value: Any, T: int) -> NDArray[np.float64] | None:
    if value is None:
        return None
    return np.broadcast_to(np.asarray(value, dtype=np.float64), (T,))


def judged_status(
    sv: NDArray[np.float64], fit: ScaleFit, consistent: NDArray[np.bool_],
    definite: NDArray[np.bool_], inconsistency: NDArray[np.float64] | None, allowed: int,
    equations: int, dof: int,
) -> tuple[NDArray[np.str_], NDArray[np.int64]]:
    """The status of every trial (:data:`STATUSES`) and the family dimensions."""
    top = sv[:, :1]
    family = np.asarray(np.sum(sv <= FAMILY_GAP * top, axis=-1), dtype=np.int64)
    with np.errstate(invalid="ignore", divide="ignore"):
        # the separating singular value: past the allowed family's own directions
        separating = np.take_along_axis(sv, (sv.shape[-1] - 1 - np.minimum(family, allowed))[:, None], axis=-1)[:, 0]
        gap = np.where(top[:, 0] > 0, separating / top[:, 0], 0.0)
    noise = np.zeros_like(gap) if inconsistency is None else inconsistency
    status = np.full(sv.shape[0], "ok", dtype=object)
    # the starts reach different members of an allowed family: that is one solution set
    cost, rival_cost = equations * fit.residual**2, equations * fit.rival_residual**2
    ambiguous = (family == 0) & (
        (rival_cost - cost <= AMBIGUITY_QUANTILE * cost / max(dof, 1))
        | (fit.rival_residual <= RESIDUAL_FLOOR)
    )
    checks = (
        ("not definite", ~definite),
        ("inconsistent", ~consistent),
        ("not converged", ~fit.converged),
        ("ambiguous", ambiguous),
        ("near-critical", gap <= NEAR_CRITICAL_MARGIN * noise),
        ("critical", family > allowed),
    )
    for name, failed in checks:  # the last that applies is the first of STATUSES
        status[failed] = name
    return status.astype(str), family


def kruppa_scale_fit(F_N: NDArray[np.float64], e_N: NDArray[np.float64]) -> ScaleFit:
    """Stage 1 for unit F (T, m, 3, 3), e (T, m, 3) in normalised coordinates."""
    starts = np.stack([vech(np.diag([f * f, f * f, 1.0])) for f in FOCAL_PRIORS])
    starts = np.broadcast_to(starts, (F_N.shape[0],) + starts.shape)
    return fit_scale_free(*kruppa_blocks(F_N, e_N), starts)


def unit_rows(a: NDArray[np.float64], axes: tuple[int, ...]) -> NDArray[np.float64]:
    return a / np.linalg.norm(a, axis=axes, keepdims=True)


def kruppa_linear(F: Any, e: Any, K0: Any, *, inconsistency: Any = None) -> LinearResult:
    """Linear Kruppa calibration with the pair scales estimated (see the module docstring).

    Parameters
    ----------
    F : array_like (T, m, 3, 3)
        Fundamental matrices of m pairs (any scale), in the route's frame.
    e : array_like (T, m, 3)
        Their epipoles ``e'`` (``e'^T F = 0``, any scale).
    K0 : array_like (3, 3)
        The route's prior intrinsics (``K_N`` in pixels, I in normalised coordinates): the
        starts' focal lengths are relative to it, and the iteration runs in its coordinates.
    inconsistency : array_like (T,), optional
        The data's inconsistency (:func:`selfcal.images.epipolar_inconsistency`) that the
        residual is judged against; without it only a residual at the rounding level counts
        as a solution.
    """
    F = as_array(F, "F", (None, None, 3, 3), allow_object=False)
    e = as_array(e, "e", (None, None, 3), allow_object=False)
    K0 = as_array(K0, "K0", (3, 3), allow_object=False)
    F = unit_rows(F, (-2, -1))
    e = unit_rows(e, (-1,))
    # stage 1 in normalised coordinates, whatever the route's frame (their residual weighs the
    # equations alike), judged there too (as selfcal.diagnose)
    F_N = unit_rows(K0.T @ F @ K0, (-2, -1))
    e_N = unit_rows(e @ np.linalg.inv(K0).T, (-1,))
    fit = kruppa_scale_fit(F_N, e_N)
    sv = scale_free_singular_values(fit.v, *kruppa_blocks(F_N, e_N))
    T6 = conic_congruence(K0)
    L, R = kruppa_blocks(F, e)
    x_fit = fit.v @ T6.T
    s = block_scales(x_fit, L, R)
    A = rows_normalised(L, R, s)
    x = signed_null_vector(A, x_fit)
    K, definite = intrinsics_from_conic(unvech(x))
    noise = inconsistency_of(inconsistency, F.shape[0])
    consistent = consistent_with(fit, noise)
    m = F.shape[1]
    status, family = judged_status(sv, fit, consistent, definite, noise, 0, m, 2 * m - 5)
    ok = status == "ok"
    K[~ok] = np.nan
    return LinearResult(
        K=K, valid=ok, status=status, family=family, converged=fit.converged,
        consistent=consistent,
        iterations=fit.iterations, residual=fit.residual, singular_values=sv,
        solution=x_fit, rival=fit.rival @ T6.T, rival_residual=fit.rival_residual,
        start=tuple(f"f={FOCAL_PRIORS[i]:g}" for i in fit.start), matrix=A,
        scales=s,
    )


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
