"""The float64 screen of the certified tier (selfcal.precise._screen): rigorous singular-value
and condition-number bounds from one SVD, and the trials it leaves to arb."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import selfcal
from selfcal.precise._certified import monte_carlo_screened
from selfcal.precise._screen import (
    SCREEN_PREC,
    UNIT_ROUNDOFF,
    ball_bounds,
    screened_condition_bounds,
    singular_value_bounds,
)
from tests.precise_cases import KINDS, REFERENCE_DIGITS, fixed_kwargs, float_matrices, paper_runs

#: The 60-digit reference singular values are off by about 10^-60 sigma_1 (a backward-stable
#: SVD at that precision); a bound is checked against them widened by this much relative to
#: sigma_1, far below the bounds' own width (>= u sigma_1).
REFERENCE_SLACK = 10.0 ** (20 - REFERENCE_DIGITS)
#: Relative radius of the balls drawn around a matrix: large against float64's rounding of
#: the sampled points (an ulp is 1e-16 relative), so every sample lies inside its ball.
BALL_RADIUS = 1e-6
#: The bounds' width against u sigma_1: each product's a priori bound gamma_n |X| |Y| is about
#: (r + c) u times entries of size up to sqrt(r c) |M|, doubled and summed in Frobenius norm,
#: so a modest polynomial in the size (measured: 216 on 3 x 2, 1900 on 12 x 10; this allows
#: 390 and 7700).
WIDTH_FACTOR = 32


def _reference(M):
    return selfcal.precise.singular_values_precise(M, REFERENCE_DIGITS)


def _inside(lower, upper, reference, scale):
    slack = mpmath.mpf(REFERENCE_SLACK) * scale
    return all(
        mpmath.mpf(lo) - slack <= ref <= mpmath.mpf(hi) + slack
        for lo, hi, ref in zip(lower, upper, reference, strict=False)
    )


@given(st.one_of(float_matrices(), float_matrices(rank_deficient=True)))
@example(np.array([[1.0, 1.0], [1.0, 1.0 + 2.0**-40], [0.0, 0.0]]))
def test_bounds_contain_the_exact_singular_values_of_a_float_matrix(M):
    lower, upper = singular_value_bounds(M, np.zeros_like(M))
    reference = _reference(M)
    assert np.all(lower <= upper)
    assert _inside(lower, upper, reference, reference[0])


@given(float_matrices(), st.integers(0, 2**32 - 1))
# entries whose squares underflow: the radius's norm must not be lost (it was, to 2^-1000)
@example(np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 5.61403798e-207]]), 0)
@example(np.array([[3.0e200, 1.0e199], [0.0, 2.0e200]]), 1)  # squares that would overflow
def test_bounds_contain_every_matrix_of_the_ball(M, seed):
    radius = BALL_RADIUS * np.max(np.abs(M)) * np.ones_like(M)
    lower, upper = singular_value_bounds(M, radius)
    rng = np.random.default_rng(seed)
    for _ in range(4):
        X = M + 0.5 * radius * rng.choice([-1.0, 1.0], size=M.shape)
        reference = _reference(X)
        assert _inside(lower, upper, reference, reference[0])


def test_a_ball_without_its_radius_misses_matrices_of_the_ball():
    # the control of the test above: the bounds of the midpoint alone are ~u wide, and the
    # corners of a ball of relative radius 1e-6 move sigma_1 by ~1e-6
    M = np.array([[1.0, 0.5, 0.25], [0.5, -1.0, 0.75], [0.25, 0.75, 2.0], [1.0, 1.0, 1.0]])
    radius = BALL_RADIUS * np.ones_like(M)
    lower, upper = singular_value_bounds(M, np.zeros_like(M))
    corner = M + 0.5 * radius * np.sign(np.outer([1, 1, 1, 1], [1, 1, 1]))
    reference = _reference(corner)
    assert not _inside(lower, upper, reference, reference[0])
    wide_lower, wide_upper = singular_value_bounds(M, radius)
    assert _inside(wide_lower, wide_upper, reference, reference[0])


def test_bounds_are_a_few_ulps_times_the_size_on_a_well_conditioned_matrix():
    M = np.array([[2.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    lower, upper = singular_value_bounds(M, np.zeros_like(M))
    assert np.all(lower <= [2.0, 1.0]) and np.all(upper >= [2.0, 1.0])
    r, c = M.shape
    assert np.all(upper - lower <= WIDTH_FACTOR * (r + c) * np.sqrt(r * c) * UNIT_ROUNDOFF * 2.0)


def test_more_columns_than_rows_give_exact_zero_singular_values():
    M = np.array([[1.0, 2.0, 3.0]])
    lower, upper = singular_value_bounds(M, np.zeros_like(M))
    assert lower[1:].tolist() == [0.0, 0.0] and upper[1:].tolist() == [0.0, 0.0]
    enc = screened_condition_bounds(M, np.zeros_like(M), ["plain"])["plain"]
    assert enc.lower == np.inf and enc.upper == np.inf


def test_an_unknown_entry_gives_the_widest_bounds():
    M = np.eye(3)
    radius = np.zeros_like(M)
    radius[1, 2] = np.inf
    lower, upper = singular_value_bounds(M, radius)
    assert lower.tolist() == [0.0] * 3 and np.all(np.isinf(upper))
    enc = screened_condition_bounds(M, radius, ["plain"])["plain"]
    assert enc.lower == 1.0 and enc.upper == np.inf


@given(st.one_of(float_matrices(), float_matrices(rank_deficient=True)), st.sampled_from(KINDS))
def test_screened_condition_numbers_meet_the_certified_ones(M, kind):
    enc = screened_condition_bounds(M, np.zeros_like(M), [kind], **fixed_kwargs(kind))[kind]
    arb = selfcal.precise.condition_enclosure(M, kind, **fixed_kwargs(kind))
    # both contain the exact value: they intersect
    assert enc.lower <= arb.upper and arb.lower <= enc.upper
    assert enc.prec == SCREEN_PREC


def test_ball_bounds_enclose_the_arb_balls():
    import flint

    balls = np.array(
        [[flint.arb(1) / 3, flint.arb("2 +/- 1e-10")], [flint.arb(0), flint.arb("inf")]],
        dtype=object,
    )
    Mc, Mr = ball_bounds(balls)
    assert Mc[0, 0] == 1 / 3 and 0 < Mr[0, 0] < 1e-15
    assert Mc[0, 1] == 2.0 and 1e-10 <= Mr[0, 1] < 2e-10
    assert Mc[1, 0] == 0.0 and Mr[1, 0] <= 2.0**-1070  # the ends, one float step outward
    assert Mr[1, 1] == np.inf


@pytest.mark.parametrize("noise", [0.0, 0.7])
def test_screened_runs_meet_the_certified_runs(noise):
    _, _, certified = paper_runs()[noise]
    screened = monte_carlo_screened(3, 6, 2, experiment="prec-test", scale_noise=noise, kinds=KINDS)
    for key, enc in certified.items():
        if key in ("seed", "settings"):
            continue
        other = screened[key]
        assert np.all((other.lower <= enc.upper) & (enc.lower <= other.upper))
        if noise == 0.0 and key.endswith("_plain"):
            assert np.all(other.lower == np.inf)
        else:
            assert np.all(np.isfinite(other.upper))
