"""The predicted-error data of the audit (selfcal/audit/_covariance.py): parts, noise keys,
sizes, and the validation's intervals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from selfcal.audit import _covariance as ac


def test_parts_cover_every_rig_and_merge_in_their_order() -> None:
    parts = ac.covariance_parts(quick=True)
    size = ac.COVARIANCE_SIZES["quick"]
    assert [p for p in parts if p[0] == "validation"] == [
        ("validation", rig, float(s)) for rig in size["rigs"] for s in size["sigmas"]
    ]
    firsts = [int(p[2]) for p in parts if p[0] == "ranking"]
    assert firsts == list(range(0, size["geometries"], size["chunk"]))
    with pytest.raises(ValueError, match="'validation', 'ranking' or 'ml'"):
        ac.covariance_part(20060104, True, ("nonsense", "other", 0.0))


def test_quick_data_has_every_cell_and_geometry_and_is_json() -> None:
    data = ac.covariance_data(20060104, quick=True)
    size = ac.COVARIANCE_SIZES["quick"]
    assert len(data["cells"]) == len(size["rigs"]) * 2 * len(size["sigmas"])
    assert [g["geometry"] for g in data["geometries"]] == list(range(size["geometries"]))
    assert all(c["draws"] == size["validation_draws"] for c in data["cells"])
    json.dumps(data, allow_nan=False)


def test_a_part_does_not_depend_on_the_other_parts() -> None:
    """Parts keyed by (seed, experiment, rig, camera, trial): computing one alone gives the
    numbers it has in the whole run."""
    data = ac.covariance_data(20060104, quick=True)
    last = [p for p in ac.covariance_parts(quick=True) if p[0] == "ranking"][-1]
    alone = ac.covariance_part(20060104, True, last)["geometries"]
    assert alone == data["geometries"][-len(alone):]
    ml = ac.covariance_part(20060104, True, ("ml", "other", 1.0))["ml"]
    assert ml == [r for r in data["ml"] if r["start"] == "quadric"]


def test_the_noise_of_a_geometry_does_not_depend_on_the_chunk() -> None:
    from selfcal.beyond._scene import OTHER_RIG, scene_from_config

    scene = scene_from_config(OTHER_RIG, 4, 20060104)
    whole = ac._noise(scene, 20060104, "covariance/ranking", range(0, 4), 7)
    part = ac._noise(scene, 20060104, "covariance/ranking", range(2, 4), 7)
    np.testing.assert_array_equal(whole[2:], part)
    other_seed = ac._noise(scene, 20060105, "covariance/ranking", range(2, 4), 7)
    assert not np.array_equal(part, other_seed)


def test_every_draw_is_kept_and_a_failure_is_counted() -> None:
    """A cell keeps every draw's error (None: no estimate) for the report's intervals and counts
    the failures; the RMS and the ratio are those of the draws with an estimate."""
    err = np.array([1.0, -1.0, np.nan, 3.0, np.inf])
    out = ac.rms_comparison(2.0, err)
    assert (out["draws"], out["failed_draws"], out["valid_draws"]) == (5, 2, 3)
    assert out["errors_fx"] == [1.0, -1.0, None, 3.0, None]
    assert out["observed_rms_fx"] == pytest.approx(np.sqrt(11 / 3))
    assert out["ratio"] == pytest.approx(2.0 / np.sqrt(11 / 3))
    none = ac.rms_comparison(None, np.full(3, np.nan))
    assert none["ratio"] is None and none["observed_rms_fx"] is None and none["failed_draws"] == 3


def test_a_zero_noise_fx_is_exact_or_wrong() -> None:
    assert ac.zero_noise_class(1200.0 * (1 + 1e-9), 1200.0) == "exact"
    assert ac.zero_noise_class(1200.0 * (1 + 2 * ac.ZERO_NOISE_TOL), 1200.0) == "wrong"
    assert ac.zero_noise_class(1582.6, 1200.0) == "wrong"
    assert ac.zero_noise_class(float("nan"), 1200.0) is None


@pytest.mark.thorough
def test_first_order_matches_1000_draws_on_a_well_conditioned_geometry() -> None:
    """1000 noise draws at 0.1 px, the five-image rig's second geometry, the dual quadric in
    normalised coordinates: predicted / observed RMS of fx within the band."""
    import selfcal
    from selfcal.beyond._scene import OTHER_RIG, pixels_with_noise, scene_from_config

    scene = scene_from_config(OTHER_RIG, 3, 20060104)
    size = (OTHER_RIG.width, OTHER_RIG.height)
    res = selfcal.calibrate_images(scene.x[1], "quadric", sigma=0.1, image_size=size)
    assert res.std is not None
    draws = np.stack(
        [pixels_with_noise(scene, 0.1, 20060104, experiment=f"covariance/{r}")[1] for r in range(1000)]
    )
    fit = selfcal.calibrate_images(draws, "quadric", image_size=size)
    err = fit.params[fit.valid, 0] - OTHER_RIG.K[0][0]
    ratio = res.std[0] / np.sqrt(np.mean(err**2))
    assert ac.RATIO_BAND[0] <= ratio <= ac.RATIO_BAND[1]
