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
    "PAPER_A",
    "PAPER_D",
    "PAPER_K",
    "Simulation",
    "calibrate_kruppa",
    "calibrate_quadric",
    "condition_number",
    "cross_matrix",
    "dual_quadric_from_homography",
    "epipole_from_motion",
    "fundamental_from_motion",
    "homography_from_plane",
    "image_pairs",
    "intrinsics_from_conic",
    "kruppa_blocks",
    "kruppa_matrix",
    "kruppa_scale_from_intrinsics",
    "monte_carlo",
    "perturb_scales",
    "projective_cameras_from_motion",
    "quadric_blocks",
    "quadric_matrix",
    "rotation_from_axis_angle",
    "row_normalize",
    "simulate",
    "simulation_from_motion",
    "singular_values",
    "unvech",
    "vech",
]
