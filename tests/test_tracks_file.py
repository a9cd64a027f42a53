"""A user's tracks as plain data (selfcal/_tracks_file.py; ``selfcal calibrate FILE``)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import selfcal
from selfcal._cli import main
from selfcal._tracks_file import calibration_report, summary_from_report, tracks_from_file

#: Zero-noise tracks give K to the rounding of the chain (tests/test_tracks.py::EXACT_TOL).
EXACT_TOL = 1e-9

K_TRUE = np.array([[820.0, 0.0, 330.0], [0.0, 790.0, 245.0], [0.0, 0.0, 1.0]])
SIZE = (660.0, 490.0)
#: The linear std is sigma times one propagated factor: doubling sigma doubles it to a few
#: roundings of that product.
STD_SCALING_RTOL = 8 * np.finfo(np.float64).eps
ENTRY_KEYS = {"K", "params", "std", "residual", "diagnosis"}
DIAGNOSIS_KEYS = {"status", "reason", "gap", "inconsistency", "nearest_motion", "start", "tracks"}


def _tracks() -> np.ndarray:
    """Five cameras of K_TRUE in general position about a cloud, a fifth of the observations
    unseen (all but the first 20 points), exact pixels."""
    rng = np.random.default_rng(11)
    X = rng.uniform(-1.0, 1.0, (80, 3))
    x = []
    axes = rng.standard_normal((5, 3))
    for k in range(5):
        R = selfcal.geometry.rotation_from_axis_angle(axes[k] / np.linalg.norm(axes[k]), 0.25 * (k + 1) * (-1) ** k)
        t = np.array([0.3 * np.sin(k), 0.2 * np.cos(2 * k), 6.0]) - R @ np.array([0.2 * k, -0.1 * k, 0.0])
        p = (X @ R.T + t) @ K_TRUE.T
        x.append(p[:, :2] / p[:, 2:])
    out = np.array(x)
    hidden = rng.uniform(size=out.shape[:2]) < 0.2
    hidden[:, :20] = False
    out[hidden] = np.nan
    return out


@pytest.fixture(scope="module")
def tracks_npz(tmp_path_factory: pytest.TempPathFactory) -> str:
    path = tmp_path_factory.mktemp("tracks") / "tracks.npz"
    np.savez(path, x=_tracks(), image_size=np.array(SIZE))
    return str(path)


def _calibrate_json(args: list[str], capsys: pytest.CaptureFixture[str]) -> dict:
    assert main(["calibrate", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


def test_json_has_every_method_with_k_params_std_residual_diagnosis(tracks_npz, capsys):
    data = _calibrate_json([tracks_npz], capsys)
    assert set(data) == {"methods"} and set(data["methods"]) == {"kruppa", "quadric", "quadric_rank3"}
    for entry in data["methods"].values():
        assert set(entry) == ENTRY_KEYS and DIAGNOSIS_KEYS <= set(entry["diagnosis"])
        assert entry["diagnosis"]["status"] == "ok"
        assert np.max(np.abs(np.array(entry["K"]) - K_TRUE)) / K_TRUE[0, 0] <= EXACT_TOL
        assert entry["std"] is None
        views = entry["diagnosis"]["tracks"]["views"]
        assert [v["outliers"] for v in views] == [0] * 5


def test_method_option_runs_one_route(tracks_npz, capsys):
    assert set(_calibrate_json(["--method", "quadric", tracks_npz], capsys)["methods"]) == {"quadric"}


def test_prior_options_hold_their_parameters(tracks_npz, capsys):
    data = _calibrate_json(["--method", "kruppa", "--prior", "zero-skew", "--prior", "principal-point=330,245", tracks_npz], capsys)
    fx, fy, skew, u, v = data["methods"]["kruppa"]["params"]
    assert skew == pytest.approx(0.0, abs=EXACT_TOL * fx) and (u, v) == pytest.approx((330.0, 245.0), rel=EXACT_TOL)
    assert fx == pytest.approx(K_TRUE[0, 0], rel=EXACT_TOL) and fy == pytest.approx(K_TRUE[1, 1], rel=EXACT_TOL)


def test_square_pixels_prior_on_other_pixels_is_not_their_k(tracks_npz, capsys):
    """fx != fy here: the prior is imposed, so the result has fx = fy and is not K_TRUE."""
    data = _calibrate_json(["--method", "kruppa", "--prior", "square-pixels", tracks_npz], capsys)
    entry = data["methods"]["kruppa"]
    if entry["params"] is not None:
        fx, fy = entry["params"][:2]
        assert fx == pytest.approx(fy, rel=EXACT_TOL)
        assert abs(fx - K_TRUE[0, 0]) > EXACT_TOL * K_TRUE[0, 0]
    else:
        assert entry["diagnosis"]["reason"]


def test_sigma_with_bundle_gives_the_maximum_likelihood_std(tracks_npz, capsys):
    data = _calibrate_json(["--method", "kruppa", "--bundle", "--sigma", "0.5", tracks_npz], capsys)
    entry = data["methods"]["kruppa"]
    assert entry["diagnosis"]["start"] and len(entry["std"]) == 5 and all(s > 0 for s in entry["std"])
    assert np.max(np.abs(np.array(entry["K"]) - K_TRUE)) / K_TRUE[0, 0] <= EXACT_TOL
    twice = _calibrate_json(["--method", "kruppa", "--bundle", "--sigma", "1", tracks_npz], capsys)
    assert np.allclose(twice["methods"]["kruppa"]["std"], 2 * np.array(entry["std"]), rtol=1e-6)


def test_sigma_without_bundle_gives_the_linear_std_of_complete_tracks(tmp_path, capsys):
    """Every point seen in every view, no outlier, no priors: the linear step's first-order std,
    proportional to sigma; with a prior, none, and the reason says why."""
    complete = _tracks()[:, :20]  # the points every view sees
    path = tmp_path / "complete.npz"
    np.savez(path, x=complete, image_size=np.array(SIZE))
    entry = _calibrate_json(["--method", "quadric", "--sigma", "0.5", str(path)], capsys)["methods"]["quadric"]
    assert len(entry["std"]) == 5 and all(s > 0 for s in entry["std"])
    assert np.max(np.abs(np.array(entry["K"]) - K_TRUE)) / K_TRUE[0, 0] <= EXACT_TOL
    twice = _calibrate_json(["--method", "quadric", "--sigma", "1", str(path)], capsys)["methods"]["quadric"]
    np.testing.assert_allclose(twice["std"], 2 * np.array(entry["std"]), rtol=STD_SCALING_RTOL)
    held = _calibrate_json(["--method", "quadric", "--sigma", "1", "--prior", "zero-skew", str(path)], capsys)
    assert held["methods"]["quadric"]["std"] is None and "priors" in held["methods"]["quadric"]["diagnosis"]["reason"]


def test_sigma_without_bundle_says_why_there_is_no_std(tracks_npz, capsys):
    entry = _calibrate_json(["--method", "kruppa", "--sigma", "1", tracks_npz], capsys)["methods"]["kruppa"]
    assert entry["std"] is None and "--bundle" in entry["diagnosis"]["reason"]


def test_text_summary_names_every_method(tracks_npz, capsys):
    assert main(["calibrate", "--method", "quadric", tracks_npz]) == 0
    out = capsys.readouterr().out
    assert out.startswith("quadric: ok fx 820 fy 790") and out.endswith("\n")


def test_json_file_with_null_for_unseen(tmp_path, capsys):
    x = _tracks()
    path = tmp_path / "tracks.json"
    path.write_text(json.dumps({"x": np.where(np.isnan(x), None, x).tolist(), "image_size": list(SIZE)}))
    loaded = tracks_from_file(path)
    assert np.array_equal(np.isnan(loaded["x"]), np.isnan(x)) and loaded["image_size"] == SIZE
    data = _calibrate_json(["--method", "kruppa", str(path)], capsys)
    assert np.max(np.abs(np.array(data["methods"]["kruppa"]["K"]) - K_TRUE)) / K_TRUE[0, 0] <= EXACT_TOL


def test_wrong_matches_are_reported_per_view(tmp_path, capsys):
    x = _tracks()
    x[2, 3:9] += [60.0, -45.0]
    np.savez(tmp_path / "t.npz", x=x, image_size=np.array(SIZE))
    entry = _calibrate_json(["--method", "quadric", str(tmp_path / "t.npz")], capsys)["methods"]["quadric"]
    assert entry["diagnosis"]["tracks"]["views"][2]["outliers"] >= 6
    assert np.max(np.abs(np.array(entry["K"]) - K_TRUE)) / K_TRUE[0, 0] <= EXACT_TOL


def _bad_files(tmp_path):
    x = _tracks()
    np.savez(tmp_path / "good.npz", x=x)
    good = (tmp_path / "good.npz").read_bytes()
    cases = {
        "missing": None,
        "nan_everywhere.json": json.dumps({"x": [[[None, None]] * 10] * 3}),
        "nan_everywhere.npz": {"x": np.full((3, 10, 2), np.nan)},
        "truncated.npz": good[: len(good) // 2],
        "truncated.json": json.dumps({"x": x[:, :5].tolist()})[:40],
        "wrong_shape.json": json.dumps({"x": np.zeros((3, 10)).tolist()}),
        "wrong_shape.npz": {"x": np.zeros((3, 10, 3))},
        "no_x.json": json.dumps({"points": []}),
        "list.json": "[1, 2]",
        "text.json": json.dumps({"x": "__import__('os')"}),
        "bad_size.json": json.dumps({"x": x[:, :20].tolist(), "image_size": [640, -1]}),
    }
    paths = {}
    for name, content in cases.items():
        path = tmp_path / name
        if isinstance(content, dict):
            np.savez(path, **content)
            path = path.with_name(name)  # np.savez keeps a name ending in .npz
        elif isinstance(content, bytes):
            path.write_bytes(content)
        elif content is not None:
            path.write_text(content)
        paths[name] = path
    return paths


BAD_NAMES = ["missing", "nan_everywhere.json", "nan_everywhere.npz", "truncated.npz", "truncated.json",
             "wrong_shape.json", "wrong_shape.npz", "no_x.json", "list.json", "text.json", "bad_size.json"]


@pytest.mark.parametrize("case", BAD_NAMES)
def test_bad_files_exit_2_with_one_line(case, tmp_path, capsys):
    path = _bad_files(tmp_path)[case]
    assert main(["calibrate", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("selfcal calibrate: error: ") and captured.err.count("\n") == 1
    assert "Traceback" not in captured.err


@pytest.mark.parametrize("args", [["--sigma", "-1"], ["--sigma", "nan"], ["--prior", "square"],
                                  ["--prior", "principal-point=1"], ["--method", "bundle"]])
def test_bad_options_exit_2_with_one_line(args, tracks_npz, capsys):
    try:
        code = main(["calibrate", *args, tracks_npz])
    except SystemExit as stop:  # argparse's own choices exit through the parser
        code = stop.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("selfcal") and err.count("\n") == 1 and "Traceback" not in err


def test_bad_file_from_a_real_process_has_no_traceback(tmp_path):
    path = _bad_files(tmp_path)["truncated.npz"]
    result = subprocess.run([sys.executable, "-m", "selfcal", "calibrate", str(path)], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 2 and result.stderr.count("\n") == 1 and "Traceback" not in result.stderr


def test_report_of_untracked_points_is_a_refusal_with_its_reason():
    """Three views that share fewer than 8 points: no route, every method says why."""
    x = _tracks()[:3]
    x[0, 10:] = np.nan
    x[1, :10] = np.nan
    report = calibration_report(x, image_size=SIZE)
    for entry in report["methods"].values():
        assert entry["K"] is None and entry["diagnosis"]["status"] != "ok" and entry["diagnosis"]["reason"]
    assert summary_from_report(report).count("\n") >= 3


def test_shipped_capture_reads_by_name():
    loaded = tracks_from_file("model-house")
    assert loaded["x"].ndim == 3 and loaded["x"].shape[-1] == 2 and np.isnan(loaded["x"]).any()
    assert loaded["K"] is None or np.asarray(loaded["K"]).shape == (3, 3)

