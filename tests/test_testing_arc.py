"""The simulated captures (selfcal/testing/_arc.py): the same seed the same capture, the
truth in the gauge and projecting onto the pixels at zero noise, the share of observations
seen, and the start near the truth."""

from __future__ import annotations

import numpy as np

from selfcal._validation import EPS
from selfcal.images import _bundle as ba
from selfcal.testing._arc import arc_capture, look_at

#: Projections of the truth against the noise-free pixels: the same arithmetic moved into the
#: gauge (a similarity and a division), a few eps of the pixel magnitude; 64 eps of max |x|.
PROJECTION_REL_TOL = 64 * EPS


def test_the_same_seed_gives_the_same_capture() -> None:
    a, b, c = arc_capture(4, 30, seed=3), arc_capture(4, 30, seed=3), arc_capture(4, 30, seed=4)
    assert np.array_equal(a.x, b.x, equal_nan=True) and np.array_equal(a.start.X, b.start.X)
    assert not np.array_equal(a.x, c.x, equal_nan=True)


def test_the_truth_is_in_the_gauge_and_projects_onto_the_pixels() -> None:
    capture = arc_capture(5, 200, sigma=0.0, visibility=0.6, seed=1)
    truth = capture.truth
    assert np.allclose(truth.R[0], np.eye(3), atol=ba.START_GAUGE_TOL)
    assert np.max(np.abs(truth.t[0])) < ba.START_GAUGE_TOL
    assert abs(np.linalg.norm(truth.t[1]) - 1) < ba.START_GAUGE_TOL
    r = ba.reprojection_residuals(ba._params(capture.K), truth, capture.x)
    assert np.max(np.abs(r)) < PROJECTION_REL_TOL * np.nanmax(np.abs(capture.x))
    seen = ~np.isnan(capture.x[..., 0])
    # 1000 observations: the share seen within 5 standard deviations (~0.08) of 0.6
    assert abs(seen.mean() - 0.6) < 0.08
    assert np.array_equal(capture.x[seen], capture.x_all[seen])
    # every point in front of every camera, inside the image
    Xc = np.einsum("kab,jb->kja", truth.R, truth.X) + truth.t[:, None]
    assert np.all(Xc[..., 2] > 0)
    assert np.all((capture.x_all >= 0) & (capture.x_all <= [1280, 960]))


def test_the_start_is_near_the_truth_and_in_the_gauge() -> None:
    capture = arc_capture(6, 100, seed=2)
    start = ba._validated_start(capture.start, capture.x)
    assert np.max(np.abs(start.X - capture.truth.X)) < 0.2
    assert 0.85 < capture.K_start[0, 0] / capture.K[0, 0] < 1.15


def test_look_at_aims_the_optical_axis() -> None:
    centre = np.array([[3.0, 1.0, -4.0]])
    target = np.array([[0.5, 0.0, 0.2]])
    R = look_at(centre, target)[0]
    assert np.allclose(R @ R.T, np.eye(3), atol=16 * EPS) and np.linalg.det(R) > 0
    axis = (target - centre)[0] / np.linalg.norm(target - centre)
    assert np.allclose(R[2], axis, atol=16 * EPS)
    assert R[1] @ np.array([0.0, -1.0, 0.0]) > 0
