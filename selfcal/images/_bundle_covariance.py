"""The first-order covariance of the maximum-likelihood intrinsics of a metric bundle adjustment
(:mod:`selfcal.images._bundle`): ``sigma^2 [(J^T J)^+]_KK`` and the derivative of the estimate
with respect to the pixels, from the reduced camera system in square-root form (Hartley and
Zisserman, sec. 5.2 and A6.3; :mod:`selfcal.images._schur`). K is estimable, invariant under
the similarity gauge, so its block is the same for every gauge fixing (sec. 5.2.3).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from selfcal._validation import EPS
from selfcal.images._bundle import GAUGE_DIMENSION, BundleAdjustment, _require_valid
from selfcal.images._schur import (
    PARAMS,
    JacobianBlocks,
    free_slots,
    jacobian_blocks,
    normal_system,
)
from selfcal.images._schur_root import (
    covariance_from_square_root,
    jacobian_from_square_root,
    square_root,
)

__all__ = ["NULL_RTOL", "check_gauge_null_space", "ml_covariance", "ml_jacobian"]

#: The full (gauge-free) Jacobian has exactly 7 singular values at the rounding floor (the
#: similarity), and so has the square-root factor of its reduced camera system (the points
#: eliminated; its null space is the similarity's camera part): they must lie below
#: ``NULL_RTOL`` of the largest and the 8th above it, or the null space is not the gauge's
#: alone. ``NULL_RTOL = sqrt(eps)``: the gauge directions are annihilated to rounding
#: (measured <= 3.4e-16 of the largest for the reduced factor, <= 3.2e-16 for J), the
#: estimable ones lie above it unless the normal equations lose every digit (measured: the
#: 8th 5.4e-7 .. 5.3e-6 of the largest for the unscaled reduced factor, 5.3e-7 .. 5.1e-6 for
#: the unscaled J, four noisy draws of each rig).
NULL_RTOL = float(np.sqrt(EPS))


def check_gauge_null_space(S: NDArray[np.float64], of: str = "") -> int:
    """The number of singular values (descending ``S``) outside the gauge's null space, or a
    ValueError when exactly :data:`GAUGE_DIMENSION` are not at the rounding level
    (:data:`NULL_RTOL` of the largest) with the others above it. ``of`` names the matrix."""
    kept = S.size - GAUGE_DIMENSION
    if not (S[kept - 1] > NULL_RTOL * S[0] and S[kept] <= NULL_RTOL * S[0]):
        raise ValueError(
            f"J: expected a {GAUGE_DIMENSION}-dimensional null space (the similarity) but the"
            f" singular values{of} around it are {S[kept - 1]:.3g}, {S[kept]:.3g} of {S[0]:.3g}"
        )
    return kept


def _estimate_blocks(
    result: BundleAdjustment, gauge: str
) -> tuple[JacobianBlocks, NDArray[np.bool_], NDArray[np.bool_]]:
    """Jacobian blocks (T = 1) at the estimate, with the observations and kept points."""
    rec = result.reconstruction
    seen = result.observations()
    kept = np.asarray(seen.any(axis=0), dtype=bool)
    X = np.where(kept[:, None], rec.X, 0.0)
    basis = None if result.basis is None else result.basis[None]
    blocks = jacobian_blocks(result.params[None], rec.R[None], rec.t[None], X[None], seen[None], gauge, basis)
    return blocks, seen, kept


def ml_jacobian(result: BundleAdjustment) -> NDArray[np.float64]:
    """``d params / d x`` (5, 2 n N) of the maximum-likelihood estimate to first order.

    At the minimum ``J^T r = 0`` with ``r = f(p) - x``; to first order (Gauss-Newton: the
    residuals' curvature neglected, exact at zero noise) ``dp = (J^T J)^-1 J^T dx`` in the
    fixed gauge; its K rows, from the reduced camera system in square-root form
    (:func:`selfcal.images._schur_root.jacobian_from_square_root`; no matrix of the size of the
    points). Columns in the order of ``x.reshape(-1)``; zero for an unseen or dropped point.
    """
    _require_valid(result)
    blocks, seen, kept = _estimate_blocks(result, "fixed")
    free = free_slots(seen.shape[0], "fixed")
    system = normal_system(blocks, np.zeros(seen.shape + (2,))[None], free, kept[None])
    root = square_root(blocks, free, system.dc, system.dp, seen[None])
    jac = jacobian_from_square_root(blocks, free, root, seen[None])[0].reshape(PARAMS, -1)
    return jac if result.basis is None else np.asarray(result.basis @ jac, dtype=np.float64)


def ml_covariance(result: BundleAdjustment, sigma: float = 1.0, *, gauge: str = "fixed") -> NDArray[np.float64]:
    """First-order covariance (5, 5) of the maximum-likelihood ``(fx, fy, skew, u0, v0)`` (px^2).

    ``sigma^2 [(J^T J)^+]_KK`` for independent isotropic pixel noise of standard deviation
    ``sigma`` (H&Z sec. 5.2), J the reprojection Jacobian at the estimate. With the points
    eliminated this is the K block of the inverse of the reduced camera system ``S``, taken
    from the SVD of its square-root factor ``R_c`` (``R_c^T R_c = S``,
    :func:`selfcal.images._schur_root.square_root`). K is estimable (invariant under the similarity
    gauge), so this block is the same for every gauge fixing: ``gauge="fixed"`` inverts the
    reduced system of the fixed gauge (camera 1 = ``[I | 0]``, ``|t_2| = 1``, column-scaled);
    ``gauge="pseudo-inverse"`` takes the Moore-Penrose pseudo-inverse of the reduced system of
    every camera free (unscaled), its 7-dimensional null space (:data:`GAUGE_DIMENSION`, the
    similarity's camera part) removed. That is the K block of the pseudo-inverse of the full
    ``J^T J``: a generalised inverse of S, lifted by the point blocks, is one of ``J^T J``, and
    an estimable block is the same for all of them.

    Raises
    ------
    ValueError
        An invalid ``result``; for ``"pseudo-inverse"``, a null space that is not 7-dimensional
        (:data:`NULL_RTOL`).
    """
    _require_valid(result)
    if gauge not in ("fixed", "pseudo-inverse"):
        raise ValueError(f"gauge: expected 'fixed' or 'pseudo-inverse' but got {gauge!r}")
    if gauge != "fixed" and result.basis is not None:
        raise ValueError("gauge: a bundle adjustment with priors has the fixed gauge's covariance only")
    n = result.reconstruction.R.shape[0]
    if gauge == "fixed":
        blocks, seen, kept = _estimate_blocks(result, "fixed")
        free = free_slots(n, "fixed")
        system = normal_system(blocks, np.zeros(seen.shape + (2,))[None], free, kept[None])
        root = square_root(blocks, free, system.dc, system.dp, seen[None])
        cov, _ = covariance_from_square_root(root.Rc, system.dc[:, :PARAMS])
        if result.basis is not None:  # the free intrinsics' covariance, mapped to all five
            return np.asarray(sigma**2 * (result.basis @ cov[0] @ result.basis.T), dtype=np.float64)
        return np.asarray(sigma**2 * cov[0], dtype=np.float64)
    blocks, seen, kept = _estimate_blocks(result, "free")
    free = free_slots(n, "free")
    N = seen.shape[1]
    root = square_root(blocks, free, np.ones((1, free.size)), np.ones((1, N, 3)), seen[None])
    cov, S = covariance_from_square_root(root.Rc, np.ones((1, PARAMS)), null=GAUGE_DIMENSION)
    check_gauge_null_space(S[0], " of the reduced camera system's factor")
    return np.asarray(sigma**2 * cov[0], dtype=np.float64)
