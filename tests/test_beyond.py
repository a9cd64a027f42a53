"""Tests of selfcal.beyond: end-to-end self-calibration from images, the gauge study,
the OpenCV and PoseLib cross-checks, the statistics and the entry point run_beyond."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import selfcal
from selfcal._calibrate import RANK_LOSS_FACTOR
from selfcal._io import dumps_json
from selfcal._validation import EPS
from selfcal.beyond import run_beyond
from selfcal.beyond._analysis import F32_AGREEMENT
from selfcal.beyond._crosscheck import (
    focal_from_fundamental_kruppa,
    focals_from_fundamental_poselib,
)
from selfcal.beyond._crosscheck_run import AGREEMENT_TOL, SPECIAL_RIG
from selfcal.beyond._experiment import METHODS, run_end_to_end
from selfcal.beyond._gauge import GAUGE_TOL_FACTOR, UNITS, matrices_in_gauge
from selfcal.beyond._scene import OTHER_RIG, PAPER_RIG, pixels_with_noise, scene_from_config
from selfcal.beyond._stats import stratified_spearman
from selfcal.images._reconstruct import normalizing_intrinsics, projective_reconstruction
from selfcal.images._refine import (
    REFINE_TOL,
    _theta,
    kruppa_residuals,
    refine_kruppa,
    refine_quadric,
)
from selfcal.images._twoview import (
    fundamental_distance,
    fundamental_from_points,
    fundamental_from_points_opencv,
)
from tests.strategies import log_uniform, make_scene, scenes

#: The refinement stops when the relative step falls below REFINE_TOL; the minimiser's
#: error is then about that step times the condition number of the residuals' Jacobian, which
#: is below 1e2 at the truth on these rigs (checked as a premise in the test). 1e3 REFINE_TOL
#: covers that with margin; a wrong local solution or an unconverged refinement errs by >1e-3.
ZERO_NOISE_TOL = 1e3 * REFINE_TOL

#: The premise of ZERO_NOISE_TOL: cond(J) of the normalised Kruppa residuals at the truth.
JACOBIAN_COND_PREMISE = 1e2

#: Linear calibration from exact data: the unit null vector is accurate to ~eps * kappa (kappa =
#: the effective condition number); K comes from it after division by x33 (c33 = 1), so its
#: relative error is ~ eps * kappa * ||x|| / |x33|. 1e3 covers the rounded operations between.
CALIBRATION_FACTOR = 1e3

VERDICTS = {"confirmed", "refuted", "conditional", "ill-posed", "inconclusive"}


# --- end to end ---------------------------------------------------------------------------


def test_end_to_end_recovers_K_exactly_at_zero_noise_for_both_methods() -> None:
    data = run_end_to_end(OTHER_RIG, 4, 11, levels=(0.0,), estimator="ours")
    for m in METHODS:
        err = data[f"err_refined_{m}_relative"]
        converged = data[f"converged_refined_{m}"]
        assert converged.sum() >= 3, (m, converged)
        assert np.all(err[converged] <= ZERO_NOISE_TOL), (m, err)
    for m in ("kruppa_n", "quadric_n"):  # the normalised routes converge on every trial
        assert data[f"converged_refined_{m}"].all(), m
    # premise of the tolerance: the Kruppa residuals are well conditioned at the truth
    scene = scene_from_config(OTHER_RIG, 4, 11)
    K_N = normalizing_intrinsics(OTHER_RIG.width, OTHER_RIG.height)
    sim = selfcal.simulation_from_motion(scene.K, scene.R, scene.t, pairs="all")
    F_N = K_N.T @ sim.F @ K_N
    e_N = np.linalg.solve(K_N, sim.e[..., None])[..., 0]
    theta = _theta(np.linalg.solve(K_N, scene.K))
    for t in range(4):
        F = F_N[t] / np.linalg.norm(F_N[t], axis=(-2, -1), keepdims=True)
        E = selfcal.geometry.cross_matrix(e_N[t] / np.linalg.norm(e_N[t], axis=-1, keepdims=True))
        r, J = kruppa_residuals(theta, F, E)
        assert np.abs(r).max() <= 64 * EPS  # the truth is a zero of the residuals
        assert np.linalg.cond(J) < JACOBIAN_COND_PREMISE


def test_end_to_end_with_opencv_is_limited_by_its_float32_input_at_zero_noise() -> None:
    ours = run_end_to_end(OTHER_RIG, 3, 11, levels=(0.0,), estimator="ours", methods=("quadric_n",))
    cv = run_end_to_end(OTHER_RIG, 3, 11, levels=(0.0,), estimator="opencv", methods=("quadric_n",))
    e_ours = ours["err_refined_quadric_n_relative"]
    e_cv = cv["err_refined_quadric_n_relative"]
    assert np.all(e_ours <= ZERO_NOISE_TOL)
    # float32 rounding of pixels (~3e-5 px) is far above float64 rounding, far below 0.25 px
    assert np.median(e_cv) > 100 * np.median(e_ours)
    assert np.all(e_cv < 1e-4)


def test_projective_reconstruction_reprojects_exactly_at_zero_noise() -> None:
    scene = scene_from_config(PAPER_RIG, 3, 5)
    K_N = normalizing_intrinsics(PAPER_RIG.width, PAPER_RIG.height)
    x = pixels_with_noise(scene, 0.0, 5)
    F12 = fundamental_from_points(x[:, 0], x[:, 1])
    P_N, P, X = projective_reconstruction(F12, x, K_N)
    assert np.array_equal(P[:, 0], np.broadcast_to(np.eye(3, 4), (3, 3, 4)))
    T = np.eye(4)
    T[:3, :3] = np.linalg.inv(K_N)
    proj = (P[:, :, None] @ (np.linalg.inv(T) @ X[..., None])[:, None])[..., 0]
    reproj = proj[..., :2] / proj[..., 2:3]
    # exact pixels ~ 1e3 px, a few hundred rounded operations: 1e-8 px is rounding, 0.01 px is not
    assert np.abs(reproj - x).max() < 1e-8


def test_pixel_noise_is_common_across_levels_and_keyed_by_seed() -> None:
    scene = scene_from_config(PAPER_RIG, 2, 3)
    a = pixels_with_noise(scene, 1.0, 3) - scene.x
    b = pixels_with_noise(scene, 2.0, 3) - scene.x
    np.testing.assert_allclose(b, 2 * a, rtol=0, atol=1e-9)
    assert not np.allclose(pixels_with_noise(scene, 1.0, 4), pixels_with_noise(scene, 1.0, 3))
    assert np.array_equal(pixels_with_noise(scene, 0.0, 3), scene.x)


def test_bad_input_raises_value_error_naming_it() -> None:
    scene = scene_from_config(PAPER_RIG, 1, 3)
    with pytest.raises(ValueError, match="sigma"):
        pixels_with_noise(scene, -1.0, 3)
    with pytest.raises(ValueError, match="estimator"):
        run_end_to_end(PAPER_RIG, 1, 3, estimator="matlab")
    with pytest.raises(ValueError, match="methods"):
        run_end_to_end(PAPER_RIG, 1, 3, methods=("hartley",))
    with pytest.raises(ValueError, match="seed"):
        run_beyond(__import__("pathlib").Path("unused"), -1, True)
    with pytest.raises(ValueError, match="N >= 8"):
        fundamental_from_points(np.zeros((5, 2)), np.zeros((5, 2)))


# --- cross-checks -------------------------------------------------------------------------


def test_opencv_eight_point_equals_ours_on_float32_rounded_points() -> None:
    scene = scene_from_config(PAPER_RIG, 6, 9)
    for sigma in (0.0, 0.5):
        x = pixels_with_noise(scene, sigma, 9)
        F_cv = fundamental_from_points_opencv(x[:, 0], x[:, 1])
        x32 = x.astype(np.float32).astype(np.float64)
        F_32 = fundamental_from_points(x32[:, 0], x32[:, 1])
        assert np.all(fundamental_distance(F_cv, F_32) <= F32_AGREEMENT)
    # control: at zero noise OpenCV's float32 input makes it differ from ours on float64 points
    x = pixels_with_noise(scene, 0.0, 9)
    F_64 = fundamental_from_points(x[:, 0], x[:, 1])
    F_cv = fundamental_from_points_opencv(x[:, 0], x[:, 1])
    assert np.median(fundamental_distance(F_cv, F_64)) > 1e3 * np.median(
        fundamental_distance(F_cv, fundamental_from_points(
            x.astype(np.float32).astype(np.float64)[:, 0], x.astype(np.float32).astype(np.float64)[:, 1]))
    )


def test_poselib_focal_agrees_with_our_kruppa_route_at_zero_noise() -> None:
    scene = scene_from_config(SPECIAL_RIG, 12, 2, experiment="beyond-poselib")
    sim = selfcal.simulation_from_motion(scene.K, scene.R, scene.t)
    pp = np.array([512.0, 384.0])
    for t in range(12):
        f_ours, ok = focal_from_fundamental_kruppa(sim.F[t, 0], pp)
        f1, f2 = focals_from_fundamental_poselib(sim.F[t, 0], pp)
        assert ok
        f_pl = np.sqrt(f1 * f2)
        assert abs(f_ours - f_pl) <= AGREEMENT_TOL * f_pl
        assert abs(f_ours - 1200.0) <= AGREEMENT_TOL * 1200.0
    # control: the special case's assumption matters: with the principal point 40 px off the
    # focal length is wrong or has no real solution (f^2 <= 0), on most trials
    off = [focal_from_fundamental_kruppa(sim.F[t, 0], pp + 40.0) for t in range(12)]
    wrong = [not (ok and abs(f - 1200.0) <= 1e-3 * 1200.0) for f, ok in off]
    assert sum(wrong) >= 9


# --- gauge study --------------------------------------------------------------------------


def _cond(M: np.ndarray) -> dict[str, np.ndarray]:
    return {kind: selfcal.condition_number(M, kind) for kind in ("effective", "dehomogenised")}


def _assert_same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    for kind in a:
        tol = GAUGE_TOL_FACTOR * EPS * np.maximum(a[kind], 1.0)
        assert np.all(np.abs(b[kind] / a[kind] - 1) <= tol), (kind, a[kind], b[kind])


@settings(deadline=None)
@given(scene=scenes(3), unit=log_uniform(UNITS[0], UNITS[-1]))
def test_kruppa_condition_numbers_are_invariant_under_the_unit_of_translation(scene, unit) -> None:
    A0, _ = matrices_in_gauge(scene.sim, "unit", 1.0)
    A1, _ = matrices_in_gauge(scene.sim, "unit", unit)
    _assert_same(_cond(A0), _cond(A1))


@settings(deadline=None)
@given(scene=scenes(3), seed=st.integers(0, 2**32 - 1))
def test_kruppa_condition_numbers_are_invariant_under_the_projective_frame(scene, seed) -> None:
    g = np.random.default_rng(seed)  # a test-local frame; the library's draws use selfcal._random
    G = g.standard_normal((1, 4, 4))
    A0, _ = matrices_in_gauge(scene.sim, "frame_H", None)
    A1, _ = matrices_in_gauge(scene.sim, "frame_H", G)
    A2, _ = matrices_in_gauge(scene.sim, "frame_ad", (g.standard_normal(3), 1 + g.random()))
    _assert_same(_cond(A0), _cond(A1))
    _assert_same(_cond(A0), _cond(A2))


def _calibration_tol(M: np.ndarray) -> float:
    _, sv, Vt = np.linalg.svd(M)
    x = Vt[..., -1, :]
    kappa = sv[..., 0] / sv[..., M.shape[-1] - 2]
    return float(np.max(CALIBRATION_FACTOR * EPS * kappa / np.abs(x[..., 5])))


#: A calibration may refuse a matrix as rank deficient only where the rule has reason to: the
#: row-equilibrated matrix's second-smallest singular value within this factor of the rule's
#: bound (RANK_LOSS_FACTOR max(r, c) eps sigma_1, selfcal._calibrate); the factor covers the
#: two SVDs' rounding of a singular value that small (both backward stable, ~eps sigma_1).
RANK_LOSS_MARGIN = 2.0


def _refused_by_rounding(M: np.ndarray) -> bool:
    """Whether the null vector of M is at the rounding level by calibrate's rank-loss rule."""
    rows, cols = M.shape[-2:]
    size = np.abs(M).max(axis=-1, keepdims=True)
    sv = np.linalg.svd(M / np.where(size > 0, size, 1.0), compute_uv=False)
    bound = RANK_LOSS_FACTOR * max(rows, cols) * EPS * sv[..., 0]
    return bool(np.all(sv[..., cols - 2] <= RANK_LOSS_MARGIN * bound))


@settings(deadline=None)
@given(scene=scenes(3), unit=log_uniform(UNITS[0], UNITS[-1]), seed=st.integers(0, 2**32 - 1),
       gauge=st.sampled_from(["unit", "frame_ad", "frame_H", "image"]))
@example(  # a frame of huge entries (d = 0.011, principal point at 0): B's sigma_9 / sigma_1 is 4e-14
    scene=make_scene(
        np.diag([244.69193226, 244.69193226, 1.0]),
        [[-0.18255452, -0.84656591, 0.5], [0.50087364, 0.78006448, 0.375]],
        [1.0, 1.0],
        [[-0.72881679, -0.21779267, 7.34979881], [0.84298065, 0.42553626, 0.32909346]],
        a=[0.0, 1.0, 0.0], d=0.011108996538242306,
    ),
    unit=1.0, seed=0, gauge="image",
)
def test_linear_calibration_from_exact_data_is_invariant_under_every_gauge(scene, unit, seed, gauge) -> None:
    """The true K in every gauge, or, where rounding decides the null vector (the rule's
    bound: :func:`_refused_by_rounding`), the documented rank-loss refusal."""
    g = np.random.default_rng(seed)
    option = {
        "unit": unit,
        "frame_ad": (g.standard_normal(3), 1 + g.random()),
        "frame_H": g.standard_normal((1, 4, 4)),
        "image": np.linalg.inv(normalizing_intrinsics(1024, 768)),
    }[gauge]
    A, B = matrices_in_gauge(scene.sim, gauge, option)
    back = np.linalg.inv(option) if gauge == "image" else np.eye(3)
    for M, calibrate in ((A, selfcal.calibrate_kruppa), (B, selfcal.calibrate_quadric)):
        try:
            K = back @ calibrate(M)[0]
        except ValueError as error:
            assert "rank loss" in str(error) and _refused_by_rounding(M), (gauge, str(error))
            continue
        K = K / K[2, 2]
        rel = np.abs(K - scene.K).max() / np.abs(scene.K).max()
        assert rel <= _calibration_tol(M), (gauge, rel)


def test_quadric_condition_numbers_change_with_the_unit_where_kruppa_does_not() -> None:
    # the gauge study's finding, pinned: the quadric's conditioning is not intrinsic
    sim = selfcal.simulate(3, 20, 1, experiment="beyond-gauge")
    A0, B0 = matrices_in_gauge(sim, "unit", 1.0)
    A1, B1 = matrices_in_gauge(sim, "unit", 10.0)
    cb0 = selfcal.condition_number(B0, "effective")
    cb1 = selfcal.condition_number(B1, "effective")
    assert np.median(np.abs(cb1 / cb0 - 1)) > 0.1  # strict: the quadric's measure moves
    _assert_same(_cond(A0), _cond(A1))  # control: Kruppa's does not, same motions


# --- statistics ---------------------------------------------------------------------------


def test_stratified_spearman_is_one_for_a_monotone_relation_and_ignores_strata() -> None:
    x = np.linspace(1, 2, 60)
    strata = np.repeat([1, 2, 3], 20)
    res = stratified_spearman(x, x**3, strata, seed=0, key="t")
    assert res["rho"] == pytest.approx(1.0) and res["low"] == pytest.approx(1.0)
    # a predictor that only tracks the stratum (y noise within strata) is not credited
    y = strata * 10.0 + np.cos(np.arange(60) * 2.3)
    res = stratified_spearman(strata.astype(float), y, strata, seed=0, key="t")
    assert res["rho"] is None  # within a stratum x is constant: undefined, not 1
    res = stratified_spearman(x, -x, strata, seed=0, key="t")
    assert res["rho"] == pytest.approx(-1.0)
    with pytest.raises(ValueError, match="NaN"):
        stratified_spearman(np.array([1.0, np.nan]), np.array([1.0, 2.0]), np.array([1, 1]), seed=0, key="t")


@example(seed=0)
@settings(deadline=None, max_examples=10)
@given(seed=st.integers(0, 2**16))
def test_stratified_spearman_interval_brackets_the_estimate(seed) -> None:
    g = np.random.default_rng(seed)
    x = g.standard_normal(80)
    y = x + g.standard_normal(80)
    res = stratified_spearman(x, y, np.repeat([0, 1], 40), seed=seed, key="b")
    assert res["low"] <= res["rho"] <= res["high"]
    assert res["low"] > 0  # a strong relation (rho ~ 0.7 with n = 80) is detected


# --- entry point --------------------------------------------------------------------------


def test_quick_run_beyond_writes_its_files_and_findings(tmp_path) -> None:
    result = run_beyond(tmp_path, 20060104, True)
    ids = [f["id"] for f in result["findings"]]
    assert ids == ["B1", "B2", "B3", "B4", "B5"]
    for f in result["findings"]:
        assert f["verdict"] in VERDICTS
        assert f["summary"] and f["statement"]
        for fig in f["figures"]:
            assert (tmp_path / fig).stat().st_size > 10_000
        assert f["id"] in result["markdown"]
    dumps_json(result["findings"])  # JSON-safe: no NaN, no numpy types
    for name in ("beyond_trials_paper.csv", "beyond_gauge.npz", "beyond_poselib.csv"):
        assert (tmp_path / name).stat().st_size > 0
    # the gauge table is a Markdown table of the report, not a picture of one
    assert not list(tmp_path.glob("*gauge*.png"))
    assert "| measure (method/kind/scales) |" in result["markdown"]
    stored = json.loads((tmp_path / "beyond_findings.json").read_text())
    assert stored["seed"] == 20060104
    # the cross-checks hold even in the quick run
    assert result["findings"][3]["verdict"] == "confirmed"


def test_end_to_end_is_reproducible() -> None:
    a = run_end_to_end(PAPER_RIG, 2, 21, levels=(0.5,), methods=("kruppa_n",))
    b = run_end_to_end(PAPER_RIG, 2, 21, levels=(0.5,), methods=("kruppa_n",))
    for key, value in a.items():
        if isinstance(value, np.ndarray):
            assert np.array_equal(value, b[key], equal_nan=value.dtype.kind == "f"), key


# The stage of the determinism regression below: the zero-noise quadric refinement of the
# "other" rig with the default run's seed and trial count. Its trial 16 refines to a nearly
# degenerate Jacobian (fx -> 0), where MINPACK ("lm", the refinement's former minimiser) read one
# element past the Jacobian: with it, MALLOC_PERTURB_=1 and =77 gave different outputs
# (valid_refined_quadric[16] False vs True).
_HEAP_STAGE = """
import hashlib, json, sys
import numpy as np
from selfcal.beyond._experiment import run_end_to_end
from selfcal.beyond._scene import OTHER_RIG
data = run_end_to_end(OTHER_RIG, 40, 20060104, levels=(0.0,), methods=("quadric",))
digest = hashlib.sha256()
for key in sorted(k for k in data if k != "meta"):
    digest.update(key.encode())
    digest.update(np.ascontiguousarray(data[key]).tobytes())
fresh = np.empty(4096)  # a fresh heap block: its bytes show the fill MALLOC_PERTURB_ sets
json.dump({"stage": digest.hexdigest(), "heap": hashlib.sha256(fresh.tobytes()).hexdigest()}, sys.stdout)
"""


def test_refinement_does_not_depend_on_uninitialised_heap_memory() -> None:
    """The same stage in two processes whose heaps hold different bytes (glibc's
    MALLOC_PERTURB_ fills allocated and freed blocks with a pattern) gives identical arrays."""
    root = Path(__file__).resolve().parents[1]
    procs = []
    for pattern in ("1", "77"):
        env = {**os.environ, "MALLOC_PERTURB_": pattern, "PYTHONPATH": str(root)}
        procs.append(subprocess.Popen(
            [sys.executable, "-c", _HEAP_STAGE], cwd=root, env=env,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        ))
    outs = []
    for proc in procs:
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 0, stderr
        outs.append(json.loads(stdout))
    if outs[0]["heap"] == outs[1]["heap"]:  # control: the two heaps must really differ
        pytest.skip("MALLOC_PERTURB_ is not honoured here (not glibc): the heaps cannot be varied")
    assert outs[0]["stage"] == outs[1]["stage"]


def test_refinement_does_not_run_minpack(monkeypatch) -> None:
    """The root cause of the heap dependence, pinned on any platform: SciPy 1.17's MINPACK
    (``least_squares(method="lm")``) reads past the end of the Jacobian, so the refinement of
    more than one unknown must not call it (_methods.REFINE_METHOD)."""
    from scipy.optimize import _minpack

    def refuse(*args: object) -> None:
        raise AssertionError("the refinement called MINPACK's lmder")

    monkeypatch.setattr(_minpack, "_lmder", refuse)
    scene = scene_from_config(OTHER_RIG, 1, 5)
    sim = selfcal.simulation_from_motion(scene.K, scene.R, scene.t, pairs="all")
    K0 = normalizing_intrinsics(OTHER_RIG.width, OTHER_RIG.height)
    kruppa = refine_kruppa(sim.F[0], sim.e[0], K0)
    x = pixels_with_noise(scene, 0.0, 5)
    _, P, _ = projective_reconstruction(sim.F[:, 0], x, K0)
    quadric = refine_quadric(P[0, 1:], K0, np.zeros(3))
    assert kruppa.nfev > 1 and quadric.nfev > 1  # both iterated (the patched lmder was reachable)


@pytest.mark.thorough
def test_default_run_beyond_verdicts(tmp_path) -> None:
    result = run_beyond(tmp_path, 20060104, False)
    verdicts = {f["id"]: f["verdict"] for f in result["findings"]}
    assert verdicts["B4"] == "confirmed"
    assert verdicts["B3"] == "refuted"


@pytest.mark.thorough
def test_end_to_end_zero_noise_many_trials_well_posed_rig() -> None:
    rig = dataclasses.replace(OTHER_RIG, aim_spread=(0.5, 0.8))
    data = run_end_to_end(rig, 30, 3, levels=(0.0,), estimator="ours", methods=("kruppa_n", "quadric_n"))
    for m in ("kruppa_n", "quadric_n"):
        # a refinement started from the prior (linear step not PSD) may end in another local
        # minimum; from a valid linear start it reaches the truth
        started = data[f"valid_linear_{m}"]
        assert started.mean() >= 0.9, m
        assert np.all(data[f"err_refined_{m}_relative"][started] <= ZERO_NOISE_TOL), m


def test_a_median_difference_is_decided_by_its_paired_interval() -> None:
    from selfcal.beyond._analysis import median_difference

    rng = np.random.default_rng(4)
    base = rng.lognormal(size=200)
    shown = median_difference(base, 3 * base, seed=1, key="test/shown")
    assert shown["decision"] == "shown" and shown["low"] > 0
    assert median_difference(3 * base, base, seed=1, key="test/refuted")["decision"] == "refuted"
    noise = rng.lognormal(size=200)
    tie = median_difference(base, noise, seed=1, key="test/tie")
    assert tie["decision"] == "tie" and tie["low"] < 0 < tie["high"]
    failed = base.copy()
    failed[:150] = np.inf  # most trials of the second route failed: its median error is +inf
    lost = median_difference(base, failed, seed=1, key="test/failed")
    assert lost["difference"] is None and lost["decision"] == "shown"  # +inf: the worse route
    both = median_difference(failed, failed, seed=1, key="test/both")
    assert both["decision"] == "tie"  # both routes failed: no difference
    again = median_difference(base, 3 * base, seed=1, key="test/shown")
    assert again == shown  # keyed by (seed, key): reproducible


def _gauge_table(counts: dict[str, dict[str, int]], invariant: dict[str, bool]) -> dict:
    """A B3 table for one (kind, scales) key: per gauge, the trials with cond(B) > cond(A) of
    each option (of 100) and whether both methods' measures are invariant."""
    from selfcal.beyond._gauge import GAUGES

    key = "effective/exact"
    share = {key: {}}
    cells = {f"{m}/{key}": {} for m in ("kruppa", "quadric")}
    for g in GAUGES:
        by = counts.get(g, {"a": 60, "b": 60})
        share[key][g] = {"trials": 100, "count_by_option": by, "flips": False}
        for m in cells:
            cells[m][g] = {"invariant": invariant.get(g, False)}
    return {"share": share, "cells": cells}


def test_b3_is_refuted_by_a_gauge_that_moves_the_share_and_shown_by_invariance() -> None:
    from selfcal.beyond._analysis import gauge_summary
    from selfcal.beyond._gauge import GAUGES

    moved = _gauge_table({GAUGES[0]: {"a": 50, "b": 99}}, {})
    verdict, ev = gauge_summary(moved)
    assert verdict == "refuted" and ev["comparison_cells"]["effective/exact"]["moved_by"] == [GAUGES[0]]
    # shares that move within their intervals are a tie: undecided, not refuted
    tied = _gauge_table({GAUGES[0]: {"a": 55, "b": 65}}, {})
    assert gauge_summary(tied)[0] == "inconclusive"
    # every gauge leaves both measures invariant: shown
    assert gauge_summary(_gauge_table({}, {g: True for g in GAUGES}))[0] == "confirmed"
    # a move visible at 95 % but not at the Bonferroni level across the gauges does not refute
    edge = _gauge_table({GAUGES[0]: {"a": 50, "b": 72}}, {g: True for g in GAUGES[1:]})
    cell = gauge_summary(edge)[1]["comparison_cells"]["effective/exact"]
    assert cell["sides"][GAUGES[0]] == "below" and cell["corrected_sides"][GAUGES[0]] == "tie"
    assert cell["decision"] == "tie"
