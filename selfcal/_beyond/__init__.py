"""Beyond the paper (issue 7): does conditioning predict real calibration error, and is the
comparison intrinsic? End-to-end self-calibration from noisy images, a gauge study of the
condition numbers, and cross-checks with OpenCV and PoseLib.

Entry point: :func:`run_beyond`.
"""

from __future__ import annotations

__all__: list[str] = []
