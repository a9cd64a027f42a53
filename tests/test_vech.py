"""Half-vectorisation in the appendix's order (selfcal._vech)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import selfcal
from tests.strategies import rational_symmetric, symmetric_matrices


def test_vech_order_is_the_appendix_order():
    C = np.array([[11.0, 12, 13], [12, 22, 23], [13, 23, 33]])
    assert selfcal.vech(C).tolist() == [11, 12, 13, 22, 23, 33]
    Omega = np.array([[11.0, 12, 13, 14], [12, 22, 23, 24], [13, 23, 33, 34], [14, 24, 34, 44]])
    assert selfcal.vech(Omega).tolist() == [11, 12, 13, 22, 23, 33, 14, 24, 34, 44]


def test_vech_reads_only_the_upper_triangle():
    M = np.arange(9.0).reshape(3, 3)
    assert selfcal.vech(M).tolist() == [0, 1, 2, 4, 5, 8]


@given(st.sampled_from([3, 4]).flatmap(symmetric_matrices))
def test_unvech_inverts_vech_on_symmetric_matrices(M):
    v = selfcal.vech(M)
    assert v.shape == ({3: 6, 4: 10}[M.shape[0]],)
    assert np.array_equal(selfcal.unvech(v), M)
    assert np.array_equal(selfcal.vech(selfcal.unvech(v)), v)


@given(
    hnp.arrays(
        np.float64,
        st.tuples(st.integers(0, 3), st.integers(1, 3), st.sampled_from([6, 10])),
        elements=st.floats(-1e6, 1e6),
    )
)
def test_vech_and_unvech_broadcast_over_leading_axes(v):
    M = selfcal.unvech(v)
    assert M.shape == v.shape[:-1] + ({6: 3, 10: 4}[v.shape[-1]],) * 2
    assert np.array_equal(M, np.swapaxes(M, -1, -2))
    assert np.array_equal(selfcal.vech(M), v)


@given(rational_symmetric(3))
def test_vech_keeps_exact_numbers(M):
    v = selfcal.vech(M)
    assert v.dtype == object and all(isinstance(x, sp.Rational) for x in v)
    back = selfcal.unvech(v)
    assert back.dtype == object and all(a == b for a, b in zip(back.flat, M.flat, strict=True))


def test_vech_rejects_wrong_shapes():
    with pytest.raises(
        ValueError,
        match=r"M: expected shape \(\.\.\., 3, 3\) or \(\.\.\., 4, 4\) but got shape \(3, 4\)",
    ):
        selfcal.vech(np.ones((3, 4)))
    with pytest.raises(
        ValueError,
        match=r"M: expected shape \(\.\.\., 3, 3\) or \(\.\.\., 4, 4\) but got shape \(2, 5, 5\)",
    ):
        selfcal.vech(np.ones((2, 5, 5)))
    with pytest.raises(
        ValueError, match=r"M: expected shape \(\.\.\., m, m\) but got shape \(6,\)"
    ):
        selfcal.vech(np.ones(6))
    with pytest.raises(
        ValueError,
        match=r"v: expected shape \(\.\.\., 6\) or \(\.\.\., 10\) but got shape \(2, 7\)",
    ):
        selfcal.unvech(np.ones((2, 7)))


def test_vech_rejects_non_finite_values():
    M = np.eye(3)
    M[0, 2] = np.nan
    with pytest.raises(
        ValueError, match=r"M: expected finite values but got nan at index \(0, 2\)"
    ):
        selfcal.vech(M)
    with pytest.raises(ValueError, match=r"v: expected finite values but got inf at index \(3,\)"):
        selfcal.unvech([1.0, 2, 3, np.inf, 5, 6])
