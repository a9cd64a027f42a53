"""Conformance checks of calibration routines: K from A(s), B(s'), a camera or K R (paper
sections 2.1.2, 2.2; the RQ factorisation of a camera).

Every check draws exact data of a scene in general position (:mod:`selfcal.testing.strategies`)
and compares in float64 within a tolerance scaled by eps and the conditioning of the problem,
so a correct implementation passes and a wrong sign, factor or index, which changes the result
by its own size, fails.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray

from selfcal._calibrate import intrinsics_from_conic
from selfcal._matrices import kruppa_matrix, quadric_matrix
from selfcal._validation import EPS
from selfcal._vech import unvech
from selfcal.testing import strategies as sst
from selfcal.testing._blocks import DEFAULT_EXAMPLES, hypothesis_settings
from selfcal.testing._conventions import Convention
from selfcal.testing._failures import CheckResult, ConformanceError, EntryMismatch, ShapeMismatch

__all__ = [
    "CALIBRATE_FACTOR",
    "DECOMPOSE_FACTOR",
    "METHODS",
    "check_calibration",
]

#: K from the null vector of A(s) or B(s'): the relative error of K is a small multiple of
#: eps kappa_K, kappa_K the first-order condition number of K from the row-equilibrated matrix
#: (:func:`_calibration_condition`: the null vector's sigma_1 / sigma_(c-1) with the grading
#: of C = K K^T). selfcal's own calibration was measured at <= 1.0 (A) and 1.6 (B) eps kappa_K
#: over 1,500 drawn scenes each; against sigma_1 / sigma_(c-1) alone the same errors reach 55
#: and 110 eps kappa, and a scene with the principal point at the origin 220: 16.
CALIBRATE_FACTOR = 16
#: K from the RQ factorisation of K R (or of the left 3x3 of a camera): backward stable, so the
#: relative error of K is a small multiple of eps cond(K); 64 covers the Householder or Givens
#: steps and the normalisation K33 = 1.
DECOMPOSE_FACTOR = 64
Method = Literal["kruppa", "quadric", "projection", "rq"]
#: What ``fn`` is given by each method of :func:`check_calibration`.
METHODS: dict[str, str] = {
    "kruppa": "A(s) (6(n-1), 6): the Kruppa blocks L^k - s_k R^k of pairs (1, k) stacked (eq. (2))",
    "quadric": "B(s') (6(n-1), 10): the dual-quadric blocks L^k - s'_k R^k stacked (eq. (4))",
    "projection": "a camera P = K [R | t] (3, 4)",
    "rq": "M = K R (3, 3)",
}


# --- K ------------------------------------------------------------------------------------------


def _calibration_condition(M: NDArray[np.float64]) -> float:
    """The first-order condition number of K from A(s) or B(s') (r, c): how much a normwise
    perturbation of the row-equilibrated matrix, relative to its sigma_1, moves K relative to
    max|K|.

    The null vector x moves by ``-V Sigma^-1 U^T dM x`` (the c - 1 nonzero singular triplets),
    at most ``sigma_1 ||J V Sigma^-1||_2`` times the relative size of dM, with J = dK/dx the
    derivative of K from ``C = unvech(x[:6]) / x[5] = K K^T`` (K upper triangular, K33 = 1):
    ``dK = K Phi(K^-1 dC K^-T)``, Phi the upper triangle with half the diagonal. Unlike
    ``sigma_1 / sigma_(c-1)`` alone, it counts the grading of x: C's entries span max|K|^2 to
    C33 = 1, so a rounding of x relative to its norm can move the principal point by up to
    max|K| times more.
    """
    Me = M / np.abs(M).max(axis=-1, keepdims=True)
    _, sv, Vt = np.linalg.svd(Me, full_matrices=False)
    x = Vt[-1]
    C = unvech(x[:6]) / x[5]
    K, _ = intrinsics_from_conic(C)
    K_inv = np.linalg.inv(K)
    J = np.zeros((9, M.shape[-1]))
    for j in range(6):
        dx = np.zeros(6)
        dx[j] = 1.0
        dC = unvech(dx) / x[5] - unvech(x[:6]) * (dx[5] / x[5] ** 2)
        Phi = np.triu(K_inv @ dC @ K_inv.T)
        Phi[np.diag_indices(3)] *= 0.5
        J[:, j] = (K @ Phi).ravel()
    cols = M.shape[-1]
    gain = J @ Vt[: cols - 1].T / sv[: cols - 1]
    return float(sv[0] * np.linalg.norm(gain, 2) / np.abs(K).max())


def _relaid(M: NDArray[np.float64], c: Convention) -> NDArray[np.float64]:
    blocks = M.reshape(-1, 6, M.shape[-1])
    return np.concatenate([c.block_from_paper(b) for b in blocks], axis=0)


def _calibration_input(
    scene: sst.Scene, method: str, c: Convention
) -> tuple[NDArray[np.float64], float]:
    """The matrix given to fn and the tolerance scale (eps times the conditioning)."""
    sim = scene.sim
    K = np.asarray(scene.K, dtype=float)
    if method == "kruppa":
        M = kruppa_matrix(sim.F, sim.e, sim.s)[0]
        return _relaid(M, c), CALIBRATE_FACTOR * EPS * _calibration_condition(M)
    if method == "quadric":
        M = quadric_matrix(sim.P, sim.s_quadric)[0]
        return _relaid(M, c), CALIBRATE_FACTOR * EPS * _calibration_condition(M)
    R, t = np.asarray(scene.R[0], dtype=float), np.asarray(scene.t[0], dtype=float)
    scale = DECOMPOSE_FACTOR * EPS * float(np.linalg.cond(K))
    if method == "projection":
        return K @ np.hstack([R, t[:, None]]), scale
    return K @ R, scale


def _K_differences(got: Any, K: NDArray[np.float64], tol: float) -> list[Any]:
    array = np.asarray(got)
    if array.shape != (3, 3):
        return [ShapeMismatch("K", (3, 3), f"shape {array.shape}")]
    try:
        array = array.astype(float)
    except (TypeError, ValueError):
        return [ShapeMismatch("K", (3, 3), f"entries of type {array.dtype}")]
    size = float(np.abs(K).max())
    names = [["fx", "skew", "u"], ["0", "fy", "v"], ["0", "0", "1"]]
    return [
        EntryMismatch("K", i, j, K[i, j], float(array[i, j]), "", names[i][j])
        for i in range(3)
        for j in range(3)
        if not abs(array[i, j] - K[i, j]) <= tol * size
    ]


#: The fixed scene of the calibration probes: the paper's K (section 3.3) and three motions in
#: general position.
_PROBE_K = np.array([[1200.0, 0.2, 512.0], [0.0, 1200.0, 384.0], [0.0, 0.0, 1.0]])
_PROBE_AXES = np.array([[0.6, 0.0, 0.8], [0.0, 0.6, -0.8], [0.48, 0.6, 0.64]])
_PROBE_ANGLES = np.array([1.0, 2.0, 0.7])
_PROBE_T = np.array([[0.3, -1.2, 0.7], [1.1, 0.4, -0.5], [-0.6, 0.9, 1.3]])


def _probe_scene() -> sst.Scene:
    return sst.make_scene(_PROBE_K, _PROBE_AXES, _PROBE_ANGLES, _PROBE_T)


def _calibration_conventions(method: str) -> tuple[Convention, ...]:
    if method not in ("kruppa", "quadric"):
        return (Convention(),)
    orders = ("paper", "column", "diagonal-first") if method == "kruppa" else (
        "paper", "row", "column", "diagonal-first"
    )
    return tuple(Convention(u, "paper", o) for o in ("single", "doubled") for u in orders)


def check_calibration(
    fn: Callable[[Any], Any],
    method: Method,
    *,
    convention: Convention | None = None,
    max_examples: int = DEFAULT_EXAMPLES,
    hypothesis: Any = None,
) -> CheckResult:
    """Check a routine ``fn(M) -> K`` that recovers the intrinsics.

    Parameters
    ----------
    fn : callable
        Given ``M`` (see :data:`METHODS`: A(s), B(s'), a camera, or K R; float64), returns
        ``K`` (3, 3): upper triangular, positive diagonal, ``K33 = 1``.
    method : {"kruppa", "quadric", "projection", "rq"}
        What M is.
    convention : Convention, optional
        The layout of A or B's columns (``unknowns``, ``off_diagonal``; rows and ``transposed``
        do not change the null space). Default: inferred from one probe scene.
    max_examples, hypothesis
        As for :func:`selfcal.testing.check_kruppa_blocks`.

    Raises
    ------
    ConformanceError
        Naming the scene's input, the convention and every entry of K that differs by more
        than the tolerance (``CALIBRATE_FACTOR * eps * kappa_K`` relative to max|K| for A and B,
        ``DECOMPOSE_FACTOR * eps * cond(K)`` for a camera), or a K of the wrong shape.
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {sorted(METHODS)} but got {method!r}")
    check = f"check_calibration[{method}]"
    prop = f"fn(M) returns K for M = {METHODS[method]}"
    how = "given" if convention is not None else "inferred"
    candidates = (convention,) if convention is not None else _calibration_conventions(method)
    scene = _probe_scene()
    best: tuple[int, Convention, dict[str, Any], list[Any]] | None = None
    chosen = None
    for c in candidates:
        M, tol = _calibration_input(scene, method, c)
        try:
            got = fn(M.copy())
        except Exception as exc:
            if len(candidates) > 1:
                continue
            raise ConformanceError(
                check, prop, {"M": M}, (), c, how, f"the implementation raised {type(exc).__name__}: {exc}"
            ) from exc
        diffs = _K_differences(got, scene.K, tol)
        if not diffs:
            chosen = c
            break
        if best is None or len(diffs) < best[0]:
            best = (len(diffs), c, {"M": M}, diffs)
    if chosen is None:
        if best is None:
            raise ConformanceError(check, prop, {}, (), None, how, "the implementation raised on every convention")
        _, c, inputs, diffs = best
        raise ConformanceError(check, prop, inputs, tuple(diffs), c, "closest" if how == "inferred" else how)
    examples = 0
    c = chosen
    strategy = sst.scenes(st.integers(4, 6)) if method in ("kruppa", "quadric") else sst.scenes(3)

    def one(scene: sst.Scene) -> None:
        nonlocal examples
        examples += 1
        M, tol = _calibration_input(scene, method, c)
        try:
            got = fn(M.copy())
        except Exception as exc:
            raise ConformanceError(
                check, prop, {"M": M}, (), c, how, f"the implementation raised {type(exc).__name__}: {exc}"
            ) from exc
        diffs = _K_differences(got, np.asarray(scene.K, dtype=float), tol)
        if diffs:
            raise ConformanceError(check, prop, {"M": M, "K": scene.K}, tuple(diffs), c, how)

    (hypothesis or hypothesis_settings(max_examples))(given(strategy)(one))()
    described = c if method in ("kruppa", "quadric") else None
    return CheckResult(check, described, how, "float", 1, examples)
