"""The priors (selfcal/images/_priors.py): zero skew, square pixels and a known principal point
on both linear routes and in the bundle adjustment, recovered exactly at zero noise on drawn
captures whose K satisfies them, and held by every result."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import selfcal
from selfcal.images._priors import (
    Priors,
    checked_priors,
    free_basis,
    intrinsics_basis,
    intrinsics_on_priors,
    priors_from_text,
)
from selfcal.testing import strategies

#: Zero-noise captures give K to the rounding of the chain (measured up to 3e-13 of fx on the
#: linear routes with priors, 1e-15 after the bundle adjustment), relative to fx.
EXACT_TOL = 1e-9

#: A parameter the priors hold is set, not estimated: it is exact to the rounding of the
#: pixel frame's shift (a few ulps of the principal point's magnitude).
HELD_TOL = 64 * np.finfo(float).eps

#: The priors of each test: each alone, and all three (practitioners' set).
PRIOR_KINDS = ("zero-skew", "square-pixels", "principal-point", "all")


def _priors(kind: str, K: np.ndarray) -> Priors:
    point = (float(K[0, 2]), float(K[1, 2]))
    return {
        "zero-skew": Priors(zero_skew=True),
        "square-pixels": Priors(square_pixels=True),
        "principal-point": Priors(principal_point=point),
        "all": Priors(True, True, point),
    }[kind]


def _captures(kind: str) -> st.SearchStrategy[strategies.ImageCapture]:
    return strategies.image_captures_on_priors(
        zero_skew=kind in ("zero-skew", "all"), square_pixels=kind in ("square-pixels", "all"), n_images=st.integers(3, 6)
    )


def _assert_held(params: np.ndarray, priors: Priors) -> None:
    fx, fy, skew, u, v = params
    if priors.zero_skew:
        assert abs(skew) <= HELD_TOL * fx
    if priors.square_pixels:
        assert abs(fx - fy) <= HELD_TOL * fx
    if priors.principal_point is not None:
        assert np.allclose([u, v], priors.principal_point, rtol=HELD_TOL, atol=0.0)


@pytest.mark.parametrize("kind", PRIOR_KINDS)
@pytest.mark.parametrize("method", ["kruppa", "quadric", "quadric_rank3"])
@settings(deadline=None, max_examples=max(4, settings.default.max_examples // 20),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(data=st.data())
def test_linear_routes_recover_k_on_their_priors(method: str, kind: str, data: st.DataObject) -> None:
    capture = data.draw(_captures(kind))
    priors = _priors(kind, capture.K)
    res = selfcal.calibrate_images(capture.x, method, image_size=capture.image_size, priors=priors)
    assert res.status == "ok"
    assert np.max(np.abs(res.K - capture.K)) / capture.K[0, 0] <= EXACT_TOL
    _assert_held(np.asarray(res.params), priors)


@pytest.mark.parametrize("kind", PRIOR_KINDS)
@settings(deadline=None, max_examples=max(3, settings.default.max_examples // 30),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(data=st.data(), method=st.sampled_from(["kruppa", "quadric"]))
def test_bundle_adjustment_recovers_k_on_its_priors(kind: str, method: str, data: st.DataObject) -> None:
    """The bundle adjustment holds the priors' parameters (its std there is 0; square pixels
    tie fy to fx, so their std are one) and finds K."""
    capture = data.draw(_captures(kind))
    priors = _priors(kind, capture.K)
    res = selfcal.calibrate_images(capture.x, method, 1.0, image_size=capture.image_size, priors=priors, bundle=True)
    assert np.max(np.abs(res.K - capture.K)) / capture.K[0, 0] <= EXACT_TOL
    params = np.asarray(res.params)
    _assert_held(params, priors)
    std = np.asarray(res.std)
    held = ~np.asarray(intrinsics_basis(priors)).any(axis=1)  # zero rows: held parameters
    assert np.all(std[held] == 0.0) and np.all(std[~held] > 0.0)
    if priors.square_pixels:
        assert std[1] == pytest.approx(std[0], rel=EXACT_TOL)


@settings(deadline=None, max_examples=3, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(capture=strategies.image_captures_on_priors(zero_skew=True, n_images=st.integers(3, 5)))
def test_a_prior_the_capture_breaks_is_not_recovered(capture: strategies.ImageCapture) -> None:
    """Control: square pixels imposed on a capture whose fy is 1.3 fx cannot give its K."""
    K = capture.K.copy()
    K[1, 1] = 1.3 * K[0, 0]
    x = np.array(capture.x)
    x[..., 1] = K[1, 2] + (x[..., 1] - capture.K[1, 2]) * 1.3 * capture.K[0, 0] / capture.K[1, 1]
    try:
        res = selfcal.calibrate_images(x, "kruppa", image_size=capture.image_size, priors=Priors(square_pixels=True))
    except ValueError:
        return  # a refusal is also not the wrong K
    assert np.max(np.abs(res.K - K)) / K[0, 0] > EXACT_TOL


def test_priors_from_text_reads_the_command_line() -> None:
    p = priors_from_text(["zero-skew", "square-pixels", "principal-point=320.5,240"])
    assert p == Priors(True, True, (320.5, 240.0))
    assert p.names == ("zero-skew", "square-pixels", "principal-point=320.5,240")
    assert priors_from_text([]).empty


@pytest.mark.parametrize("text", ["zero_skew", "principal-point=1", "principal-point=a,b", "principal-point=nan,1",
                                  "principal-point=__import__('os'),1"])
def test_priors_from_text_refuses_what_it_cannot_read(text: str) -> None:
    with pytest.raises(ValueError, match="--prior: expected"):
        priors_from_text([text])


def test_checked_priors() -> None:
    assert checked_priors(None) is None and checked_priors(Priors()) is None
    with pytest.raises(TypeError, match="expected None or selfcal.images.Priors"):
        checked_priors({"zero_skew": True})
    with pytest.raises(ValueError, match="principal_point: expected finite"):
        checked_priors(Priors(principal_point=(np.inf, 0.0)))


@pytest.mark.parametrize("kind", PRIOR_KINDS)
def test_bases_free_what_the_priors_leave(kind: str) -> None:
    K = np.array([[800.0, 3.0, 320.0], [0.0, 760.0, 240.0], [0.0, 0.0, 1.0]])
    priors = _priors(kind, K)
    Z = free_basis(priors)
    basis = intrinsics_basis(priors)
    assert basis is not None and np.linalg.matrix_rank(basis) == Z.shape[1] == np.linalg.matrix_rank(Z)
    expected = {"zero-skew": 4, "square-pixels": 4, "principal-point": 3, "all": 1}[kind]
    assert Z.shape == (5, expected)
    moved = intrinsics_on_priors(np.array([[800.0, 3.0, 300.0], [0.0, 760.0, 250.0], [0.0, 0.0, 1.0]]), priors)
    params = np.array([moved[0, 0], moved[1, 1], moved[0, 1], moved[0, 2], moved[1, 2]])
    _assert_held(params, priors)
