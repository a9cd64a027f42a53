"""Self-calibration from image points: the pipeline from the points to K and its covariance.

The modules follow the data, each importing only the ones before it:

1. :mod:`~selfcal.images._twoview`: fundamental matrices and epipoles from matched points
   (normalised eight-point, Hartley 1997);
2. :mod:`~selfcal.images._reconstruct`: a projective reconstruction consistent across views
   (Hartley and Zisserman, sec. 9.5, 12.2, 7.1);
3. :mod:`~selfcal.images._linear`: the linear Kruppa (paper eq. (1), (2)) and dual-quadric
   (eq. (3), (4)) steps with their scales estimated, and their refinement;
4. :mod:`~selfcal.images._metric` and :mod:`~selfcal.images._bundle`: the metric bundle
   adjustment from a linear K (H&Z sec. 18.1) and its maximum-likelihood covariance, with the
   reduced camera system (:mod:`~selfcal.images._schur`; H&Z A6.3), the Levenberg-Marquardt
   iteration of many draws at once (:mod:`~selfcal.images._levenberg`) and the dense
   reference it is checked against (:mod:`~selfcal.images._bundle_reference`);
5. :mod:`~selfcal.images._tangents` and :mod:`~selfcal.images._covariance`: the first-order
   covariance of the linear steps (H&Z sec. 5.2);
6. :mod:`~selfcal.images._calibrate`: :func:`calibrate_images`, the entry point (also at the
   top of :mod:`selfcal`).
"""

from __future__ import annotations

from selfcal.images._bundle import BundleAdjustment, bundle_adjust
from selfcal.images._calibrate import calibrate_images
from selfcal.images._calibration import IMAGE_METHODS, ImageCalibration
from selfcal.images._linear import LinearResult, intrinsics_error, kruppa_linear
from selfcal.images._quadric import quadric_linear
from selfcal.images._reconstruct import normalizing_intrinsics, projective_reconstruction
from selfcal.images._refine import refine_kruppa, refine_quadric
from selfcal.images._twoview import epipole_from_fundamental, fundamental_from_points

__all__ = [
    "IMAGE_METHODS",
    "BundleAdjustment",
    "ImageCalibration",
    "LinearResult",
    "bundle_adjust",
    "calibrate_images",
    "epipole_from_fundamental",
    "fundamental_from_points",
    "intrinsics_error",
    "kruppa_linear",
    "normalizing_intrinsics",
    "projective_reconstruction",
    "quadric_linear",
    "refine_kruppa",
    "refine_quadric",
]
