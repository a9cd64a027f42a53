"""The thresholds of the diagnosis of a capture (critical motion sequences, Sturm 1997, 2000;
paper sections 2-3), shared by the diagnosis of metric cameras (:mod:`selfcal._diagnose`) and
of projective cameras and tracks (:mod:`selfcal._diagnose_projective`)."""

from __future__ import annotations

__all__ = ["CAMERA_FILE_PRECISION", "NEAR_CRITICAL_GAP"]

#: A method is near-critical when the singular value that separates its solution from the rest
#: of the null space is below this fraction of the largest (row-equilibrated matrix, or the
#: scale-free equations' column-scaled Jacobian): image noise of 0.5 px in a 1000 px image
#: perturbs the equations by ~5e-4 relative, so a gap below 1e-3 (a factor 2 of margin) can be
#: closed by the noise of an ordinary capture.
NEAR_CRITICAL_GAP = 1e-3

#: The relative precision of cameras read from a file: seven digits, as a camera file written
#: with %.7g holds them (exact cameras agree to ~1e-14). Metric cameras whose K factors spread
#: by less are one K; projective cameras' equations are judged against this inconsistency.
CAMERA_FILE_PRECISION = 1e-6
