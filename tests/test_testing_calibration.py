"""selfcal.testing's calibration check: it passes correct routines and catches each kind of
planted bug at its entry."""

from __future__ import annotations

import numpy as np
import pytest

from selfcal import calibrate_kruppa, calibrate_quadric, kruppa_matrix
from selfcal.testing import (
    CALIBRATE_FACTOR,
    ConformanceError,
    Convention,
    EntryMismatch,
    ShapeMismatch,
    check_calibration,
)
from selfcal.testing._calibration import _calibration_condition
from selfcal.testing.strategies import make_scene

EPS = float(np.finfo(np.float64).eps)

FEW = 5


def _rq(M):
    """K from M = K R by numpy's QR of the flipped transpose, signs fixed to a positive diagonal."""
    flip = np.eye(3)[::-1]
    Q, U = np.linalg.qr((flip @ M).T)
    K = flip @ U.T @ flip
    signs = np.sign(np.diag(K))
    K = K * signs
    return K / K[2, 2]


def _entries(err):
    return {(m.block, m.row, m.col) for m in err.mismatches if isinstance(m, EntryMismatch)}


def _bugs(fn):
    def sign(M):
        K = fn(M).copy()
        K[0, 1] = -K[0, 1]
        return K

    def factor(M):
        K = fn(M).copy()
        K[0, 0] = 2 * K[0, 0]
        return K

    def swapped(M):
        K = fn(M).copy()
        K[0, 2], K[1, 2] = K[1, 2], K[0, 2]
        return K

    def transposed(M):
        return fn(M).T

    def short(M):
        return fn(M)[:2]

    return {
        "sign": (sign, {("K", 0, 1)}),
        "factor": (factor, {("K", 0, 0)}),
        "swapped-index": (swapped, {("K", 0, 2), ("K", 1, 2)}),
        "transposed": (transposed, {("K", 0, 1), ("K", 0, 2), ("K", 1, 0), ("K", 1, 2),
                                    ("K", 2, 0), ("K", 2, 1)}),
        "wrong-shape": (short, None),
    }


ROUTINES = {
    "kruppa": calibrate_kruppa,
    "quadric": calibrate_quadric,
    "rq": _rq,
    "projection": lambda P: _rq(np.asarray(P)[:, :3]),
}


@pytest.mark.parametrize("method", sorted(ROUTINES))
def test_calibration_check_passes_correct_routines(method):
    result = check_calibration(ROUTINES[method], method, max_examples=FEW)
    assert result.examples == FEW


@pytest.mark.parametrize("method", sorted(ROUTINES))
@pytest.mark.parametrize("bug", ["sign", "factor", "swapped-index", "transposed", "wrong-shape"])
def test_calibration_check_catches_planted_bugs(method, bug):
    fn, entries = _bugs(ROUTINES[method])[bug]
    with pytest.raises(ConformanceError) as info:
        check_calibration(fn, method, max_examples=FEW)
    if entries is None:
        assert isinstance(info.value.mismatches[0], ShapeMismatch)
    else:
        assert _entries(info.value) == entries


@pytest.mark.parametrize("c", [Convention("diagonal-first"), Convention("column", off_diagonal="doubled")])
def test_calibration_check_infers_the_column_convention(c):
    def calibrate(A):
        blocks = A.reshape(-1, 6, 6)
        x_order = np.eye(6)
        back = np.stack([c.unknowns_to_paper(row) for row in x_order])  # paper x from theirs
        return calibrate_kruppa(blocks.reshape(-1, 6) @ np.linalg.inv(back).T)

    result = check_calibration(calibrate, "kruppa", max_examples=FEW)
    assert (result.convention.unknowns, result.convention.off_diagonal) == (c.unknowns, c.off_diagonal)


def test_calibration_check_rejects_an_unknown_method():
    with pytest.raises(ValueError, match="method"):
        check_calibration(calibrate_kruppa, "bundle")  # type: ignore[arg-type]


def test_the_tolerance_counts_the_grading_of_the_conic():
    """A scene with the principal point at the origin and fx != fy (Hypothesis' default profile
    found it): C = K K^T spans fx^2 to C33 = 1, so K is far more sensitive to the null vector
    than sigma_1 / sigma_5 says. The first-order condition number of K counts it (231 times
    that ratio here), and selfcal's own calibration is within the check's bound of it; against
    64 eps sigma_1 / sigma_5, the check's former bound, it failed (220 times that ratio on the
    found draw, 89 on this rounding of it)."""
    K = np.diag([403.4287934927351, 665.1416330443618, 1.0])
    axes = [[np.cos(0.5), np.sin(0.5), 0.0], [0.0, 0.0, 1.0], [np.sqrt(3) / 2, 0.0, 0.5]]
    t = [[0.69213009, -0.13995706, -0.70807342], [-0.70807342, 0.45464871, 0.54030231],
         [0.24059117, -0.70807342, 0.66388849]]
    scene = make_scene(K, axes, [1.0, 1.0, 1.0], t, a=np.zeros(3), d=1.0)
    M = kruppa_matrix(scene.sim.F, scene.sim.e, scene.sim.s)[0]
    equilibrated = M / np.abs(M).max(axis=-1, keepdims=True)
    sv = np.linalg.svd(equilibrated, compute_uv=False)
    kappa = sv[0] / sv[-2]
    kappa_K = _calibration_condition(M)
    assert kappa_K > 100 * kappa  # a property of the matrix, not of its rounding
    error = np.abs(calibrate_kruppa(M) - K).max() / np.abs(K).max()
    assert error <= CALIBRATE_FACTOR * EPS * kappa_K
