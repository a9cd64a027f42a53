"""The nonlinear refinement of the linear steps (selfcal/images/_refine.py): what it calls a
camera."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import selfcal
from selfcal.images import normalizing_intrinsics, refine_kruppa, refine_quadric
from selfcal.images._refine import REFINE_TOL

#: A 640 x 480 camera.
WIDTH, HEIGHT = 640.0, 480.0
K_TRUE = np.array([[700.0, 0.0, 320.0], [0.0, 700.0, 240.0], [0.0, 0.0, 1.0]])
#: The principal point at the end of an exact refinement, relative: the refinement stops at
#: ``REFINE_TOL`` relative change (measured 7e-15 here), far inside this.
PRINCIPAL_POINT_RTOL = REFINE_TOL

#: A focal length 1e-7 of the image size, at the principal point: the conic of a point.
POINT_CONIC_START = np.array([[1e-4, 0.0, 320.0], [0.0, 1e-4, 240.0], [0.0, 0.0, 1.0]])


def _fixating_simulation() -> selfcal.Simulation:
    """Four views whose optical axes all pass through one point (fixating cameras): the
    Kruppa equations are then solved by the conic of the image of that point, the principal
    point, as well as by camera conics."""
    rng = np.random.default_rng(1)
    target = np.array([0.0, 0.0, 5.0])
    R, t = [], []
    for _ in range(3):
        centre = target + 5 * Rotation.from_rotvec(0.4 * rng.normal(size=3)).apply([0.0, 0.0, -1.0])
        z = (target - centre) / np.linalg.norm(target - centre)
        x = np.cross([0.0, 1.0, 0.0], z)
        x /= np.linalg.norm(x)
        rotation = np.stack([x, np.cross(z, x), z])
        R.append(rotation)
        t.append(-rotation @ centre)
    return selfcal.simulation_from_motion(K_TRUE, np.array(R)[None], np.array(t)[None], pairs="all")


def test_a_refinement_ending_at_the_conic_of_a_point_is_no_camera() -> None:
    """From the point's conic the refinement stays there (a zero residual): with the frame of
    the pixels it is not valid; without a frame only definiteness is judged, and it passes
    (the control of what the frame adds)."""
    sim = _fixating_simulation()
    K_N = normalizing_intrinsics(WIDTH, HEIGHT)
    judged = refine_kruppa(sim.F[0], sim.e[0], POINT_CONIC_START, frame=K_N)
    assert judged.K[0, 0] < 1e-3 * (WIDTH + HEIGHT) and not judged.valid
    assert refine_kruppa(sim.F[0], sim.e[0], POINT_CONIC_START).valid


def test_a_camera_conic_is_valid_in_its_frame() -> None:
    """Control: from the true K of the same scene the refinement ends at a camera's conic (on
    the fixating family: any focal length with the principal point fits), valid with the frame."""
    sim = _fixating_simulation()
    fit = refine_kruppa(sim.F[0], sim.e[0], K_TRUE, frame=normalizing_intrinsics(WIDTH, HEIGHT))
    assert fit.valid and fit.K[0, 0] > 0.1 * (WIDTH + HEIGHT)
    np.testing.assert_allclose(fit.K[:2, 2], K_TRUE[:2, 2], rtol=PRINCIPAL_POINT_RTOL)


@pytest.mark.parametrize("frame", [np.eye(2), np.diag([1.0, -1.0, 1.0]), np.array([[1.0, 0, 0], [1, 1, 0], [0, 0, 1]])])
def test_a_frame_that_is_no_intrinsics_is_refused(frame: np.ndarray) -> None:
    sim = _fixating_simulation()
    with pytest.raises(ValueError, match="frame"):
        refine_quadric(sim.P[0, 1:], K_TRUE, np.zeros(3), frame=frame)
