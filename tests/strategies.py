"""Shared Hypothesis strategies (and the residual ledger) for selfcal's tests.

The strategies are public, in :mod:`selfcal.testing.strategies` (so that other projects'
conformance tests can use them); they are re-exported here under the names the tests use.

:data:`LEDGER` keeps the largest residual each invariant test saw, in units of its tolerance's
scale (a multiple of eps); set ``SELFCAL_RESIDUAL_LEDGER=path.json`` to have it written at exit.
"""

from __future__ import annotations

import atexit
import json
import math
import os
from typing import Any

import numpy as np
import sympy as sp
from hypothesis import strategies as st
from numpy.typing import NDArray

from selfcal.testing.strategies import *  # noqa: F403
from selfcal.testing.strategies import __all__ as _STRATEGIES
from selfcal.testing.strategies import nonzero_scalars, scenes

__all__ = [
    *_STRATEGIES,
    "LEDGER",
    "KERNEL_MAGNITUDE_RANGE",
    "KERNEL_BATCH_SIZES",
    "kernel_floats",
    "float_kernel_inputs",
    "term_sizes",
    "bits",
    "exact_tolerance",
]


# --- zero-noise exactness -------------------------------------------------------------------

#: Zero-noise images give K to the rounding of the chain: the pixels' rounding, amplified by
#: the chain's conditioning. The fundamental matrices are estimated in pixels, whose entries
#: span the square of the image size, so the data of the scale-free equations carry a rounding
#: of about eps (w + h)^2 relative to their unit entries, in pixel coordinates and (F being
#: formed in pixels before K_N normalises it) in normalised ones; their solution amplifies it
#: by about the inverse of their gap (the smallest over the largest singular value of their
#: Jacobian there, ``res.gap``: the solution's first-order condition number). The bound is
#: this many eps (w + h)^2 / gap, and never below :data:`EXACT_TOL_FLOOR`. Measured over 300
#: drawn captures, the 5 route variants, both coordinates and both backends (6,000 runs): at
#: most 0.56, 99 % below 0.075; one draw of the thorough profile reached 5.4 (the NumPy
#: backend, Kruppa in normalised coordinates, 7 views). The fixed bound this replaces (1e-9,
#: times max(1, (w + h)^2 / 1e6) in pixels) was exceeded in 3 of 1,600 dual-quadric runs in
#: pixels (up to 1.35 times, at gaps near 1e-3) and by that draw in normalised coordinates.
EXACT_EPS_SPAN_PER_GAP = 16.0
#: Below this the bound does not go: three orders above the error of the well-conditioned
#: captures in normalised coordinates (measured up to 2e-12 relative of fx).
EXACT_TOL_FLOOR = 1e-9


def exact_tolerance(image_size: tuple[float, float], gap: float) -> float:
    """The bound on the relative error of fx at zero noise for an image of ``image_size`` px
    and a route's ``gap`` (``res.gap``)."""
    span = (image_size[0] + image_size[1]) ** 2
    return max(EXACT_TOL_FLOOR, EXACT_EPS_SPAN_PER_GAP * float(np.finfo(np.float64).eps) * span / gap)


# --- residual ledger -------------------------------------------------------------------------


class _Ledger:
    """Largest residual / scale seen per invariant (both dimensionless)."""

    def __init__(self) -> None:
        self.worst: dict[str, float] = {}

    def record(self, name: str, residual: Any, scale: Any) -> float:
        """Record ``max(residual / scale)`` (arrays broadcast) under ``name``; return it."""
        residual = np.asarray(residual, dtype=float)
        scale = np.asarray(scale, dtype=float)
        # 0 / 0 (an exact zero where the scale is 0) counts as 0, x / 0 as inf
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios = np.where(residual == 0, 0.0, residual / scale)
        ratio = float(np.max(ratios)) if ratios.size else 0.0
        if ratio > self.worst.get(name, -math.inf):
            self.worst[name] = ratio
        return ratio

    def dump(self) -> None:
        path = os.environ.get("SELFCAL_RESIDUAL_LEDGER")
        if path and self.worst:
            with open(path, "w", encoding="utf-8") as handle:
                json.dump(dict(sorted(self.worst.items())), handle, indent=2)
                handle.write("\n")


LEDGER = _Ledger()
atexit.register(LEDGER.dump)


# --- float inputs of the coefficient kernels (C and array-API targets) -------------------------

#: Magnitudes of generic kernel inputs (log-uniform, either sign, or exactly 0). The identities
#: of the derivation hold for every F, e, P, s, so the kernels are tested well beyond the
#: geometric range (a scene's F has entries from ~1e-9 to ~1, e' up to ~1e4); entries of degree
#: 3 stay within (1e-6)^3 .. (1e6)^3, far from underflow and overflow.
KERNEL_MAGNITUDE_RANGE = (1e-6, 1e6)
#: Batch sizes of kernel inputs.
KERNEL_BATCH_SIZES = st.integers(1, 6)


@st.composite
def kernel_floats(draw: st.DrawFn, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """A float64 array of ``shape``: entries 0 or +-log-uniform in KERNEL_MAGNITUDE_RANGE."""
    size = int(np.prod(shape)) if shape else 1
    entry = st.one_of(st.just(0.0), nonzero_scalars(*KERNEL_MAGNITUDE_RANGE))
    return np.array([draw(entry) for _ in range(size)], dtype=np.float64).reshape(shape)


@st.composite
def float_kernel_inputs(
    draw: st.DrawFn,
    inputs: tuple[tuple[str, tuple[int, ...]], ...],
    geometric: bool = True,
) -> dict[str, NDArray[np.float64]]:
    """Float64 inputs of one batch for a kernel family, keyed by argument name (``inputs`` is
    the family's ``(name, trailing shape)`` list): either generic arrays
    (:func:`kernel_floats`) or, with ``geometric``, the F, e', s (Kruppa) or P, s' (quadric)
    of a drawn scene."""
    if not geometric or draw(st.booleans()):
        n = draw(KERNEL_BATCH_SIZES)
        return {name: draw(kernel_floats((n, *shape))) for name, shape in inputs}
    sim = draw(scenes()).sim
    names = {name for name, _ in inputs}
    data = {"F": sim.F[0], "e": sim.e[0], "P": sim.P[0]}
    data["s"] = sim.s_quadric[0] if "P" in names else sim.s[0]
    K = sim.K
    data["theta"] = np.array([[K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]]])  # (1, 5): fx fy skew u0 v0
    return {name: np.ascontiguousarray(data[name], dtype=np.float64) for name in names}


# --- comparing float kernels ------------------------------------------------------------------


def term_sizes(family: Any, inputs: dict[str, NDArray[np.float64]]) -> NDArray[np.float64]:
    """(n, rows, cols): each entry of a :class:`symbolic.derivation.Family` evaluated with every
    coefficient and input replaced by its absolute value (the scale of its rounding error);
    ``inputs`` are batches with the batch axis first."""
    from symbolic import _printing

    gens = _printing.generators(family)
    values = {}
    for sym in gens:
        arg, index = family.components[sym]
        values[sym] = np.abs(inputs[arg][(slice(None), *index)])
    n = int(inputs[family.inputs[0][0]].shape[0])
    rows, cols = family.matrix.shape
    out = np.zeros((n, rows, cols))
    for i in range(rows):
        for j in range(cols):
            entry = sp.expand(family.matrix[i, j])
            if entry == 0:
                continue
            for coefficient, monomial in _printing.terms(entry, gens):
                term = np.full(n, float(abs(coefficient)))
                for sym, k in zip(gens, monomial, strict=True):
                    if k:
                        term = term * values[sym] ** k
                out[:, i, j] += term
    return out


def bits(a: Any) -> NDArray[np.uint64]:
    """The float64 bit patterns of ``a`` (bitwise equality tells -0.0 from 0.0)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)

