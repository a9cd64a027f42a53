"""The scalar and vector draws every strategy of :mod:`selfcal.testing` composes: floats in a
range (tiny magnitudes drawn as exactly 0), log-uniform lengths, unit vectors, and the ranges of
the intrinsics."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st
from numpy.typing import NDArray

__all__ = [
    "ASPECT_RANGE",
    "FOCAL_RANGE",
    "SKEW_RANGE",
    "TINY_FRACTION",
    "log_uniform",
    "unit_vectors",
]

#: Focal length fx in pixels (log-uniform); the paper's is 1200.
FOCAL_RANGE = (200.0, 4000.0)
#: fy / fx: unequal focal lengths.
ASPECT_RANGE = (0.5, 2.0)
#: skew / fx; the paper's K has skew 0.2 / 1200 ~ 1.7e-4.
SKEW_RANGE = (-0.05, 0.05)

#: Parameters below this fraction of their range's size are drawn as exactly 0: a skew of
#: 1e-303 sends products such as skew / (fx fy) below the normal range, where the relative
#: error bounds of the tests do not hold (underflow is absolute, not relative). Physical
#: parameters are 0 or far above this.
TINY_FRACTION = 1e-9


def _floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Floats in [lo, hi]; magnitudes below TINY_FRACTION * max(|lo|, |hi|) become 0."""
    tiny = TINY_FRACTION * max(abs(lo), abs(hi))
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, allow_subnormal=False).map(
        lambda v: 0.0 if abs(v) < tiny else v
    )


def log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Floats in [lo, hi] whose logarithm is uniform (0 < lo < hi)."""
    return _floats(math.log(lo), math.log(hi)).map(lambda z: min(max(math.exp(z), lo), hi))


@st.composite
def unit_vectors(draw: st.DrawFn) -> NDArray[np.float64]:
    """A unit 3-vector, uniform on the sphere: z uniform in [-1, 1], azimuth in [0, 2 pi)."""
    z = draw(_floats(-1.0, 1.0))
    phi = draw(_floats(0.0, 2 * math.pi))
    r = math.sqrt(max(0.0, 1.0 - z * z))
    return np.array([r * math.cos(phi), r * math.sin(phi), z])
