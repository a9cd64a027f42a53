"""selfcal: a numerical audit of camera self-calibration conditioning.

Kruppa (absolute conic) vs absolute dual quadric coefficient matrices, after Huang, Sun and Hu,
"Analysis on the Robustness of Camera Self-calibration in Terms of Conditioning Number", Acta
Automatica Sinica, 2006.

Conventions (used everywhere):

* ``x = vech(C) = (c11, c12, c13, c22, c23, c33)`` for ``C = K K^T``;
  ``y = vech(Omega*) = (O11, O12, O13, O22, O23, O33, O14, O24, O34, O44)``.
* Equation rows in the order (11, 12, 13, 22, 23, 33).
* Pairs (1, k): ``e'_k`` is camera 1's centre seen in image k, ``F_k`` maps image 1 to image k.
* Quadric side: camera 1 is ``[I | 0]``; the k-th equation is ``L y - s'_k R_k y = 0``.
"""

from selfcal._calibrate import calibrate_kruppa, calibrate_quadric, intrinsics_from_conic
from selfcal._exact import (
    PAPER_A_EXACT,
    PAPER_D_EXACT,
    PAPER_K_EXACT,
    is_zero_exact,
    null_space_exact,
    proportional_exact,
    rank_exact,
    rationals_from_numbers,
    rotation_from_cayley,
    simulation_from_rationals,
)
from selfcal._executor import merge_monte_carlo, run_sweep, split_monte_carlo
from selfcal._geometry import (
    cross_matrix,
    dual_quadric_from_homography,
    epipole_from_motion,
    fundamental_from_motion,
    homography_from_plane,
    kruppa_scale_from_intrinsics,
    projective_cameras_from_motion,
    rotation_from_axis_angle,
)
from selfcal._linalg import CONDITION_KINDS, condition_number, row_normalize, singular_values
from selfcal._matrices import kruppa_blocks, kruppa_matrix, quadric_blocks, quadric_matrix
from selfcal._montecarlo import monte_carlo
from selfcal._precision import (
    LADDER_DIGITS,
    ConditionEnclosure,
    OrderingCounts,
    certify_order,
    condition_enclosure,
    condition_enclosures,
    condition_number_precise,
    condition_numbers_precise,
    confirm_monte_carlo,
    confirm_orderings,
    confirm_summaries,
    gram_eigenvalue_enclosures,
    json_from_confirmation,
    monte_carlo_certified,
    monte_carlo_precise,
    plot_precision_ladder,
    precision_ladder,
    simulate_certified,
    simulate_precise,
    singular_values_precise,
    summary_enclosure,
    working_precision,
)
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

__version__ = "0.1.0"

__all__ = [
    "CONDITION_KINDS",
    "ConditionEnclosure",
    "LADDER_DIGITS",
    "OrderingCounts",
    "PAPER_A",
    "PAPER_A_EXACT",
    "PAPER_D",
    "PAPER_D_EXACT",
    "PAPER_K",
    "PAPER_K_EXACT",
    "Simulation",
    "calibrate_kruppa",
    "calibrate_quadric",
    "certify_order",
    "condition_enclosure",
    "condition_enclosures",
    "condition_number",
    "condition_number_precise",
    "condition_numbers_precise",
    "confirm_monte_carlo",
    "confirm_orderings",
    "confirm_summaries",
    "cross_matrix",
    "dual_quadric_from_homography",
    "epipole_from_motion",
    "fundamental_from_motion",
    "gram_eigenvalue_enclosures",
    "homography_from_plane",
    "image_pairs",
    "intrinsics_from_conic",
    "is_zero_exact",
    "json_from_confirmation",
    "kruppa_blocks",
    "kruppa_matrix",
    "kruppa_scale_from_intrinsics",
    "merge_monte_carlo",
    "monte_carlo",
    "run_sweep",
    "split_monte_carlo",
    "monte_carlo_certified",
    "monte_carlo_precise",
    "null_space_exact",
    "perturb_scales",
    "plot_precision_ladder",
    "precision_ladder",
    "projective_cameras_from_motion",
    "proportional_exact",
    "quadric_blocks",
    "quadric_matrix",
    "rank_exact",
    "rationals_from_numbers",
    "rotation_from_axis_angle",
    "rotation_from_cayley",
    "row_normalize",
    "simulate",
    "simulate_certified",
    "simulate_precise",
    "simulation_from_motion",
    "simulation_from_rationals",
    "singular_values",
    "singular_values_precise",
    "summary_enclosure",
    "unvech",
    "vech",
    "working_precision",
]
