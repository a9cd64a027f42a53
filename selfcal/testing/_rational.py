"""Rational (exact) Hypothesis strategies, re-exported by :mod:`selfcal.testing.strategies`.

They build the objects of the float strategies exactly: SymPy ``Rational`` entries, rotations
from the Cayley transform of a rational vector (exactly orthogonal, det +1; axis ``w / |w|``,
angle ``2 atan |w|``), scenes whose simulation runs on object arrays (so F, e', s, P and Omega*
of section 3.3 of the paper are exact), the Cayley vectors of the exact tier
(:mod:`selfcal.exact`), and image pairs and cameras as python-flint ``fmpq`` arrays for the
conformance checks. :func:`to_mpf` and :func:`to_fmpq` convert an object array of Rationals to
mpmath / python-flint numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import mpmath
import numpy as np
import sympy as sp
from hypothesis import assume
from hypothesis import strategies as st
from numpy.typing import NDArray

from selfcal._simulate import simulation_from_motion
from selfcal.testing._drawn import FundamentalPair, Scene

__all__ = [
    "rationals",
    "nonzero_rationals",
    "rational_arrays",
    "rational_symmetric",
    "rational_rotations",
    "rational_intrinsics",
    "rational_planes",
    "rational_scenes",
    "rational_fundamentals",
    "rational_epipoles",
    "rational_cameras",
    "rational_fundamental_pairs",
    "to_object",
    "to_mpf",
    "to_fmpq",
    "cayley_rotation",
    "CayleyScene",
    "cayley_scenes",
    "half_turn",
]

#: Images per exact scene (kept small: exact arithmetic on Rationals is slow).
RATIONAL_IMAGE_COUNTS = st.integers(3, 4)


def rationals(
    lo: int | Fraction = -5, hi: int | Fraction = 5, max_denominator: int = 12
) -> st.SearchStrategy[sp.Rational]:
    """SymPy Rationals in [lo, hi] with denominator at most ``max_denominator``."""
    return st.fractions(lo, hi, max_denominator=max_denominator).map(
        lambda f: sp.Rational(f.numerator, f.denominator)
    )


def nonzero_rationals(
    lo: int | Fraction = -5, hi: int | Fraction = 5, max_denominator: int = 12
) -> st.SearchStrategy[sp.Rational]:
    """As :func:`rationals`, never 0."""
    return rationals(lo, hi, max_denominator).filter(lambda q: q != 0)


def to_object(nested: Any) -> NDArray[Any]:
    """An object array from nested lists of numbers (no conversion to float)."""
    out = np.empty(np.shape(np.asarray(nested, dtype=object)), dtype=object)
    out[...] = np.asarray(nested, dtype=object)
    return out


@st.composite
def rational_arrays(
    draw: st.DrawFn,
    shape: tuple[int, ...],
    lo: int | Fraction = -5,
    hi: int | Fraction = 5,
    max_denominator: int = 12,
) -> NDArray[Any]:
    """An object array of SymPy Rationals."""
    size = int(np.prod(shape)) if shape else 1
    values = [draw(rationals(lo, hi, max_denominator)) for _ in range(size)]
    out = np.empty(size, dtype=object)
    out[:] = values
    return out.reshape(shape)


@st.composite
def rational_symmetric(draw: st.DrawFn, n: int = 3) -> NDArray[Any]:
    """A symmetric n x n object array of Rationals."""
    M = draw(rational_arrays((n, n)))
    for i in range(n):
        for j in range(i):
            M[i, j] = M[j, i]
    return M


_AXIS = ((2, 1), (0, 2), (1, 0))  # (w1, w2, w3) inside [w]_x


def cayley_rotation(w: Any) -> NDArray[Any]:
    """``R = I + 2 ([w]_x + [w]_x^2) / (1 + |w|^2)``: exact rotation about ``w / |w|`` by
    ``2 atan |w|``, rational for rational w (object array)."""
    W = sp.Matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    R = sp.eye(3) + (W + W * W) * sp.Rational(2) / (1 + sum(W[i, j] ** 2 for i, j in _AXIS))
    return to_object(R.tolist())


def half_turn(u: Any) -> NDArray[Any]:
    """``R = 2 u u^T / |u|^2 - I``: the exact rotation by pi about u (object array)."""
    U = sp.Matrix(u)
    return to_object((2 * U * U.T / (U.T * U)[0] - sp.eye(3)).tolist())


@st.composite
def rational_rotations(draw: st.DrawFn) -> NDArray[Any]:
    """An exact rational rotation (Cayley transform of a nonzero rational vector w)."""
    w = [draw(rationals(-3, 3, 8)) for _ in range(3)]
    assume(any(c != 0 for c in w))
    return cayley_rotation(w)


@st.composite
def rational_intrinsics(draw: st.DrawFn) -> NDArray[Any]:
    """Upper-triangular rational K (K33 = 1) with skew != 0 and fx != fy."""
    fx = draw(rationals(100, 2000, 4))
    fy = draw(rationals(100, 2000, 4).filter(lambda q: q != fx))
    skew = draw(nonzero_rationals(-20, 20, 4))
    u = draw(rationals(-600, 600, 2))
    v = draw(rationals(-600, 600, 2))
    zero, one = sp.Integer(0), sp.Integer(1)
    return to_object([[fx, skew, u], [zero, fy, v], [zero, zero, one]])


@st.composite
def rational_planes(draw: st.DrawFn) -> tuple[NDArray[Any], Any]:
    """A rational plane ``(a, d)`` with d != 0."""
    return draw(rational_arrays((3,), -1, 1, 100)), draw(nonzero_rationals(-2, 2, 50))


@st.composite
def rational_scenes(
    draw: st.DrawFn, n_images: int | st.SearchStrategy[int] = RATIONAL_IMAGE_COUNTS
) -> Scene:
    """One exact trial: rational K, Cayley rotations, rational translations and plane. The
    simulation runs on object arrays, so F, e', s, P, Omega* are exact Rationals."""
    n = draw(n_images) if isinstance(n_images, st.SearchStrategy) else n_images
    K = draw(rational_intrinsics())
    R = np.stack([draw(rational_rotations()) for _ in range(n - 1)])
    t = np.stack(
        [
            draw(rational_arrays((3,), -3, 3, 6).filter(lambda v: any(c != 0 for c in v)))
            for _ in range(n - 1)
        ]
    )
    a, d = draw(rational_planes())
    sim = simulation_from_motion(K, R[None], t[None], a=a, d=d)
    return Scene(K=K, R=R, t=t, a=a, d=d, sim=sim)


def rational_fundamentals() -> st.SearchStrategy[NDArray[Any]]:
    """Any rational 3x3 matrix (the identities of the derivation hold for every F)."""
    return rational_arrays((3, 3))


def rational_epipoles() -> st.SearchStrategy[NDArray[Any]]:
    """Any rational 3-vector."""
    return rational_arrays((3,))


def rational_cameras() -> st.SearchStrategy[NDArray[Any]]:
    """Any rational 3x4 matrix."""
    return rational_arrays((3, 4))


def to_mpf(array: NDArray[Any], dps: int = 50) -> NDArray[Any]:
    """Object array of Rationals -> object array of ``mpmath.mpf`` at ``dps`` digits."""
    with mpmath.workdps(dps):
        return np.frompyfunc(lambda q: mpmath.mpf(int(q.p)) / int(q.q), 1, 1)(array)


def to_fmpq(array: NDArray[Any]) -> NDArray[Any]:
    """Object array of Rationals -> object array of python-flint ``fmpq``."""
    import flint

    return np.frompyfunc(lambda q: flint.fmpq(int(q.p), int(q.q)), 1, 1)(array)


# --- exact tier: Cayley vectors (selfcal.exact._rational) ----------------------------------------------


@dataclass(frozen=True)
class CayleyScene:
    """Rational inputs of one trial for :func:`selfcal.exact.simulation_from_rationals`: K (3, 3),
    Cayley vectors ``w`` (n-1, 3) of the rotations, translations ``t`` (n-1, 3), plane
    ``(a, d)``; object arrays of SymPy Rationals."""

    K: NDArray[Any]
    w: NDArray[Any]
    t: NDArray[Any]
    a: NDArray[Any]
    d: Any

    @property
    def n_images(self) -> int:
        return int(self.t.shape[0]) + 1


def _cross_is_zero(u: Any, v: Any) -> bool:
    return all(u[i] * v[j] == u[j] * v[i] for i in range(3) for j in range(i + 1, 3))


@st.composite
def cayley_scenes(
    draw: st.DrawFn,
    n_images: int | st.SearchStrategy[int] | None = None,
    *,
    general: bool = True,
) -> CayleyScene:
    """Rational K, nonzero Cayley vectors w and translations t, and a plane (a, d).

    With ``general`` the motions are in general position, exactly: the rotation axes are
    pairwise non-parallel (rotations about one common axis lose rank,
    tests/test_matrices.py::test_same_rotation_axis_loses_rank_exactly), and no translation is
    parallel or perpendicular to its rotation axis (screw and planar motions leave their
    Kruppa block with rank 2, so two of them leave A with rank 4:
    test_screw_and_planar_motions_lose_block_rank_exactly; found by the thorough profile from
    w = (0, 0, 1), t = (0, 0, 1) and w = (0, 1, 0), t = (0, 0, 1)). A Cayley rotation is never
    a half turn (its angle ``2 atan |w|`` is below pi). Then A(s) has rank 5 and B(1) rank 9."""
    n_images = st.integers(3, 4) if n_images is None else n_images
    n = draw(n_images) if isinstance(n_images, st.SearchStrategy) else n_images
    nonzero = lambda v: any(c != 0 for c in v)  # noqa: E731
    w = np.stack([draw(rational_arrays((3,), -3, 3, 8).filter(nonzero)) for _ in range(n - 1)])
    if general:
        assume(all(not _cross_is_zero(w[i], w[j]) for i in range(n - 1) for j in range(i)))
    t = np.stack([draw(rational_arrays((3,), -3, 3, 6).filter(nonzero)) for _ in range(n - 1)])
    if general:
        for wk, tk in zip(w, t, strict=True):
            assume(not _cross_is_zero(wk, tk) and sum(wk * tk) != 0)
    a, d = draw(rational_planes())
    return CayleyScene(K=draw(rational_intrinsics()), w=w, t=t, a=a, d=d)


# --- exact image pairs for the conformance checks (python-flint fmpq) ---------------------------


def _fmpq_array(values: Any) -> NDArray[Any]:
    import flint

    out = np.empty(np.shape(values), dtype=object)
    for index, value in np.ndenumerate(np.asarray(values, dtype=object)):
        out[index] = value if isinstance(value, flint.fmpq) else flint.fmpq(
            int(getattr(value, "numerator", value)), int(getattr(value, "denominator", 1))
        )
    return out


@st.composite
def _small_rational_motion(draw: st.DrawFn) -> tuple[NDArray[Any], NDArray[Any], NDArray[Any]]:
    """Rational K (skew, unequal focals), a Cayley rotation and a translation, as fmpq arrays.

    The parameters are integers (K's entries, the Cayley vector w, t): F, e and R are still
    rationals with large denominators, and integers shrink in a few steps."""
    n = st.integers
    fx = draw(n(100, 2000))
    fy = draw(n(100, 2000).filter(lambda v: v != fx))
    skew, u, v = draw(n(-20, 20)), draw(n(-600, 600)), draw(n(-600, 600))
    K = _fmpq_array([[fx, skew, u], [0, fy, v], [0, 0, 1]])
    w = _fmpq_array([draw(n(-3, 3)) for _ in range(3)])
    t = _fmpq_array([draw(n(-3, 3)) for _ in range(3)])
    assume(any(c != 0 for c in w) and any(c != 0 for c in t))
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]], dtype=object)
    eye = _fmpq_array(np.eye(3, dtype=int).astype(object))
    R = eye + 2 * (W + W @ W) / (1 + (w * w).sum())
    return K, R, t


def _inverse_upper(K: NDArray[Any]) -> NDArray[Any]:
    import flint

    inverse = flint.fmpq_mat(3, 3, [K[i, j] for i in range(3) for j in range(3)]).inv()
    return np.array([[inverse[i, j] for j in range(3)] for i in range(3)], dtype=object)


@st.composite
def rational_fundamental_pairs(draw: st.DrawFn) -> FundamentalPair:
    """An exact image pair (python-flint ``fmpq`` object arrays): rational K, a Cayley
    rotation and a rational translation; ``F = K^-T [t]_x R K^-1``, ``e = K t``,
    ``s = 1 / det(K)^2``."""
    K, R, t = draw(_small_rational_motion())
    K_inv = _inverse_upper(K)
    T = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]], dtype=object)
    F = K_inv.T @ T @ R @ K_inv
    det = K[0, 0] * K[1, 1] * K[2, 2]
    return FundamentalPair(F=F, e=K @ t, s=1 / (det * det), K=K, R=R, t=t)
