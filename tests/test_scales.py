"""The scale-free residuals of the self-calibration equations (selfcal.images._scales): the
fused chain's residuals and Jacobian against the NumPy operations they restate, their
vanishing sides, and the Jacobian against central differences."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from selfcal._fused import BACKEND_ENV, fused_chain
from selfcal._random import generator_for
from selfcal.images import _scales
from selfcal.images._scales import ISO, scale_free_residuals
from tests.strategies import EPS, LEDGER, bits

pytest.importorskip("cffi", reason="cffi loads the fused chain")
pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no system C compiler `cc` on PATH")

#: The chain and NumPy compute every entry with the same operations but for the order of the
#: sums (6 or c terms; einsum and np.sum pick their own), so an entry of r (a difference of
#: unit vectors' entries) differs by a few eps, and one of J by a few eps times the size of
#: the terms it is made of, |W L_k| / |a_k| + |W R_k| / |b_k|. In units of eps (times that
#: size for J): measured at most 2.5 (r) and 1.5 (J) over 3,000 drawn problems of 6 and 10
#: unknowns; each sum of n terms may lose n eps relative to its terms (Higham, sec. 4.2).
RESIDUAL_EPS = 16.0
JACOBIAN_EPS = 16.0
#: Central differences with step h have truncation error O(h^2) and rounding O(eps / h);
#: h = eps^(1/3) balances them at about eps^(2/3) (~4e-11) relative to the curvature scale.
DIFFERENCE_STEP = float(EPS ** (1 / 3))
DIFFERENCE_RTOL = 1e4 * float(EPS ** (2 / 3))


def _problems(seed: int, count: int, m: int, c: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    g = generator_for(seed, "test_scales", "problems", m, c)
    scale = 10.0 ** g.uniform(-3, 3, (count, m, 1, 1))
    return (g.standard_normal((count, c)), g.standard_normal((count, m, 6, c)) * scale,
            g.standard_normal((count, m, 6, c)) * scale)


def _numpy(v, L, R):  # noqa: ANN001, ANN202
    """The NumPy backend's residuals and Jacobian."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(BACKEND_ENV, "numpy")
        return scale_free_residuals(v, L, R)


@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 12), c=st.sampled_from([6, 10]),
       count=st.integers(1, 30))
@settings(deadline=None)
def test_the_chains_residuals_and_jacobian_are_numpys_to_rounding(seed: int, m: int, c: int, count: int) -> None:
    v, L, R = _problems(seed, count, m, c)
    r, J = scale_free_residuals(v, L, R)
    r0, J0 = _numpy(v, L, R)
    a = np.einsum("...kic,...c->...ki", L, v) * ISO
    b = np.einsum("...kic,...c->...ki", R, v) * ISO
    size = (np.linalg.norm(L * ISO[:, None], axis=(-2, -1)) / np.linalg.norm(a, axis=-1)
            + np.linalg.norm(R * ISO[:, None], axis=(-2, -1)) / np.linalg.norm(b, axis=-1))
    LEDGER.record("scales: chain r - numpy r / eps", np.abs(r - r0).ravel(), EPS)
    assert np.all(np.abs(r - r0) <= RESIDUAL_EPS * EPS)
    assert np.all(np.abs(J - J0) <= JACOBIAN_EPS * EPS * size[..., None, None])


def test_the_chain_is_the_c_backend_and_numpys_is_the_reference() -> None:
    """Control: the two backends are two computations (their bits differ somewhere), and the
    chain's values are the chain's own (the same as a direct call)."""
    v, L, R = _problems(1, 50, 10, 6)
    r, J = scale_free_residuals(v, L, R)
    r0, J0 = _numpy(v, L, R)
    assert not np.array_equal(bits(J), bits(J0))
    direct_r, direct_J = fused_chain().scale_free(v, L, R, jacobian=True)
    np.testing.assert_array_equal(bits(r), bits(direct_r))
    np.testing.assert_array_equal(bits(J), bits(direct_J))


def test_a_vanishing_side_gives_nan_on_both_backends() -> None:
    v, L, R = _problems(2, 3, 4, 6)
    R[1, 2] = 0.0  # b_2 of problem 1 vanishes
    r, J = scale_free_residuals(v, L, R)
    r0, J0 = _numpy(v, L, R)
    for got in (r, r0):
        assert np.all(np.isnan(got[1, 2])) and np.all(np.isfinite(np.delete(got[1], 2, axis=0)))
    assert np.array_equal(np.isnan(J), np.isnan(J0))
    assert np.isfinite(r[[0, 2]]).all()


@given(seed=st.integers(0, 2**32 - 1), c=st.sampled_from([6, 10]))
@settings(deadline=None, max_examples=20)
def test_the_jacobian_is_the_residuals_derivative(seed: int, c: int) -> None:
    v, L, R = _problems(seed, 1, 5, c)
    _, J = scale_free_residuals(v, L, R)
    numeric = np.empty_like(J)
    for j in range(c):
        step = np.zeros(c)
        step[j] = DIFFERENCE_STEP * max(1.0, abs(v[0, j]))
        up, _ = scale_free_residuals(v + step, L, R)
        down, _ = scale_free_residuals(v - step, L, R)
        numeric[..., j] = (up - down) / (2 * step[j])
    scale = np.max(np.abs(J), axis=(-2, -1), keepdims=True)
    assert np.all(np.abs(J - numeric) <= DIFFERENCE_RTOL * scale)


def test_shapes_that_broadcast_take_the_numpy_path() -> None:
    v, L, R = _problems(3, 4, 3, 6)
    assert _scales._chain_residuals(v[:1], L, R, jacobian=True) is None
    r, _ = scale_free_residuals(v[:1], L, R)  # broadcast over the problems
    assert r.shape == (4, 3, 6)
    with pytest.raises(ValueError, match=r"expected \(\.\.\., c\), \(\.\.\., m, 6, c\)"):
        fused_chain().scale_free(v[:1], L, R, jacobian=False)


#: Noisy draws of the paper's rig (1 px = 1/640 of the image) at the noise where the starts'
#: iterations wandered: 12 % of the Kruppa starts ran to the cap at 0.5 px, 6 % of the draws
#: then reported not converged; 1,000 draws later measured none of either.
WANDERING_SIGMA = 0.5
NOISY_DRAWS = 100
#: The share of starts still allowed to run to the cap (measured 15 of 52,000 starts over
#: twelve cells of 1,000 draws at 0.1-1 px; before the rule, 4,080).
CAPPED_SHARE = 0.01
#: Two minima of a noisy draw's residual (the kept one and a rival) were measured at least
#: 0.01 apart in the unit conic; the same minimum reached from two starts, 1e-6 to 1e-5.
DISTINCT_APART = 1e-3


def _noisy_fits(method: str, monkeypatch: pytest.MonkeyPatch) -> tuple[list, list, object]:  # noqa: ANN001
    """calibrate_images on noisy draws of the paper's rig, with every iteration's output and
    every fit of the scale-free residual."""
    from selfcal.beyond._scene import PAPER_RIG, scene_from_config
    from selfcal.images._calibrate import calibrate_images

    runs: list = []
    fits: list = []
    iterate, fit = _scales._levenberg_marquardt, _scales.fit_scale_free

    def spy_iterate(L, R, v0):  # noqa: ANN001, ANN202
        runs.append(iterate(L, R, v0))
        return runs[-1]

    def spy_fit(L, R, starts):  # noqa: ANN001, ANN202
        fits.append(fit(L, R, starts))
        return fits[-1]

    monkeypatch.setattr(_scales, "_levenberg_marquardt", spy_iterate)
    for module in ("selfcal.images._linear", "selfcal.images._quadric"):
        monkeypatch.setattr(f"{module}.fit_scale_free", spy_fit)
    scene = scene_from_config(PAPER_RIG, 1, 20060104)
    g = generator_for(20060104, "test_scales", "pixel-noise", 0, 0)
    x = scene.x[:, None] + WANDERING_SIGMA * g.standard_normal((1, NOISY_DRAWS) + scene.x.shape[1:])
    res = calibrate_images(x, method, image_size=(PAPER_RIG.width, PAPER_RIG.height), normalized=True)
    return runs, fits, res


@pytest.mark.parametrize("method", ["kruppa", "quadric"])
def test_noisy_draws_stop_at_their_minimum_before_the_cap(method: str, monkeypatch: pytest.MonkeyPatch) -> None:
    runs, _, res = _noisy_fits(method, monkeypatch)
    iterations = np.concatenate([run[3] for run in runs])
    converged = np.concatenate([run[2] for run in runs])
    assert np.mean(iterations >= _scales.MAX_ITERATIONS) <= CAPPED_SHARE
    assert np.mean(converged) >= 1 - CAPPED_SHARE
    assert "not converged" not in set(res.status.ravel().tolist())
    # every stopped start knows the radius it is determined to; the others none
    resolution = np.concatenate([run[4] for run in runs])
    assert np.all(resolution[converged] >= 0)  # NaN fails: every stopped start has one
    assert np.all(np.isnan(resolution[~converged]))


def test_one_minimum_reached_from_two_starts_is_no_rival(monkeypatch: pytest.MonkeyPatch) -> None:
    _, fits, _ = _noisy_fits("quadric", monkeypatch)
    fit = next(f for f in fits if f.v.shape == (NOISY_DRAWS, 10))  # the dual quadric's own fit
    has = np.isfinite(fit.rival_residual)
    assert has.any()  # the control: the draws do have other minima
    v, rival = fit.v[has], fit.rival[has]
    apart = np.minimum(np.linalg.norm(v - rival, axis=-1), np.linalg.norm(v + rival, axis=-1))
    assert np.all(apart > DISTINCT_APART), np.sort(apart)[:5]
