"""selfcal: a numerical audit of camera self-calibration conditioning.

Kruppa (absolute conic) vs absolute dual quadric coefficient matrices, after Huang, Sun and Hu,
"Analysis on the Robustness of Camera Self-calibration in Terms of Conditioning Number", Acta
Automatica Sinica, 2006.

The top level holds the core pipeline of the paper's section 3: simulate the motions
(:func:`simulate`), build the coefficient blocks and matrices A(s) and B(s')
(:func:`kruppa_matrix`, :func:`quadric_matrix`), normalise rows, take singular values and
condition numbers, calibrate linearly (from the matrices, or from image points with the
first-order covariance of K: :func:`calibrate_images`), and run it batched (:func:`monte_carlo`) or as a sweep
(:func:`run_sweep`). The rest lives in public subpackages:

* :mod:`selfcal.geometry`: rotations, fundamental matrices, epipoles, projective cameras;
* :mod:`selfcal.images`: self-calibration from image points, step by step (two-view geometry,
  projective reconstruction, the linear steps, refinement, bundle adjustment, covariance);
* :mod:`selfcal.exact`: the exact rational tier (python-flint);
* :mod:`selfcal.precise`: the high-precision (mpmath) and certified (arb) tiers;
* :mod:`selfcal.audit`: the audit of the paper's claims C1..C14 and its report;
* :mod:`selfcal.beyond`: the end-to-end study beyond the paper (findings B1..);
* :mod:`selfcal.kernels`: the coefficient kernels on any array-API library (NumPy, CuPy, PyTorch,
  JAX); the same derivation is also printed as a C99 header (``selfcal export``);
* :mod:`selfcal.testing`: a conformance suite and Hypothesis strategies for other projects'
  Kruppa and dual-quadric code;
* :mod:`selfcal.datasets`: four public real captures with ground truth (Strecha's fountain,
  the Middlebury temple and dino rings, VGG's model house), their tracks and their cameras.

Conventions (used everywhere):

* ``x = vech(C) = (c11, c12, c13, c22, c23, c33)`` for ``C = K K^T``;
  ``y = vech(Omega*) = (O11, O12, O13, O22, O23, O33, O14, O24, O34, O44)``.
* Equation rows in the order (11, 12, 13, 22, 23, 33).
* Pairs (1, k): ``e'_k`` is camera 1's centre seen in image k, ``F_k`` maps image 1 to image k.
* Quadric side: camera 1 is ``[I | 0]``; the k-th equation is ``L y - s'_k R_k y = 0``.
"""

from __future__ import annotations

import importlib
import warnings
from typing import Any

from selfcal._calibrate import calibrate_kruppa, calibrate_quadric, intrinsics_from_conic
from selfcal._executor import merge_monte_carlo, run_sweep, split_monte_carlo
from selfcal._linalg import CONDITION_KINDS, condition_number, row_normalize, singular_values
from selfcal._matrices import kruppa_blocks, kruppa_matrix, quadric_blocks, quadric_matrix
from selfcal._montecarlo import monte_carlo
from selfcal._simulate import (
    PAPER_A,
    PAPER_D,
    PAPER_K,
    Simulation,
    image_pairs,
    perturb_scales,
    simulate,
    simulation_from_motion,
)
from selfcal._vech import unvech, vech
from selfcal.images import ImageCalibration, calibrate_images

__version__ = "0.1.0"

__all__ = [
    "CONDITION_KINDS",
    "PAPER_A",
    "PAPER_D",
    "PAPER_K",
    "ImageCalibration",
    "Simulation",
    "calibrate_images",
    "calibrate_kruppa",
    "calibrate_quadric",
    "condition_number",
    "image_pairs",
    "intrinsics_from_conic",
    "kruppa_blocks",
    "kruppa_matrix",
    "merge_monte_carlo",
    "monte_carlo",
    "perturb_scales",
    "quadric_blocks",
    "quadric_matrix",
    "row_normalize",
    "run_sweep",
    "simulate",
    "simulation_from_motion",
    "singular_values",
    "split_monte_carlo",
    "unvech",
    "vech",
]

#: The public subpackages, imported on first attribute access (``selfcal.exact.rank_exact``).
_SUBPACKAGES = (
    "audit", "beyond", "datasets", "exact", "geometry", "images", "kernels", "precise",
    "testing",
)

#: Names that moved from the top level to a subpackage: still importable from ``selfcal`` for
#: this release, with a DeprecationWarning naming the new home.
_MOVED = {
    **{
        name: "selfcal.exact"
        for name in (
            "PAPER_A_EXACT", "PAPER_D_EXACT", "PAPER_K_EXACT", "is_zero_exact", "null_space_exact",
            "proportional_exact", "rank_exact", "rationals_from_numbers", "rotation_from_cayley",
            "simulation_from_rationals",
        )
    },
    **{
        name: "selfcal.geometry"
        for name in (
            "cross_matrix", "dual_quadric_from_homography", "epipole_from_motion",
            "fundamental_from_motion", "homography_from_plane", "kruppa_scale_from_intrinsics",
            "projective_cameras_from_motion", "rotation_from_axis_angle",
        )
    },
    **{
        name: "selfcal.precise"
        for name in (
            "LADDER_DIGITS", "ConditionEnclosure", "OrderingCounts", "certify_order",
            "condition_enclosure", "condition_enclosures", "condition_number_precise",
            "condition_numbers_precise", "confirm_monte_carlo", "confirm_orderings",
            "confirm_summaries", "gram_eigenvalue_enclosures", "json_from_confirmation",
            "monte_carlo_certified", "monte_carlo_precise", "monte_carlo_screened",
            "plot_precision_ladder",
            "precision_ladder", "simulate_certified", "simulate_precise",
            "singular_values_precise", "summary_enclosure", "working_precision",
        )
    },
}


def __getattr__(name: str) -> Any:
    if name in _SUBPACKAGES:
        return importlib.import_module(f"selfcal.{name}")
    if name in _MOVED:
        home = _MOVED[name]
        warnings.warn(
            f"selfcal.{name} has moved to {home}.{name}; the top-level name will be removed",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(importlib.import_module(home), name)
    raise AttributeError(f"module 'selfcal' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*__all__, *_SUBPACKAGES])
