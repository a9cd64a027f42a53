"""The objects the strategies of :mod:`selfcal.testing.strategies` draw: a :class:`Motion`
(axis-angle parameters of images 2..n), a :class:`Scene` (K, motions, the plane of the ``H`` of
section 3.3 of the paper and its simulation), and the two inputs a conformance check feeds to an
implementation, a :class:`FundamentalPair` (F, e', the Kruppa scale s of eq. (1)) and a
:class:`ProjectiveCamera` (P, H, the scale s' of eq. (3)).

Float and rational strategies (:mod:`selfcal.testing._rational`) build the same objects.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import rotation_from_axis_angle
from selfcal._simulate import Simulation

__all__ = ["Motion", "Scene", "FundamentalPair", "ProjectiveCamera"]


@dataclass(frozen=True)
class Motion:
    """Motions of images 2..n relative to image 1, with the parameters they came from."""

    axes: NDArray[np.float64]  # (m, 3), unit
    angles: NDArray[np.float64]  # (m,)
    t: NDArray[np.float64]  # (m, 3)

    @property
    def R(self) -> NDArray[np.float64]:
        """(m, 3, 3) rotations (Rodrigues)."""
        return rotation_from_axis_angle(self.axes, self.angles)

    @property
    def n_images(self) -> int:
        return int(self.t.shape[0]) + 1


@dataclass(frozen=True)
class Scene:
    """A drawn K, motion and plane, and the exact data of one trial (batch axis of size 1).

    ``motion`` holds the axis-angle parameters of float scenes (None for rational scenes,
    whose rotations are Cayley transforms); ``R`` and ``t`` are (n-1, 3, 3) and (n-1, 3)."""

    K: NDArray[Any]
    R: NDArray[Any]
    t: NDArray[Any]
    a: NDArray[Any]
    d: Any
    sim: Simulation
    motion: Motion | None = None

    @property
    def n_images(self) -> int:
        return int(self.t.shape[0]) + 1


@dataclass(frozen=True)
class FundamentalPair:
    """One image pair (1, 2): ``F`` (x2^T F x1 = 0), the epipole ``e`` (= e'_2 = K t, the
    left null vector of F), the Kruppa scale ``s`` (= 1 / det(K)^2, eq. (1)), and the K, R, t
    it came from. Float64 arrays, or object arrays of SymPy Rationals for rational pairs."""

    F: NDArray[Any]
    e: NDArray[Any]
    s: Any
    K: NDArray[Any]
    R: NDArray[Any]
    t: NDArray[Any]


@dataclass(frozen=True)
class ProjectiveCamera:
    """One projective camera ``P`` (camera 1 is ``[I | 0]``) with the ``H`` of section 3.3
    that upgrades it (``P = K [R | t] H``), its scale ``s'`` (1 for that H, eq. (3)) and K."""

    P: NDArray[Any]
    H: NDArray[Any]
    s: Any
    K: NDArray[Any]
