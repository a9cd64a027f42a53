"""The making of the shipped data (selfcal.datasets._build): the readers of the originators'
formats, the deterministic npz writer, and the command's errors."""

from __future__ import annotations

import numpy as np
import pytest

from selfcal.datasets._build import (
    cameras_from_par,
    house_tracks,
    main,
    matrix_from_text,
    write_npz,
)

PAR = """2
a.png 100 0 10 0 110 20 0 0 1 1 0 0 0 1 0 0 0 1 0.1 0.2 0.3
b.png 100 0 10 0 110 20 0 0 1 0 1 0 -1 0 0 0 0 1 -0.1 0.0 2.5
"""


def test_a_par_file_gives_views_K_R_t():
    views, K, R, t = cameras_from_par(PAR, "x_par.txt")
    assert views == ("a.png", "b.png")
    assert np.array_equal(K[1], [[100, 0, 10], [0, 110, 20], [0, 0, 1]])
    assert np.array_equal(R[1], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]])
    assert np.array_equal(t, [[0.1, 0.2, 0.3], [-0.1, 0.0, 2.5]])


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "number of images on the first line"),
        ("x\n", "number of images on the first line"),
        ("3\n" + PAR.split("\n", 1)[1], "expected 3 lines"),
        ("1\na.png 1 2 3\n", "21 numbers"),
    ],
)
def test_a_malformed_par_file_is_a_value_error(text, message):
    with pytest.raises(ValueError, match=message):
        cameras_from_par(text, "x_par.txt")


def test_matrix_text_needs_its_count():
    assert np.array_equal(matrix_from_text("1 2\n3 4\n", (2, 2), "m"), [[1, 2], [3, 4]])
    with pytest.raises(ValueError, match=r"m: expected 6 numbers \(2x3\) but got 4"):
        matrix_from_text("1 2 3 4", (2, 3), "m")


def test_house_matches_with_stars_are_nan_where_unseen():
    corners = [np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([[5.0, 6.0]]), np.array([[7.0, 8.0]])]
    x, index = house_tracks("1 * 0\n0 0 *\n", corners)
    assert index.tolist() == [[1, 0], [-1, 0], [0, -1]]
    assert np.array_equal(x[:, 0], [[3.0, 4.0], [np.nan, np.nan], [7.0, 8.0]], equal_nan=True)
    assert np.array_equal(x[:, 1], [[1.0, 2.0], [5.0, 6.0], [np.nan, np.nan]], equal_nan=True)


@pytest.mark.parametrize(
    "text, message", [("1 *\n", "expected 3 entries per row"), ("5 0 0\n", "out of range")]
)
def test_malformed_house_matches_are_value_errors(text, message):
    corners = [np.zeros((2, 2)), np.zeros((1, 2)), np.zeros((1, 2))]
    with pytest.raises(ValueError, match=message):
        house_tracks(text, corners)


def test_the_npz_writer_gives_the_same_bytes_and_loads_back(tmp_path):
    arrays = {"x": np.array([[1.5, np.nan]]), "n": np.array(3), "i": np.arange(4, dtype=np.int32)}
    write_npz(tmp_path / "a.npz", arrays)
    write_npz(tmp_path / "b.npz", dict(reversed(list(arrays.items()))))
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    with np.load(tmp_path / "a.npz") as loaded:
        assert sorted(loaded.files) == ["i", "n", "x"]
        assert np.array_equal(loaded["x"], arrays["x"], equal_nan=True)
        assert loaded["i"].dtype == np.int32 and int(loaded["n"]) == 3


def test_the_command_on_a_missing_source_exits_2_with_one_line(tmp_path, capsys):
    assert main([str(tmp_path / "nowhere"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "expected the originators' folder of fountain-p11" in err
    assert not (tmp_path / "out").exists()
