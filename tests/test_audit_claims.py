"""The audit's experiments and verdicts (the claim modules of selfcal.audit).

A claim of the paper that the measurements refute is pinned as a strict expectation that the
claim fails (``xfail(strict=True, raises=AssertionError)``), with a control that raises a
different error, so that a broken measurement fails the test instead of passing vacuously.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

import selfcal as sc
from selfcal.audit._algebra import claim_C11
from selfcal.audit._config import PLANES, AuditConfig
from selfcal.audit._frame import claim_C10
from selfcal.audit._remarks import DEPENDENCE_P, MATERIAL_CHANGE, claim_C6
from selfcal.audit._sweeps import ROUNDING_FLOOR_COND

SEED = 20060104
TRIALS = 60
CFG = AuditConfig(seed=SEED, trials=TRIALS, translation_scales=(1e-2, 1.0, 1e2))


class ControlFailed(RuntimeError):
    """The measurement a refutation rests on is not working."""


def _mc(**kw: object) -> dict[str, np.ndarray]:
    return sc.monte_carlo(
        3,
        TRIALS,
        SEED,
        experiment="test-claims",
        kinds=("plain", "effective", "dehomogenised"),
        **kw,
    )  # type: ignore[arg-type]


def test_plain_condition_number_at_exact_scale_is_rounding_noise() -> None:
    """C1 with MATLAB's cond: sigma_min of A(s) is at rounding level in every trial (ill-posed)."""
    r = _mc()
    assert np.all(r["kruppa_plain"] >= ROUNDING_FLOOR_COND)
    # control: the effective kind of the same matrices is far from the floor
    assert np.all(r["kruppa_effective"] < ROUNDING_FLOOR_COND * 1e-6)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="C1 fails for the effective kind")
def test_claim_C1_every_trial_effective_kind() -> None:
    r = _mc()
    larger = r["quadric_effective"] > r["kruppa_effective"]
    if not (np.any(larger) and np.all(r["quadric_effective"] < ROUNDING_FLOOR_COND)):
        raise ControlFailed("the comparison is not live: no trial has cond(B) > cond(A)")
    assert np.all(larger)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="C2 fails for the effective kind")
def test_claim_C2_quadric_mean_larger_effective_kind() -> None:
    # means of heavy-tailed condition numbers need many trials to settle (100 do not: see the
    # audit's bootstrap intervals); 2000 trials at levels where the gap is clear
    means = []
    for level in (0.6, 1.0, 1.5):
        r = sc.monte_carlo(
            3,
            2000,
            SEED,
            experiment="test-claims",
            kinds=("effective", "dehomogenised"),
            scale_noise=level,
        )
        means.append(
            (
                r["kruppa_effective"].mean(),
                r["quadric_effective"].mean(),
                r["kruppa_dehomogenised"].mean(),
                r["quadric_dehomogenised"].mean(),
            )
        )
    m = np.array(means)
    if not np.all(m[:, 3] > m[:, 2]):
        raise ControlFailed("the dehomogenised kind should show cond(B) > cond(A)")
    assert np.all(m[:, 1] > m[:, 0])


def test_claim_C6_kruppa_invariant_quadric_not() -> None:
    finding = claim_C6(CFG, {})
    assert finding.verdict == "confirmed"
    cells = {(c["method"], c["kind"]): c for c in finding.evidence["cells"]}
    assert cells["kruppa", "effective"]["trials_invariant"] == TRIALS
    assert cells["quadric", "effective"]["median_max_relative_change"] > MATERIAL_CHANGE


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="C7 fails for Kruppa, effective kind")
def test_claim_C7_kruppa_effective_depends_on_angle() -> None:
    angles = np.radians([5.0, 20.0, 45.0, 90.0, 135.0])
    groups = {m: [] for m in ("kruppa", "quadric")}  # type: dict[str, list[np.ndarray]]
    for a in angles:
        r = _mc(angle_range=(a, a))
        for m in groups:
            groups[m].append(r[f"{m}_effective"])
    if not stats.kruskal(*groups["quadric"]).pvalue < DEPENDENCE_P:
        raise ControlFailed("the test should detect the quadric's dependence on the angle")
    assert stats.kruskal(*groups["kruppa"]).pvalue < DEPENDENCE_P


def test_rotation_by_180_degrees_loses_rank() -> None:
    """Found by the C7 sweep: with every rotation angle exactly pi, both matrices lose rank."""
    r = _mc(angle_range=(np.pi, np.pi))
    assert np.all(r["kruppa_effective"] >= ROUNDING_FLOOR_COND)
    assert np.all(r["quadric_effective"] >= ROUNDING_FLOOR_COND)
    near = _mc(angle_range=(0.9 * np.pi, 0.9 * np.pi))  # control: not at 162 degrees
    assert np.all(near["kruppa_effective"] < ROUNDING_FLOOR_COND)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="C10 refuted: B depends on a, d")
def test_claim_C10_a_and_d_do_not_affect_results() -> None:
    paper = _mc()
    other = _mc(**PLANES["a=(1,2,3), d=5"])
    if not np.array_equal(paper["kruppa_effective"], other["kruppa_effective"]):
        raise ControlFailed("A does not involve a, d: it must be bit-identical")
    change = np.abs(other["quadric_effective"] / paper["quadric_effective"] - 1)
    assert np.median(change) <= MATERIAL_CHANGE


def test_claim_C10_verdict_is_refuted() -> None:
    assert claim_C10(CFG, {}).verdict == "refuted"


def test_claim_C11_counts() -> None:
    finding = claim_C11(CFG, {})
    rows = {(r["n_images"], r["pairs"]): r for r in finding.evidence["rows"]}
    assert all(r["constraints_per_F"] == [2] for r in rows.values())
    assert rows[3, "all"]["constraints_total"] == [5]
    assert rows[3, "first"]["constraints_total"] == [4]
    assert finding.verdict == "confirmed"


def test_claim_C6_no_effect_is_shown_by_equivalence_and_an_effect_by_its_interval() -> None:
    finding = claim_C6(CFG, {})
    for c in finding.evidence["cells"]:
        if not c["meaningful"]:
            assert c["decision"] is None
            continue
        low, high = c["median_max_relative_change_interval"]
        if c["method"] == "kruppa":
            assert c["claim"] == "no effect" and high < MATERIAL_CHANGE and c["decision"] == "shown"
        else:
            assert c["claim"] == "effect" and low > MATERIAL_CHANGE and c["decision"] == "shown"
    assert finding.evidence["decisions"] == {"shown": 4, "refuted": 0, "tie": 0}


def test_claim_C7_contrast_is_between_the_sweep_end_points() -> None:
    """The effect size is taken between angles fixed before the data (the first and last angle
    not at rounding level), not between the angles of the largest and smallest median."""
    from selfcal.audit._remarks import DEPENDENCE_FACTOR, claim_C7

    cfg = AuditConfig(seed=SEED, trials=TRIALS, angle_grid_deg=(5.0, 20.0, 45.0, 135.0, 180.0))
    finding = claim_C7(cfg, {})
    for c in finding.evidence["cells"]:
        if not c["meaningful"]:
            continue
        kept = [a for a in cfg.angle_grid_deg if a not in c["degenerate_angles_deg"]]
        assert c["end_points_deg"] == [kept[0], kept[-1]]
        med = dict(zip(cfg.angle_grid_deg, c["median"], strict=True))
        assert c["end_point_ratio"] == pytest.approx(med[kept[-1]] / med[kept[0]], rel=1e-12)
        low, high = c["end_point_ratio_interval"]
        outside = low > DEPENDENCE_FACTOR or high < 1 / DEPENDENCE_FACTOR
        inside = 1 / DEPENDENCE_FACTOR < low and high < DEPENDENCE_FACTOR
        assert c["decision"] == ("shown" if outside else "refuted" if inside else "tie")
    assert 180.0 in finding.evidence["cells"][1]["degenerate_angles_deg"]  # rank loss: left out


def test_C9_thresholds_are_cells_of_the_every_test() -> None:
    """Pinned: the close levels' medians below tau and the far level's above it, every interval
    on its side, shows the claim; a tau under a close median's interval refutes it."""
    from selfcal.audit._calibration import threshold_cells

    def iv(low: float, high: float) -> tuple[tuple[float, float], tuple[float, float]]:
        return (low, high), (low - 0.005, high + 0.005)  # the Bonferroni interval is wider

    intervals = {
        ("kruppa", 0.02): iv(0.03, 0.05), ("kruppa", 0.04): iv(0.06, 0.09),
        ("kruppa", 0.1): iv(0.14, 0.20),
        ("quadric", 0.02): iv(0.02, 0.03), ("quadric", 0.04): iv(0.04, 0.05),
        ("quadric", 0.1): iv(0.12, 0.15),
    }
    cells = threshold_cells(intervals, (0.02, 0.04), 0.1)
    shown = [c for c in cells if c["decision"] == "shown"]
    assert [(c["tau_low"], c["tau_high"]) for c in shown] == [(0.09, 0.12)]
    def at(tau: float) -> str:
        return next(
            c["decision"] for c in cells
            if (c["tau_low"] is None or c["tau_low"] < tau) and (c["tau_high"] is None or tau < c["tau_high"])
        )

    assert cells[0]["tau_low"] is None and cells[0]["decision"] == "refuted"  # tiny tau
    assert cells[-1]["tau_high"] is None and cells[-1]["decision"] == "refuted"  # huge tau
    assert at(0.087) == "tie"  # inside the raw interval of Kruppa at 4 %
    assert at(0.01) == "refuted" and at(0.1) == "shown" and at(0.3) == "refuted"
    # adjacent stretches differ: one cell per stretch of one decision
    assert all(a["decision"] != b["decision"] for a, b in zip(cells, cells[1:], strict=False))
    from selfcal.audit._decisions import verdict_from_decisions

    assert verdict_from_decisions(c["decision"] for c in cells) == "conditional"
    # control: the far level's error below the close ones': every tau is refuted
    swapped = dict(intervals)
    swapped[("kruppa", 0.1)] = iv(0.01, 0.015)
    cells = threshold_cells(swapped, (0.02, 0.04), 0.1)
    assert {c["decision"] for c in cells} <= {"refuted", "tie"}
    assert not any(c["decision"] == "shown" for c in cells)
    # a failed calibration (infinite median) at a close level refutes closeness for every tau
    failed = dict(intervals)
    failed[("quadric", 0.02)] = ((float("inf"), float("inf")), (float("inf"), float("inf")))
    assert {c["decision"] for c in threshold_cells(failed, (0.02, 0.04), 0.1)} == {"refuted"}


def _ordering_cells(shares: dict[str, tuple[int, int]]) -> list[dict[str, object]]:
    return [
        {"kind": "effective", "meaningful": True, "quadric_larger": k, "trials": n,
         "setting": {"factor": factor, "label": factor}}
        for factor, (k, n) in shares.items()
    ]


def test_C14_is_ill_posed_when_the_gauge_alone_decides_both_ways() -> None:
    from types import SimpleNamespace

    from selfcal.audit._synthesis import claim_C14

    def run(shares: dict[str, tuple[int, int]], lower: str) -> str:
        c1 = SimpleNamespace(evidence={"per_image_count": {"3": _ordering_cells(shares)}}, verdict="x")
        c9 = SimpleNamespace(evidence={"table": [], "method_difference": [
            {"noise_law": "std", "level": 0.1, "lower": lower, "kruppa_minus_quadric": 0.0,
             "interval": [-1.0, 1.0]}]}, verdict="x")
        return claim_C14(AuditConfig(), {"findings": {"C1": c1, "C9": c9}}).verdict

    # the paper's setting and a unit of translation on opposite sides of 1/2: the same geometry
    assert run({"default": (30, 100), "translation scale": (90, 100)}, "kruppa") == "ill-posed"
    # control: a tie and a win do not change hands; with the calibration for Kruppa too, the
    # table gives shown + tie = inconclusive, and with it for the quadric, conditional
    assert run({"default": (50, 100), "translation scale": (90, 100)}, "kruppa") == "inconclusive"
    assert run({"default": (50, 100), "translation scale": (90, 100)}, "quadric") == "conditional"
    assert run({"default": (95, 100), "translation scale": (90, 100)}, "kruppa") == "confirmed"
    # symmetric: the mirrored shares and calibration give the mirrored verdict, whatever the
    # share does in between (its move no longer enters the verdict)
    assert run({"default": (5, 100), "translation scale": (10, 100)}, "quadric") == "refuted"
