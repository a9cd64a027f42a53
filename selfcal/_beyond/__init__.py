"""Beyond the paper (issue 7): does conditioning predict real calibration error, and is the
comparison intrinsic? End-to-end self-calibration from noisy images, a gauge study of the
condition numbers, and cross-checks with OpenCV and PoseLib.

Entry point: :func:`run_beyond` (called by ``selfcal audit``).
"""

from __future__ import annotations

from selfcal._beyond._run import SIZES, run_beyond

__all__ = ["SIZES", "run_beyond"]
