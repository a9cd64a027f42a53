"""Diagnosis of a user's cameras (selfcal._diagnose; ``selfcal diagnose FILE``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import selfcal
from selfcal._cli import main
from selfcal._diagnose import cameras_from_file, diagnosis_from_file, summary_from_diagnosis
from selfcal._motions import FAMILIES

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
K_SMALL = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])

#: Critical methods per family with 4 images, all pairs (tests/test_exact_critical.py proves
#: these exactly; the diagnosis must find them in float64).
CRITICAL = {
    "pure_translation": {"kruppa", "kruppa_scale_free", "quadric", "quadric_rank3"},
    "parallel_axes": {"kruppa", "kruppa_scale_free", "quadric", "quadric_rank3"},
    "planar": {"kruppa", "kruppa_scale_free", "quadric", "quadric_rank3"},
    "orbital": {"kruppa", "kruppa_scale_free", "quadric", "quadric_rank3"},
    "fixating": {"kruppa", "kruppa_scale_free", "quadric"},
    "half_turns": set(),
}


def _cameras(sim, trial=0):
    P = [K_SMALL @ np.hstack([np.eye(3), np.zeros((3, 1))])]
    for R, t in zip(sim.R[trial], sim.t[trial], strict=True):
        P.append(K_SMALL @ np.hstack([R, t[:, None]]))
    return np.array(P)


def _write(path: Path, data) -> Path:
    path.write_text(json.dumps({k: np.asarray(v).tolist() for k, v in data.items()}))
    return path


@pytest.mark.parametrize("motion", FAMILIES)
def test_diagnose_finds_the_critical_methods_of_each_family(motion, tmp_path):
    sim = selfcal.simulate(4, 1, 9, K=K_SMALL, motion=motion)
    path = _write(tmp_path / "m.json", {"K": K_SMALL, "R": sim.R[0], "t": sim.t[0]})
    d = diagnosis_from_file(path)
    critical = {m for m, e in d["methods"].items() if e["verdict"] == "critical"}
    assert critical == CRITICAL[motion]
    assert d["nearest_motion"]["motion"] == motion
    assert d["nearest_motion"]["departure"] <= 1e-12


def test_diagnose_general_motion_is_ok_everywhere():
    d = diagnosis_from_file(EXAMPLES / "general_motion.json")
    assert {e["verdict"] for e in d["methods"].values()} == {"ok"}
    assert d["nearest_motion"]["departure"] > 0.1


def test_diagnose_metric_cameras_match_their_motions(tmp_path):
    sim = selfcal.simulate(5, 1, 4, K=K_SMALL, motion="fixating")
    path = tmp_path / "cams.npz"
    np.savez(path, P=_cameras(sim) * np.array([1.0, -2.0, 3.0, 0.5, 7.0])[:, None, None])
    cams = cameras_from_file(path)
    assert np.allclose(cams["K"], K_SMALL, rtol=1e-12)
    assert np.allclose(cams["R"], sim.R[0], atol=1e-12) and np.allclose(
        cams["t"], sim.t[0], atol=1e-9
    )
    d = diagnosis_from_file(path)
    assert d["methods"]["kruppa"]["verdict"] == "critical"
    assert d["methods"]["quadric_rank3"]["verdict"] == "ok"
    assert "use the dual quadric with the rank-3 constraint" in d["methods"]["kruppa"]["advice"]


def test_diagnose_near_critical_between_critical_and_ok(tmp_path):
    verdicts = []
    for departure in (1e-7, 0.3):
        sim = selfcal.simulate(5, 1, 4, K=K_SMALL, motion="fixating", departure=departure)
        path = _write(tmp_path / f"d{departure}.json", {"K": K_SMALL, "R": sim.R[0], "t": sim.t[0]})
        verdicts.append(diagnosis_from_file(path)["methods"]["kruppa"]["verdict"])
    assert verdicts == ["near-critical", "ok"]


def test_diagnose_fundamental_matrices_judge_kruppa_only(tmp_path):
    sim = selfcal.simulate(4, 1, 3, K=K_SMALL, motion="fixating")
    path = _write(tmp_path / "f.json", {"F": sim.F[0] * 3.0, "e": sim.e[0] * -2.0, "K": K_SMALL})
    d = diagnosis_from_file(path)
    assert set(d["methods"]) == {"kruppa", "kruppa_scale_free"}
    assert d["methods"]["kruppa"]["verdict"] == "critical" and d["nearest_motion"] is None
    assert "not diagnosed" in summary_from_diagnosis(d)


@pytest.mark.parametrize(
    "name", ["turntable.json", "object_walkaround.json", "general_motion.json"]
)
def test_cli_diagnose_examples(name, capsys):
    assert main(["diagnose", str(EXAMPLES / name)]) == 0
    out = capsys.readouterr().out
    assert "nearest critical family" in out
    assert main(["diagnose", "--json", str(EXAMPLES / name)]) == 0
    data = json.loads(capsys.readouterr().out)
    for entry in data["methods"].values():
        assert {
            "rank",
            "null_dim",
            "effective_condition",
            "dehomogenised_condition",
            "nearest_motion",
            "departure",
            "verdict",
            "advice",
        } <= set(entry)


BAD = {
    "missing": None,
    "not_json": "this is not json",
    "list": "[1, 2, 3]",
    "no_keys": json.dumps({"x": 1}),
    "no_K": json.dumps({"R": np.eye(3)[None].repeat(2, 0).tolist(), "t": [[1, 0, 0], [0, 1, 0]]}),
    "shape": json.dumps({"P": np.zeros((3, 3, 3)).tolist()}),
    "nan": json.dumps(
        {
            "K": K_SMALL.tolist(),
            "R": [[[1, 0, 0], [0, 1, 0], [0, 0, 1]]] * 2,
            "t": [[1, 0, 0], [0, float("nan"), 0]],
        }
    ).replace("NaN", "NaN"),
    "two_cameras": json.dumps({"K": K_SMALL.tolist(), "R": [np.eye(3).tolist()], "t": [[1, 0, 0]]}),
    "text": json.dumps({"P": "import os"}),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_cli_diagnose_bad_files_exit_2_with_one_line(case, tmp_path, capsys):
    path = tmp_path / f"{case}.json"
    if BAD[case] is not None:
        path.write_text(BAD[case])
    assert main(["diagnose", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("selfcal diagnose: error: ") and err.count("\n") == 1


def test_cli_diagnose_needs_the_image_size_of_projective_cameras(tmp_path, capsys):
    sim = selfcal.simulate(4, 1, 3)
    P = np.concatenate([np.hstack([np.eye(3), np.zeros((3, 1))])[None], sim.P[0]])
    np.savez(tmp_path / "p.npz", P=P)
    assert main(["diagnose", str(tmp_path / "p.npz")]) == 2
    assert "image_size" in capsys.readouterr().err


def _world_cameras(sim, R_w, t_w, trial=0):
    """The cameras of sim in a world frame X_w = R_w^T (X - t_w): camera 1 is not [I | 0]."""
    cams = [np.hstack([np.eye(3), np.zeros((3, 1))])]
    for R, t in zip(sim.R[trial], sim.t[trial], strict=True):
        cams.append(np.hstack([R, t[:, None]]))
    G = np.eye(4)
    G[:3, :3], G[:3, 3] = R_w, t_w
    return np.array([K_SMALL @ c @ G for c in cams])


def test_metric_cameras_anywhere_in_the_world_give_their_relative_motions(tmp_path):
    """Camera 1 away from the origin: the relative translation t_k - R_k R_1^T t_1 (its sign
    matters once t_1 is not 0)."""
    from selfcal._geometry import rotation_from_axis_angle

    sim = selfcal.simulate(4, 1, 5, K=K_SMALL, motion="general")
    R_w = rotation_from_axis_angle(np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]), 0.7)
    np.savez(tmp_path / "w.npz", P=_world_cameras(sim, R_w, np.array([2.0, -1.0, 3.0])))
    cams = cameras_from_file(tmp_path / "w.npz")
    assert np.allclose(cams["R"], sim.R[0], atol=1e-10)
    assert np.allclose(cams["t"], sim.t[0], atol=1e-9)


@pytest.mark.parametrize(("count", "accepted"), [(2, False), (3, True)])
def test_three_cameras_are_the_fewest_accepted(count, accepted, tmp_path):
    sim = selfcal.simulate(4, 1, 6, K=K_SMALL)
    P = _cameras(sim)[:count]
    R, t = sim.R[0][: count - 1], sim.t[0][: count - 1]
    F, e = sim.F[0][: count - 1], sim.e[0][: count - 1]
    X = np.random.default_rng(2).uniform(-1, 1, (60, 3)) + [0, 0, 8.0]
    pix = np.einsum("kij,nj->kni", P, np.hstack([X, np.ones((60, 1))]))
    files = {
        "P": {"P": P},
        "tracks": {"x": pix[..., :2] / pix[..., 2:], "image_size": np.array([640.0, 480.0])},
        "motion": {"K": K_SMALL, "R": R, "t": t},
        "first": {"K": K_SMALL, "F": F, "e": e, "pairs": "first"},
    }
    for name, data in files.items():
        path = _write(tmp_path / f"{name}.json", data)
        if accepted:
            assert diagnosis_from_file(path)["n_images"] == count
        else:
            with pytest.raises(ValueError, match="at least 3|n >= 3|n_images >= 3"):
                cameras_from_file(path)


def test_the_pairs_of_fundamental_matrices_count_the_images(tmp_path):
    """m matrices of the pairs (1, k) are m + 1 images; of every pair, n (n - 1) / 2."""
    sim_first = selfcal.simulate(4, 1, 3, K=K_SMALL, pairs="first")
    sim_all = selfcal.simulate(4, 1, 3, K=K_SMALL, pairs="all")
    first = _write(tmp_path / "first.json", {"F": sim_first.F[0], "e": sim_first.e[0], "K": K_SMALL, "pairs": "first"})
    every = _write(tmp_path / "all.json", {"F": sim_all.F[0], "e": sim_all.e[0], "K": K_SMALL, "pairs": "all"})
    assert sim_first.F[0].shape[0] == 3 and sim_all.F[0].shape[0] == 6
    assert diagnosis_from_file(first)["n_images"] == 4
    assert diagnosis_from_file(every)["n_images"] == 4
    three = _write(tmp_path / "three.json", {"F": sim_all.F[0][:3], "e": sim_all.e[0][:3], "K": K_SMALL, "pairs": "all"})
    assert diagnosis_from_file(three)["n_images"] == 3


def test_the_rank3_verdict_counts_the_null_space_and_the_rank3_members():
    """The rank-3 route tolerates a 2-D null space with one rank-3 member; a 3-D one (or two
    members) leaves K undetermined."""
    from selfcal._diagnose import _verdict

    assert _verdict("quadric_rank3", {"null_dim": 3, "gap": 0.5}) == "critical"
    assert _verdict("quadric_rank3", {"null_dim": 2, "solutions": 2, "gap": 0.5}) == "critical"
    assert _verdict("quadric_rank3", {"null_dim": 2, "solutions": 1, "gap": 0.5}) == "ok"
    assert _verdict("quadric_rank3", {"null_dim": 1, "gap": 1e-4}) == "near-critical"
    assert _verdict("quadric", {"null_dim": 2, "gap": 0.5}) == "critical"
    assert _verdict("quadric", {"null_dim": 1, "gap": 0.5}) == "ok"


def _projective(P, seed=1):
    H = np.random.default_rng(seed).normal(size=(4, 4))
    return P @ H


@pytest.mark.parametrize("motion", ["general", "fixating", "pure_translation"])
def test_projective_cameras_are_diagnosed_as_in_any_other_frame(motion, tmp_path):
    """The scale-free equations' family and gap do not depend on the projective frame: the
    metric cameras and the same cameras in a random frame get one diagnosis; a general capture
    is ok with no family, a critical one shows its family."""
    sim = selfcal.simulate(5, 1, 4, K=K_SMALL, motion=motion)
    P = _cameras(sim)
    size = (640.0, 480.0)
    base = diagnosis_from_file(_write(tmp_path / "m.json", {"P": _projective(P, 2) * 1.0, "image_size": size}))
    moved = diagnosis_from_file(_write(tmp_path / "p.json", {"P": _projective(P, 3), "image_size": size}))
    assert base["input"] == moved["input"] == "projective"
    for name in ("kruppa", "quadric", "quadric_rank3"):
        a, b = base["methods"][name], moved["methods"][name]
        assert (a["verdict"], a["family_dim"]) == (b["verdict"], b["family_dim"])
    kruppa = base["methods"]["kruppa"]
    if motion == "general":
        assert {e["verdict"] for e in base["methods"].values()} == {"ok"}
        assert np.allclose(kruppa["K"], K_SMALL, rtol=1e-6)
        assert base["nearest_motion"]["departure"] > 0.1
    elif motion == "fixating":
        assert kruppa["verdict"] == "critical" and kruppa["family_dim"] >= 1
    else:
        assert {e["verdict"] for e in base["methods"].values()} == {"critical"}
        assert kruppa["family_dim"] == 5


def test_tracks_are_diagnosed_through_the_reconstruction(tmp_path):
    sim = selfcal.simulate(5, 1, 4, K=K_SMALL, motion="general")
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (60, 3)) + [0, 0, 8.0]
    x = []
    for P in _cameras(sim):
        p = np.hstack([X, np.ones((60, 1))]) @ P.T
        x.append(p[:, :2] / p[:, 2:])
    x = np.array(x)
    x[1, :5] = np.nan
    path = tmp_path / "x.npz"
    np.savez(path, x=x, image_size=[640.0, 480.0])
    d = diagnosis_from_file(path)
    assert d["input"] == "tracks" and d["n_images"] == 5
    assert {e["verdict"] for e in d["methods"].values()} == {"ok"}
    assert np.allclose(d["methods"]["kruppa"]["K"], K_SMALL, rtol=1e-6)
    assert main(["diagnose", str(path)]) == 0


def test_the_temples_real_cameras_in_a_projective_frame_are_diagnosed_as_metric_ones():
    """The Middlebury temple's published cameras: fed in a random projective frame, the
    scale-free diagnosis is the metric cameras' (the ring of views 1-10 critical for every
    route), and Kruppa's verdict is the metric diagnosis's for unknown scales."""
    from selfcal import datasets
    from selfcal._diagnose import diagnosis_from_cameras

    ds = datasets.load("temple-sparse-ring")
    for views in (list(range(10)), list(range(16))):
        P = np.array(ds.P)[views]
        metric = diagnosis_from_cameras({"kind": "projective", "P": P, "image_size": ds.image_size})
        moved = diagnosis_from_cameras({"kind": "projective", "P": _projective(P, 5), "image_size": ds.image_size})
        for name in ("kruppa", "quadric", "quadric_rank3"):
            a, b = metric["methods"][name], moved["methods"][name]
            assert (a["verdict"], a["family_dim"]) == (b["verdict"], b["family_dim"])
        R1, t1 = ds.R[views[0]], ds.t[views[0]]
        R = np.stack([ds.R[k] @ R1.T for k in views[1:]])
        t = np.stack([ds.t[k] - ds.R[k] @ R1.T @ t1 for k in views[1:]])
        known = diagnosis_from_cameras({"kind": "motion", "K": ds.K, "R": R, "t": t})
        assert moved["methods"]["kruppa"]["verdict"] == known["methods"]["kruppa_scale_free"]["verdict"] == "critical"
        if len(views) == 10:
            assert {e["verdict"] for e in moved["methods"].values()} == {"critical"}


def test_cli_diagnose_bad_npz(tmp_path, capsys):
    (tmp_path / "x.npz").write_bytes(b"PK\x03\x04 broken")
    assert main(["diagnose", str(tmp_path / "x.npz")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
