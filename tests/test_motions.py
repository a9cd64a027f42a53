"""Motion families of critical motion sequences (selfcal._motions; Sturm 1997, 2000)."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import selfcal
from selfcal._motions import FAMILIES, MOTIONS, departure_from_motion, nearest_motion
from selfcal._validation import EPS

#: A member's fitted departure is rounding: rotations orthonormal to ~10 eps, products and an
#: SVD / least-squares fit of a few 3-vectors; 1e3 eps covers their growth with n <= 6.
MEMBER_TOL = 1e3 * EPS

seeds = st.integers(0, 2**32)
images = st.integers(3, 6)
families = st.sampled_from(FAMILIES)


def test_general_is_the_default_draw_bit_for_bit():
    old = selfcal.simulate(5, 7, 11)
    new = selfcal.simulate(5, 7, 11, motion="general", departure=0.0)
    for name in ("R", "t", "F", "e", "s", "P"):
        assert np.array_equal(getattr(old, name), getattr(new, name))
    assert old.settings == new.settings and "motion" not in old.settings


def test_general_draw_is_pinned():
    # SHA-256 of R, t, F, P bytes of this draw as made before the motion families existed
    sim = selfcal.simulate(4, 3, 20060104, pairs="all")
    digest = hashlib.sha256(
        sim.R.tobytes() + sim.t.tobytes() + sim.F.tobytes() + sim.P.tobytes()
    ).hexdigest()
    assert digest == "d57886d67cfcc589330229ae773206e814d804c13d17e5d64015794a1e903047"


@settings(deadline=None)
@given(families, images, seeds)
def test_family_motions_belong_to_their_family(motion, n, seed):
    sim = selfcal.simulate(n, 2, seed, motion=motion)
    for trial in range(2):
        assert departure_from_motion(sim.R[trial], sim.t[trial], motion) <= MEMBER_TOL


@settings(deadline=None)
@given(families, images, seeds, st.floats(1e-4, 0.5))
# cameras facing each other across the sphere: their optical axes are nearly one line, and a
# fixation point fitted to the axes alone slid along it (fitted 1.24 for a turn of 0.25)
@example("orbital", 3, 426266049, 0.25)
def test_departure_moves_motions_out_of_their_family(motion, n, seed, departure):
    sim = selfcal.simulate(n, 1, seed, motion=motion, departure=departure)
    fitted = departure_from_motion(sim.R[0], sim.t[0], motion)
    # out of the family by more than rounding, by at most a few times the turn
    assert MEMBER_TOL < fitted <= 4 * departure


@settings(deadline=None)
@given(st.sampled_from(["pure_translation", "orbital", "fixating", "half_turns"]), seeds)
def test_nearest_motion_of_a_member_is_its_family(motion, seed):
    sim = selfcal.simulate(4, 1, seed, motion=motion)
    assert nearest_motion(sim.R[0], sim.t[0])["motion"] == motion


def test_general_motion_is_in_no_family():
    sim = selfcal.simulate(4, 20, 3)
    fitted = [min(nearest_motion(sim.R[i], sim.t[i])["departures"].values()) for i in range(20)]
    assert min(fitted) > 1e3 * MEMBER_TOL


def test_family_draws_leave_rotations_orthonormal():
    for motion in MOTIONS[1:]:
        sim = selfcal.simulate(6, 3, 5, motion=motion, departure=0.01)
        RtR = np.swapaxes(sim.R, -1, -2) @ sim.R
        assert np.max(np.abs(RtR - np.eye(3))) <= 64 * EPS
        assert sim.settings["motion"] == motion and sim.settings["departure"] == 0.01


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"motion": "spiral"}, "motion: expected one of"),
        ({"motion": "planar", "departure": -1.0}, "departure: expected a non-negative"),
        ({"motion": "planar", "departure": float("nan")}, "departure: expected a non-negative"),
        ({"departure": 0.1}, "departure: expected 0 for motion 'general'"),
        ({"motion": "planar", "translation_law": "sphere"}, "translation_law: expected 'gaussian'"),
    ],
)
def test_simulate_rejects_bad_motion_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        selfcal.simulate(3, 1, 0, **kwargs)


def test_departure_from_motion_rejects_unknown_family():
    with pytest.raises(ValueError, match="motion: expected one of"):
        departure_from_motion(np.eye(3)[None], np.ones((1, 3)), "general")


def test_monte_carlo_refuses_a_motion_family():
    with pytest.raises(ValueError, match="draws general motions only"):
        selfcal.monte_carlo(3, 4, 0, motion="planar")
    with pytest.raises(ValueError, match="draws general motions only"):
        selfcal.monte_carlo(3, 4, 0, departure=0.1)


def test_monte_carlo_general_motion_is_the_default_bit_for_bit():
    default = selfcal.monte_carlo(3, 8, 2)
    general = selfcal.monte_carlo(3, 8, 2, motion="general", departure=0.0)
    assert default["settings"] == general["settings"]
    for key, value in default.items():
        if isinstance(value, np.ndarray):
            assert value.tobytes() == general[key].tobytes()
