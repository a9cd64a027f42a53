"""Real captures with ground truth, shipped with selfcal for tests and studies on real data.

Four public multi-view captures, compacted into ``selfcal/datasets/data/`` with the
originators' READMEs and an ATTRIBUTION file (cite them; their terms, not selfcal's licence,
govern them):

* ``"fountain-p11"``: Strecha et al. (CVPR 2008), 10 views, SIFT keypoints and pairwise
  matches joined into tracks; the ground-truth K, no poses;
* ``"temple-sparse-ring"``, ``"dino-sparse-ring"``: Middlebury multi-view stereo (Seitz et
  al., CVPR 2006), 16 views each with K, R, t; the tracks are found in the shipped images by
  :func:`tracks_from_images`;
* ``"model-house"``: Oxford VGG's Model House, 10 views, n-view corner matches, VGG's cameras
  and 3-D points.

:func:`load` returns a :class:`Dataset`: tracks ``x`` (n_images, n_points, 2) in pixels with
NaN where a point is not seen, the ground truth, the citation. :func:`sampson_errors` and
:func:`reprojection_errors` measure tracks against known cameras (Hartley and Zisserman,
sec. 11.4.3, 12.2). These are captures close to the critical motions of constant-K
self-calibration (the rings turn about one axis, the fountain's and the house's rotations
nearly so): real counterparts of the paper's section 3.3 simulations and of finding B6.
"""

from selfcal.datasets._cameras import (
    fundamental_from_cameras,
    krt_from_cameras,
    reprojection_errors,
    sampson_errors,
    triangulate_tracks,
)
from selfcal.datasets._catalogue import NAMES
from selfcal.datasets._load import Dataset, load, load_images, names
from selfcal.datasets._tracks import Tracks, tracks_from_images, tracks_from_matches

__all__ = [
    "NAMES",
    "Dataset",
    "Tracks",
    "fundamental_from_cameras",
    "krt_from_cameras",
    "load",
    "load_images",
    "names",
    "reprojection_errors",
    "sampson_errors",
    "tracks_from_images",
    "tracks_from_matches",
    "triangulate_tracks",
]
