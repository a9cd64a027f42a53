"""Shared input checks (selfcal._validation): ValueError naming what was expected and what came."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from selfcal._validation import as_array, camera_matrix, positive_int


def test_as_array_converts_numbers_to_float64_and_keeps_objects():
    assert as_array([[1, 2, 3]], "x", (3,)).dtype == np.float64
    assert as_array(np.array([True, False, True]), "x", (3,)).dtype == np.float64
    exact = np.array([sp.Rational(1, 3)] * 3, dtype=object)
    assert as_array(exact, "x", (3,)) is exact


def test_as_array_names_the_expected_shape():
    with pytest.raises(
        ValueError, match=r"F: expected shape \(\.\.\., m, 3, 3\) but got shape \(2, 3\)"
    ):
        as_array(np.ones((2, 3)), "F", (None, 3, 3))
    with pytest.raises(ValueError, match=r"e: expected shape \(\.\.\., 3\) but got shape \(\)"):
        as_array(1.0, "e", (3,))


def test_as_array_names_the_first_non_finite_entry():
    x = np.zeros((2, 3))
    x[1, 1] = -np.inf
    with pytest.raises(
        ValueError, match=r"x: expected finite values but got -inf at index \(1, 1\)"
    ):
        as_array(x, "x", (3,))


def test_as_array_rejects_complex_text_and_disallowed_objects():
    with pytest.raises(ValueError, match=r"x: expected real numbers but got dtype complex128"):
        as_array(np.ones(3, dtype=complex), "x", (3,))
    with pytest.raises(ValueError, match=r"x: expected a real numeric array but got dtype <U3"):
        as_array(np.array(["1.0", "2.0", "3.0"]), "x", (3,))
    with pytest.raises(ValueError, match=r"x: expected a float64 array but got an object array"):
        as_array(np.ones(3, dtype=object), "x", (3,), allow_object=False)


def test_positive_int_names_the_minimum():
    assert positive_int(np.int64(4), "n", 3) == 4
    with pytest.raises(ValueError, match=r"n_images: expected an integer >= 3 but got 2"):
        positive_int(2, "n_images", 3)
    with pytest.raises(ValueError, match=r"trials: expected an integer >= 1 but got 2\.5"):
        positive_int(2.5, "trials", 1)
    with pytest.raises(ValueError, match=r"trials: expected an integer >= 1 but got True"):
        positive_int(True, "trials", 1)
    with pytest.raises(ValueError, match=r"trials: expected an integer >= 1 but got '3'"):
        positive_int("3", "trials", 1)


def test_camera_matrix_scales_to_K33_one():
    K = camera_matrix(2 * np.array([[1200.0, 0.2, 512], [0, 1200, 384], [0, 0, 1]]))
    assert K[2, 2] == 1.0 and K[0, 0] == 1200.0
    exact = np.array(
        [
            [sp.Integer(4), sp.Integer(1), sp.Integer(2)],
            [0, sp.Integer(6), sp.Integer(2)],
            [0, 0, sp.Integer(2)],
        ],
        dtype=object,
    )
    assert camera_matrix(exact)[0, 1] == sp.Rational(1, 2)


def test_camera_matrix_rejects_a_lower_triangle():
    K = np.array(
        [
            [[1200.0, 0, 512], [0, 1200, 384], [0, 0, 1]],
            [[1200.0, 0, 512], [0, 1200, 384], [0, 7, 1]],
        ]
    )
    with pytest.raises(
        ValueError,
        match=r"K: expected an upper-triangular intrinsic matrix but got \(K21, K31, K32\) = \(0\.0, 0\.0, 7\.0\) at batch index \(1,\)",
    ):
        camera_matrix(K)


def test_camera_matrix_rejects_K33_zero():
    with pytest.raises(
        ValueError, match=r"K: expected K33 != 0 \(K33 is the homogeneous scale\) but got K33 = 0"
    ):
        camera_matrix(np.array([[1200.0, 0, 512], [0, 1200, 384], [0, 0, 0]]))


def test_camera_matrix_rejects_a_zero_focal_length():
    with pytest.raises(
        ValueError,
        match=r"K: expected nonzero focal lengths K11 and K22 but got K11 = 0\.0, K22 = 1200\.0",
    ):
        camera_matrix(np.array([[0.0, 0, 512], [0, 1200, 384], [0, 0, 1]]))
