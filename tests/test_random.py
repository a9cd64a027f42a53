"""Reproducible draws keyed by (seed, experiment, stream, image, trial) (selfcal._random)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import selfcal
from selfcal._io import dumps_json
from selfcal._random import BLOCK_TRIALS, trial_draws

_seeds = st.integers(0, 2**63)
_names = st.text(min_size=0, max_size=12)


@given(_seeds, _names, _names, st.integers(0, 10))
def test_same_key_gives_identical_draws(seed, experiment, stream, image):
    first = trial_draws(seed, experiment, stream, image, (3,), 0, 5)
    second = trial_draws(seed, experiment, stream, image, (3,), 0, 5)
    assert np.array_equal(first, second)


def test_every_part_of_the_key_changes_the_draws():
    base = trial_draws(1, "exp", "axis", 2, (3,), 0, 4)
    for other in (
        trial_draws(2, "exp", "axis", 2, (3,), 0, 4),
        trial_draws(1, "exp2", "axis", 2, (3,), 0, 4),
        trial_draws(1, "exp", "angle", 2, (3,), 0, 4),
        trial_draws(1, "exp", "axis", 3, (3,), 0, 4),
    ):
        assert not np.any(other == base)


@given(_seeds, st.integers(0, 3 * BLOCK_TRIALS), st.integers(0, 3 * BLOCK_TRIALS))
def test_draws_do_not_depend_on_how_trials_are_chunked(seed, a, b):
    start, stop = min(a, b), max(a, b)
    whole = trial_draws(seed, "e", "s", 1, (2,), 0, stop + 1)
    part = trial_draws(seed, "e", "s", 1, (2,), start, stop + 1)
    assert np.array_equal(part, whole[start:])


def test_prefix_stability_of_a_long_run():
    """The first 100 trials of a 1000-trial run are the 100-trial run, across a block boundary too."""
    long = trial_draws(7, "e", "s", 2, (3,), 0, 1000)
    assert np.array_equal(long[:100], trial_draws(7, "e", "s", 2, (3,), 0, 100))
    crossing = trial_draws(7, "e", "s", 2, (3,), 0, BLOCK_TRIALS + 50)
    assert np.array_equal(crossing[:1000], long)
    assert np.array_equal(
        crossing[BLOCK_TRIALS - 10 :],
        trial_draws(7, "e", "s", 2, (3,), BLOCK_TRIALS - 10, BLOCK_TRIALS + 50),
    )


def test_uniform_law_is_in_the_unit_interval_and_empty_ranges_are_empty():
    u = trial_draws(3, "e", "s", 0, (), 0, 500, "uniform")
    assert u.shape == (500,) and np.all((u >= 0) & (u < 1))
    assert trial_draws(3, "e", "s", 0, (3,), 10, 10).shape == (0, 3)


def test_trial_draws_rejects_bad_arguments():
    with pytest.raises(
        ValueError, match=r"law: expected one of \['normal', 'uniform'\] but got 'cauchy'"
    ):
        trial_draws(1, "e", "s", 0, (), 0, 3, "cauchy")
    with pytest.raises(ValueError, match=r"start, stop: expected 0 <= start <= stop but got 5, 3"):
        trial_draws(1, "e", "s", 0, (), 5, 3)


# --- through simulate ------------------------------------------------------------------------


def _fields(sim: selfcal.Simulation) -> dict:
    return {name: getattr(sim, name) for name in ("R", "t", "F", "e", "s", "P", "s_quadric")}


def test_simulate_same_seed_gives_identical_json():
    runs = [selfcal.simulate(4, 20, 1234, a="random", d="random") for _ in range(2)]
    texts = [
        dumps_json({"settings": r.settings, **{k: v.tolist() for k, v in _fields(r).items()}})
        for r in runs
    ]
    assert texts[0] == texts[1]
    assert '"seed": 1234' in texts[0]
    other = selfcal.simulate(4, 20, 1235, a="random", d="random")
    assert not np.array_equal(other.R, runs[0].R)


def test_simulate_prefix_stability():
    long = selfcal.simulate(3, 1000, 99, a="random", d="random")
    short = selfcal.simulate(3, 100, 99, a="random", d="random")
    for name, value in _fields(short).items():
        assert np.array_equal(getattr(long, name)[:100], value), name
    assert np.array_equal(long.H[:100], short.H)


def test_simulate_first_trial_returns_the_same_trials():
    whole = selfcal.simulate(3, 60, 5)
    chunk = selfcal.simulate(3, 20, 5, first_trial=40)
    for name, value in _fields(chunk).items():
        assert np.array_equal(getattr(whole, name)[40:], value), name


def test_motion_of_image_k_is_the_same_for_three_and_five_images():
    three = selfcal.simulate(3, 50, 8)
    five = selfcal.simulate(5, 50, 8)
    for name in ("R", "t", "F", "e", "s", "P"):
        assert np.array_equal(getattr(five, name)[:, :2], getattr(three, name)), name
    # and the scale noise of pair k too
    noisy3 = selfcal.perturb_scales(three.s, 0.1, seed=8, experiment="x")
    noisy5 = selfcal.perturb_scales(five.s, 0.1, seed=8, experiment="x")
    assert np.array_equal(noisy5[:, :2], noisy3)


def test_perturb_scales_prefix_stability_and_common_random_numbers():
    sim = selfcal.simulate(3, 300, 4)
    long = selfcal.perturb_scales(sim.s, 0.3, seed=4, experiment="noise")
    short = selfcal.perturb_scales(sim.s[:30], 0.3, seed=4, experiment="noise")
    assert np.array_equal(long[:30], short)
    # the same z (stream "scale-noise", one image key per pair) serve every level
    z = np.stack([trial_draws(4, "noise", "scale-noise", k, (), 0, 300) for k in range(2)], axis=-1)
    for level in (0.3, 0.6, 1.5):
        assert np.array_equal(
            selfcal.perturb_scales(sim.s, level, seed=4, experiment="noise"),
            sim.s * (1 + level * z),
        )
    assert np.array_equal(selfcal.perturb_scales(sim.s, 0.0, seed=4, experiment="noise"), sim.s)
