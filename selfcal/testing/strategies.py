"""Hypothesis strategies for camera self-calibration: intrinsics, motions, scenes, fundamental
matrices with their epipoles and scales, projective cameras with their H, and rational scenes.

They are public so that a project with its own Kruppa or dual-quadric code can compose them in its
own tests (and :mod:`selfcal.testing`'s checks draw from them).

Motions are drawn from their parameters, never as raw matrices: a rotation axis (uniform on the
sphere), a rotation angle, a translation (direction times a log-uniform length), intrinsics
``K`` with skew and unequal focal lengths, and the plane ``(a, d)`` of the homography ``H`` of
section 3.3 of the paper. Float strategies stay in *general position* (angles away from 0 and pi,
rotation axes pairwise apart, translations neither along nor across their axis, epipoles off the
coordinate axes) so that A(s) has rank 5, B(s') rank 9 and every Kruppa block rank 3.

Rational strategies build the same objects exactly: SymPy ``Rational`` entries, rotations from
the Cayley transform of a rational vector (exactly orthogonal, det +1; axis ``w / |w|``, angle
``2 atan |w|``). :func:`to_mpf` and :func:`to_fmpq` convert an object array of Rationals to mpmath
/ python-flint numbers. They live in :mod:`selfcal.testing._rational` and the objects both kinds
draw (:class:`Motion`, :class:`Scene`, :class:`FundamentalPair`, :class:`ProjectiveCamera`) in
:mod:`selfcal.testing._drawn`; image captures (the pixels of one point cloud in cameras of one
K, :func:`image_captures`) in :mod:`selfcal.testing._captures`; this module exposes them all.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from numpy.typing import NDArray

from selfcal._simulate import PAPER_A, PAPER_D, simulation_from_motion
from selfcal.testing._captures import (
    ImageCapture,
    image_captures,
    image_captures_on_priors,
    image_captures_with_unseen,
)
from selfcal.testing._drawn import FundamentalPair, Motion, ProjectiveCamera, Scene
from selfcal.testing._primitives import (
    ASPECT_RANGE,
    FOCAL_RANGE,
    SKEW_RANGE,
    _floats,
    log_uniform,
    unit_vectors,
)
from selfcal.testing._rational import RATIONAL_IMAGE_COUNTS as RATIONAL_IMAGE_COUNTS
from selfcal.testing._rational import (
    CayleyScene,
    _fmpq_array,
    _inverse_upper,
    _small_rational_motion,
    cayley_rotation,
    cayley_scenes,
    half_turn,
    nonzero_rationals,
    rational_arrays,
    rational_cameras,
    rational_epipoles,
    rational_fundamental_pairs,
    rational_fundamentals,
    rational_intrinsics,
    rational_planes,
    rational_rotations,
    rational_scenes,
    rational_symmetric,
    rationals,
    to_fmpq,
    to_mpf,
    to_object,
)

__all__ = [
    "ImageCapture",
    "image_captures",
    "image_captures_with_unseen",
    "image_captures_on_priors",
    "MOTION_FAMILIES",
    "family_simulations",
    "FundamentalPair",
    "ProjectiveCamera",
    "fundamental_pairs",
    "rational_fundamental_pairs",
    "projective_cameras",
    "ANGLE_MARGIN",
    "AXIS_SEPARATION",
    "TRANSLATION_AXIS_MARGIN",
    "EPIPOLE_AXIS_MARGIN",
    "FOCAL_RANGE",
    "ASPECT_RANGE",
    "SKEW_RANGE",
    "PRINCIPAL_RANGE",
    "TRANSLATION_RANGE",
    "PLANE_A_RANGE",
    "PLANE_D_RANGE",
    "EPS",
    "Motion",
    "Scene",
    "log_uniform",
    "unit_vectors",
    "rotation_angles",
    "translations",
    "translations_about",
    "intrinsics",
    "planes",
    "motions",
    "scenes",
    "make_scene",
    "symmetric_matrices",
    "nonzero_scalars",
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
    "to_object",
    "to_mpf",
    "to_fmpq",
    "cayley_rotation",
    "CayleyScene",
    "cayley_scenes",
    "half_turn",
]

EPS = float(np.finfo(np.float64).eps)

# --- general position -----------------------------------------------------------------------

#: Rotation angles are drawn from [ANGLE_MARGIN, pi - ANGLE_MARGIN] rad: angle 0 is a pure
#: translation (the Kruppa block vanishes) and two half turns (angle pi) with n = 3 lose rank
#: exactly (tests/test_matrices.py::test_half_turns_lose_rank_exactly); 0.25 rad (~14 deg) keeps
#: the draws clear of both.
ANGLE_MARGIN = 0.25
#: Rotation axes of one trial are pairwise at least this far apart (rad, as lines: u and -u are
#: the same axis): motions about one common axis lose rank exactly.
AXIS_SEPARATION = 0.25
#: Each translation makes an angle in [TRANSLATION_AXIS_MARGIN, pi/2 - TRANSLATION_AXIS_MARGIN]
#: (rad, as lines) with its rotation axis: a translation along the axis (screw motion) or
#: perpendicular to it (planar motion) leaves that pair's Kruppa block with rank 2, exactly
#: (tests/test_matrices.py::test_screw_and_planar_motions_lose_block_rank_exactly).
TRANSLATION_AXIS_MARGIN = 0.25
#: Each epipole e' = K t is at least this far (rad, as lines) from every coordinate axis: with
#: e' along an axis three rows of the Kruppa block vanish identically (the block keeps rank 3),
#: and near it row normalisation magnifies those rows' rounding.
EPIPOLE_AXIS_MARGIN = 0.15
#: No coordinate of an epipole is below this fraction of its norm (see ``_epipoles_clear``):
#: in pixels the third coordinate is ~1/f of the others, ~1e-4 at the largest focal length;
#: below 1e-6 it is a structural zero for the equations' rounding.
EPIPOLE_COMPONENT_FLOOR = 1e-6
#: principal point (u / fx, v / fy); the paper's is (512 / 1200, 384 / 1200).
PRINCIPAL_RANGE = (-0.6, 0.6)
#: Translation length (log-uniform), in the unit of the world frame.
TRANSLATION_RANGE = (0.1, 10.0)
#: Entries of the plane vector a; the paper's is (-0.0057, 0.002, -0.2374).
PLANE_A_RANGE = (-1.0, 1.0)
#: |d| (log-uniform, either sign); the paper's is 0.04.
PLANE_D_RANGE = (0.01, 10.0)


#: Images per float scene (the paper uses 3 to 6).
IMAGE_COUNTS = st.integers(3, 6)




def rotation_angles(
    lo: float = ANGLE_MARGIN, hi: float = math.pi - ANGLE_MARGIN
) -> st.SearchStrategy[float]:
    """Rotation angles in radians, default in general position."""
    return _floats(lo, hi)


@st.composite
def translations(
    draw: st.DrawFn, lo: float = TRANSLATION_RANGE[0], hi: float = TRANSLATION_RANGE[1]
) -> NDArray[np.float64]:
    """A translation: a direction uniform on the sphere times a log-uniform length."""
    return draw(unit_vectors()) * draw(log_uniform(lo, hi))


@st.composite
def intrinsics(draw: st.DrawFn) -> NDArray[np.float64]:
    """An upper-triangular K (K33 = 1) with skew, unequal focal lengths and an off-centre
    principal point, from its five parameters."""
    fx = draw(log_uniform(*FOCAL_RANGE))
    fy = fx * draw(log_uniform(*ASPECT_RANGE))
    skew = fx * draw(_floats(*SKEW_RANGE))
    u = fx * draw(_floats(*PRINCIPAL_RANGE))
    v = fy * draw(_floats(*PRINCIPAL_RANGE))
    return np.array([[fx, skew, u], [0.0, fy, v], [0.0, 0.0, 1.0]])


@st.composite
def planes(draw: st.DrawFn) -> tuple[NDArray[np.float64], float]:
    """The plane ``(a, d)`` of ``H = [[K^-1, 0], [a^T, d]]`` (d != 0)."""
    a = np.array([draw(_floats(*PLANE_A_RANGE)) for _ in range(3)])
    d = draw(log_uniform(*PLANE_D_RANGE)) * draw(st.sampled_from([1.0, -1.0]))
    return a, d


def _axes_apart(axes: NDArray[np.float64], separation: float) -> bool:
    cosines = np.abs(axes @ axes.T)[np.triu_indices(len(axes), 1)]
    return bool(np.all(cosines <= math.cos(separation)))


@st.composite
def motions(
    draw: st.DrawFn,
    n_images: int | st.SearchStrategy[int] = 3,
    *,
    angles: st.SearchStrategy[float] | None = None,
    separation: float = AXIS_SEPARATION,
) -> Motion:
    """``n_images - 1`` motions in general position (see the module docstring)."""
    n = draw(n_images) if isinstance(n_images, st.SearchStrategy) else n_images
    m = n - 1
    axes = np.stack([draw(unit_vectors()) for _ in range(m)])
    assume(_axes_apart(axes, separation))
    angle = rotation_angles() if angles is None else angles
    return Motion(
        axes=axes,
        angles=np.array([draw(angle) for _ in range(m)]),
        t=np.stack([draw(translations_about(u)) for u in axes]),
    )


@st.composite
def translations_about(
    draw: st.DrawFn, axis: NDArray[np.float64], margin: float = TRANSLATION_AXIS_MARGIN
) -> NDArray[np.float64]:
    """A translation at an angle beta from the rotation axis with beta in [margin, pi/2 -
    margin] or [pi/2 + margin, pi - margin], azimuth psi about the axis uniform, length
    log-uniform in :data:`TRANSLATION_RANGE`."""
    beta = draw(_floats(margin, math.pi / 2 - margin))
    if draw(st.booleans()):
        beta = math.pi - beta
    psi = draw(_floats(0.0, 2 * math.pi))
    pivot = np.eye(3)[int(np.argmin(np.abs(axis)))]
    v1 = np.cross(axis, pivot)
    v1 /= np.linalg.norm(v1)
    v2 = np.cross(axis, v1)
    direction = math.cos(beta) * axis + math.sin(beta) * (math.cos(psi) * v1 + math.sin(psi) * v2)
    return direction * draw(log_uniform(*TRANSLATION_RANGE))


def _epipoles_clear(K: NDArray[np.float64], t: NDArray[np.float64], margin: float) -> bool:
    """Every epipole ``e' = K t`` at least ``margin`` (rad, as lines) from every coordinate
    axis, and no coordinate of it below :data:`EPIPOLE_COMPONENT_FLOOR` of its norm: along an
    axis three rows of the Kruppa block vanish identically; with a zero coordinate (a shrunk
    draw: a translation parallel to the image plane, the principal point at the origin) some
    rows hold only rounding, which the rows' equilibration magnifies into the null vector (such
    a draw missed K by 1.7e-10 relative, beyond its conditioning's bound)."""
    e = t @ K.T
    cosines = np.abs(e) / np.linalg.norm(e, axis=-1, keepdims=True)
    return bool(np.all(cosines <= math.cos(margin)) and np.all(cosines >= EPIPOLE_COMPONENT_FLOOR))


@st.composite
def scenes(
    draw: st.DrawFn,
    n_images: int | st.SearchStrategy[int] = IMAGE_COUNTS,
    *,
    K: NDArray[np.float64] | None = None,
    pairs: str = "first",
) -> Scene:
    """One trial of section 3.3 from drawn parameters (``K`` fixed when given)."""
    K = draw(intrinsics()) if K is None else np.asarray(K, dtype=float)
    motion = draw(motions(n_images))
    assume(_epipoles_clear(K, motion.t, EPIPOLE_AXIS_MARGIN))
    a, d = draw(planes())
    sim = simulation_from_motion(
        K,
        motion.R[None],
        motion.t[None],
        a=a,
        d=d,
        pairs=pairs,  # type: ignore[arg-type]
    )
    return Scene(K=K, R=motion.R, t=motion.t, a=a, d=d, sim=sim, motion=motion)


def make_scene(
    K: Any,
    axes: Any,
    angles: Any,
    t: Any,
    a: Any = PAPER_A,
    d: float = PAPER_D,
) -> Scene:
    """The :class:`Scene` of given parameters, for pinning regressions with ``@example``."""
    motion = Motion(
        axes=np.asarray(axes, dtype=float),
        angles=np.asarray(angles, dtype=float),
        t=np.asarray(t, dtype=float),
    )
    K = np.asarray(K, dtype=float)
    a = np.asarray(a, dtype=float)
    sim = simulation_from_motion(K, motion.R[None], motion.t[None], a=a, d=d)
    return Scene(K=K, R=motion.R, t=motion.t, a=a, d=d, sim=sim, motion=motion)


@st.composite
def symmetric_matrices(draw: st.DrawFn, n: int = 3, bound: float = 1.0) -> NDArray[np.float64]:
    """A symmetric n x n matrix with entries in [-bound, bound] (a generic C or Omega)."""
    upper = [draw(_floats(-bound, bound)) for _ in range(n * (n + 1) // 2)]
    M = np.zeros((n, n))
    M[np.triu_indices(n)] = upper
    return M + np.triu(M, 1).T


def nonzero_scalars(lo: float = 0.01, hi: float = 100.0) -> st.SearchStrategy[float]:
    """Nonzero reals of either sign with log-uniform magnitude in [lo, hi]."""
    return st.tuples(log_uniform(lo, hi), st.sampled_from([1.0, -1.0])).map(lambda p: p[0] * p[1])


# --- the objects a conformance check feeds to an implementation ----------------------------------


@st.composite
def fundamental_pairs(draw: st.DrawFn, *, K: NDArray[np.float64] | None = None) -> FundamentalPair:
    """A float image pair in general position (see the module docstring)."""
    scene = draw(scenes(3, K=K))
    sim = scene.sim
    return FundamentalPair(
        F=sim.F[0, 0], e=sim.e[0, 0], s=float(sim.s[0, 0]), K=scene.K, R=scene.R[0], t=scene.t[0]
    )


@st.composite
def projective_cameras(draw: st.DrawFn, *, exact: bool = False) -> ProjectiveCamera:
    """Camera 2 of a float scene in general position, or an exact one (``exact``: fmpq
    object arrays, ``P = K [R | t] H`` with ``H = [[K^-1, 0], [a^T, d]]``)."""
    if exact:
        K, R, t = draw(_small_rational_motion())
        q = st.fractions(-1, 1, max_denominator=100)
        a = _fmpq_array([draw(q) for _ in range(3)])
        d = _fmpq_array([draw(q.filter(lambda v: v != 0))])[0]
        H = np.zeros((4, 4), dtype=object)
        H[...] = _fmpq_array(np.zeros((4, 4), dtype=int).astype(object))
        H[:3, :3] = _inverse_upper(K)
        H[3, :3] = a
        H[3, 3] = d
        P = K @ np.concatenate([R, t[:, None]], axis=1) @ H
        return ProjectiveCamera(P=P, H=H, s=_fmpq_array([1])[0], K=K)
    scene = draw(scenes(3))
    sim = scene.sim
    H = sim.H[0] if sim.H.ndim == 3 else sim.H
    return ProjectiveCamera(P=sim.P[0, 0], H=H, s=sim.s_quadric[0, 0], K=scene.K)


# --- the motion families of the critical-motion study ----------------------------------------

#: The named motion families of :func:`selfcal.simulate` (``motion=``): ``general`` and the
#: critical candidates (pure translation, parallel axes, planar, orbital, fixating, half turns).
MOTION_FAMILIES: tuple[str, ...] = ("general", "pure_translation", "parallel_axes", "planar",
                                    "orbital", "fixating", "half_turns")


@st.composite
def family_simulations(
    draw: st.DrawFn,
    motion: str | st.SearchStrategy[str] | None = None,
    n_images: int | st.SearchStrategy[int] | None = None,
    *,
    departure: float = 0.0,
    exact: bool = False,
) -> Any:
    """One trial of a motion family: a :class:`selfcal.Simulation` (float64 from
    :func:`selfcal.simulate`, or exact rationals from
    :func:`selfcal.exact.simulation_from_family_exact` with ``exact=True``, where ``departure``
    is a rational Cayley parameter). ``n_images`` None draws 3..6; ``motion`` None draws a
    family from
    :data:`MOTION_FAMILIES`; the draw itself is keyed by a seed Hypothesis shrinks."""
    from selfcal import simulate
    from selfcal.exact import simulation_from_family_exact

    if motion is None:
        motion = st.sampled_from(MOTION_FAMILIES)
    family = draw(motion) if isinstance(motion, st.SearchStrategy) else motion
    if family not in MOTION_FAMILIES:
        raise ValueError(f"motion: expected one of {MOTION_FAMILIES} but got {family!r}")
    if n_images is None:
        n_images = st.integers(3, 6)
    n = draw(n_images) if isinstance(n_images, st.SearchStrategy) else n_images
    seed = draw(st.integers(0, 2**32 - 1))
    if exact:
        return simulation_from_family_exact(family, n, seed=seed, departure=departure)
    return simulate(n, 1, seed, motion=family, departure=departure)
