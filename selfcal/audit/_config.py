"""Settings of the audit: the paper's stated setting as defaults, and the grids over every choice
the paper left open."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from selfcal._simulate import PAPER_A, PAPER_D

__all__ = [
    "AuditConfig",
    "KINDS",
    "PLANES",
    "ANGLE_RANGES",
    "CLAIM_IDS",
    "BEYOND_IDS",
    "CRITICAL_IDS",
    "COVARIANCE_IDS",
    "REAL_IDS",
    "CLAIM_TEXT",
]

#: All condition-number kinds (selfcal.CONDITION_KINDS).
KINDS: tuple[str, ...] = ("plain", "effective", "dehomogenised")

CLAIM_IDS: tuple[str, ...] = tuple(f"C{i}" for i in range(1, 15))

#: The findings of the study beyond the paper (selfcal.beyond); one stage computes them all.
BEYOND_IDS: tuple[str, ...] = tuple(f"B{i}" for i in range(1, 6))
#: The finding of the critical-motions study (selfcal.audit._critical).
CRITICAL_IDS: tuple[str, ...] = ("B6",)
#: The finding of the first-order error prediction (selfcal.audit._covariance).
COVARIANCE_IDS: tuple[str, ...] = ("B7",)
#: The findings of the real captures (selfcal.audit._real).
REAL_IDS: tuple[str, ...] = ("R1", "R2", "R3", "R4")

#: Projective frames (a, d) of H = [[K^-1, 0], [a^T, d]]: the paper's, and others it claims are
#: equivalent (footnote 2). "random" draws a standard-normal a and d = +-exp(z) per trial.
PLANES: dict[str, dict[str, Any]] = {
    "paper": {"a": PAPER_A.tolist(), "d": PAPER_D},
    "a=0, d=1": {"a": [0.0, 0.0, 0.0], "d": 1.0},
    "a=(1,2,3), d=5": {"a": [1.0, 2.0, 3.0], "d": 5.0},
    "random": {"a": "random", "d": "random"},
}

#: Rotation-angle ranges in radians (uniform draws); the first is the default.
ANGLE_RANGES: dict[str, tuple[float, float]] = {
    "0-180 deg": (0.0, float(np.pi)),
    "0-10 deg": (0.0, float(np.pi / 18)),
    "10-45 deg": (float(np.pi / 18), float(np.pi / 4)),
    "45-90 deg": (float(np.pi / 4), float(np.pi / 2)),
    "90-180 deg": (float(np.pi / 2), float(np.pi)),
}


@dataclass(frozen=True)
class AuditConfig:
    """Every setting of one audit run; serialised into claims.json.

    Defaults follow the paper's stated setting (section 3.3, sections 4 and 5): its K, a, d;
    100 trials; 3 images for section 4 and 3 to 6 for section 5; scale noise 10 % to 150 % in
    steps of 10 %; row normalisation on. Where the paper is silent the default is the most
    natural reading, and a grid of alternatives is swept.
    """

    seed: int = 20060104
    trials: int = 100
    quick: bool = False
    images: int = 3
    noise_levels: tuple[float, ...] = tuple(round(0.1 * i, 10) for i in range(1, 16))
    noise_laws: tuple[str, ...] = ("std", "variance")
    calibration_levels: tuple[float, ...] = (0.02, 0.04, 0.10)
    image_counts: tuple[int, ...] = (3, 4, 5, 6)
    translation_scales: tuple[float, ...] = (1e-3, 1e-2, 1e-1, 1.0, 1e1, 1e2, 1e3)
    angle_grid_deg: tuple[float, ...] = (1.0, 2.0, 5.0, 10.0, 20.0, 45.0, 90.0, 135.0, 180.0)
    precision_digits: tuple[int, ...] = (30, 50, 100)
    only: tuple[str, ...] = field(default_factory=tuple)

    @classmethod
    def quick_config(
        cls, seed: int, trials: int | None = None, only: tuple[str, ...] = (), **overrides: Any
    ) -> AuditConfig:
        """A small, fast run for CI smoke tests: fewer trials and grid points."""
        settings: dict[str, Any] = {
            "noise_levels": (0.1, 0.5, 1.0, 1.5),
            "translation_scales": (1e-2, 1.0, 1e2),
            "angle_grid_deg": (5.0, 45.0, 180.0),
            "precision_digits": (30,),
        }
        settings.update(overrides)
        return cls(seed=seed, trials=trials or 20, quick=True, only=only, **settings)

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["planes"] = PLANES
        data["angle_ranges"] = {k: list(v) for k, v in ANGLE_RANGES.items()}
        data["kinds"] = list(KINDS)
        return data


#: The claims as stated in shared/paper/claims.md (id -> (where in the paper, claim)).
CLAIM_TEXT: dict[str, tuple[str, str]] = {
    "C1": (
        "sec. 4 (1), fig. 1",
        "3 images, exact scale factors, 100 trials: cond(B) is larger than cond(A) in every trial.",
    ),
    "C2": (
        "sec. 4 (2), fig. 2",
        '3 images; zero-mean Gaussian noise on the scale factors, its "variance" from 10% to 150% of the true value in steps of 10%, 100 trials a level: both the mean and the variance of cond(B) exceed those of cond(A), so B is more sensitive to scale errors.',
    ),
    "C3": ("sec. 5 (1)", "4 and 5 images, exact scale factors: cond(B) > cond(A) always."),
    "C4": ("sec. 5 (2)", "4 and 5 images with noisy scale factors: as C2."),
    "C5": (
        "sec. 5 (3)",
        "From 3 to 6 images the condition number of both methods falls; largest at 3, smallest at 6, the biggest fall from 3 to 4, little gain past some count.",
    ),
    "C6": (
        "remark 1",
        "The size of the translation does not affect the Kruppa condition number; it does affect the quadric one.",
    ),
    "C7": (
        "remark 2",
        "For both methods the condition number depends on the size of the rotation angle.",
    ),
    "C8": ("remark 3", "Row normalisation lowers the condition number."),
    "C9": (
        "remark 4",
        "Linear calibration (SVD null vector, then K) with scale-factor noise of 2% and 4% gives K close to the truth; with 10% it is far off.",
    ),
    "C10": (
        "sec. 3.3, footnote 2",
        "a and d may be any numbers; their values do not affect the results.",
    ),
    "C11": (
        "sec. 2.1.1",
        "One fundamental matrix gives at most two independent constraints on C, so at least 3 images are needed.",
    ),
    "C12": ("sec. 3.3", "With F and e' as above, s = 1/det(K)^2; with H as above, s' = 1."),
    "C13": (
        "sec. 2.2",
        "The absolute dual quadric is a rank-3 symmetric 4x4 matrix whose projection is C = K K^T (eq. 3).",
    ),
    "C14": (
        "abstract, sec. 6",
        "The absolute-conic (Kruppa) method is more robust than the absolute-quadric one, contrary to the literature (Hartley and Zisserman).",
    ),
}
