"""The one decision table of the audit: how a cell is decided, and how cells make a verdict.

Every claim of the paper (C1..C14) and every finding beyond it (B1..B7) is judged the same way.
A *cell* is one of the choices the report names (a setting of the paper's sweep, a kind of
condition number, a rig, a noise level, a closeness threshold); inside a cell the claim's own
quantifier holds ("in every trial", "at every level", "under every gauge"). A cell is decided
from its intervals (:mod:`selfcal.audit._intervals`) by one of the tests of :data:`CELL_TESTS`:

- ``shown``: the interval lies wholly on the claim's side;
- ``refuted``: it lies wholly on the other side;
- ``tie``: it straddles the boundary, so the data decide neither way.

The cells then combine by :data:`VERDICT_TABLE` (:func:`verdict_from_decisions`): confirmed
when every cell is shown, refuted when every cell is refuted, conditional when some are shown
and some refuted (the claim holds under the choices the report names and fails under others),
inconclusive otherwise (ties with one side or none: absence of evidence is not evidence), and
ill-posed when no cell measures anything or when cells that differ by a change of gauge alone
(the same geometry) decide both ways.

Two symmetries hold by construction and are property-tested (tests/test_audit_decisions.py):
swapping the two methods (every side mirrored, the claim naming the other method) leaves every
decision as it was, and replacing the claim by its negation (the other side, "some" for "every",
"no effect" for "effect") mirrors every decision (shown <-> refuted) and every verdict
(confirmed <-> refuted). A claim of no effect is shown only by an equivalence test against a
stated margin (two one-sided tests, TOST: the interval inside the margin), never by a test that
fails to find an effect.

References: D. J. Schuirmann (1987), J. Pharmacokinet. Biopharm. 15 (TOST); R. L. Berger
(1982), Technometrics 24 (intersection-union tests: "every" needs no correction); S. Holm
(1979), Scand. J. Statist. 6 (union-intersection tests: "some" does).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from selfcal.audit._intervals import MIRROR_SIDE

__all__ = [
    "DECISIONS",
    "VERDICTS",
    "MIRROR_DECISION",
    "MIRROR_VERDICT",
    "CELL_TESTS",
    "VERDICT_TABLE",
    "RULES",
    "Rule",
    "TESTS",
    "decision_from_side",
    "decision_from_subtests",
    "decision_every_trial",
    "decision_from_effect",
    "decision_exact",
    "negated_quantifier",
    "tally",
    "verdict_from_decisions",
    "verdict_from_tally",
    "sides_of_differences",
]

Decision = Literal["shown", "refuted", "tie"]
Verdict = Literal["confirmed", "refuted", "conditional", "inconclusive", "ill-posed"]
Quantifier = Literal["every", "some"]
EffectClaim = Literal["effect", "no effect"]

DECISIONS: tuple[Decision, ...] = ("shown", "refuted", "tie")
VERDICTS: tuple[Verdict, ...] = ("confirmed", "refuted", "conditional", "inconclusive", "ill-posed")

#: A cell's decision once the claim is replaced by its negation.
MIRROR_DECISION: dict[str, Decision] = {"shown": "refuted", "refuted": "shown", "tie": "tie"}
#: A verdict once the claim is replaced by its negation.
MIRROR_VERDICT: dict[str, Verdict] = {
    "confirmed": "refuted",
    "refuted": "confirmed",
    "conditional": "conditional",
    "inconclusive": "inconclusive",
    "ill-posed": "ill-posed",
}

_SIDES = ("above", "below", "tie")


def _check_side(side: str, name: str, tie: bool = True) -> None:
    allowed = _SIDES if tie else _SIDES[:2]
    if side not in allowed:
        raise ValueError(f"{name}: expected one of {', '.join(allowed)} but got {side!r}")


def decision_from_side(side: str, claim_side: str) -> Decision:
    """A cell decided by one interval: ``side`` is where it lies ("above", "below" the
    boundary, or "tie" if it holds it) and ``claim_side`` where the claim puts it."""
    _check_side(side, "side")
    _check_side(claim_side, "claim_side", tie=False)
    if side == "tie":
        return "tie"
    return "shown" if side == claim_side else "refuted"


def negated_quantifier(quantifier: Quantifier) -> Quantifier:
    """The quantifier of the negated claim: not (every sub-test on a side) = some on the other."""
    return "some" if quantifier == "every" else "every"


def decision_from_subtests(
    raw: Sequence[str] | np.ndarray,
    corrected: Sequence[str] | np.ndarray,
    claim_side: str,
    quantifier: Quantifier = "every",
) -> Decision:
    """A cell whose claim quantifies over sub-tests (trials, levels, steps, gauges).

    Parameters
    ----------
    raw : sequence of sides
        Each sub-test's side at the raw level (:data:`~selfcal.audit._intervals.CONFIDENCE`).
    corrected : sequence of sides
        The same after the multiplicity correction across the cell's sub-tests (Holm or
        Bonferroni); a correction only turns a side into a tie. For exact sub-tests (a trial's
        ordering), pass ``raw`` again.
    claim_side : {"above", "below"}
    quantifier : {"every", "some"}
        "every": shown when every raw side is the claim's (an intersection of tests needs no
        correction), refuted when some corrected side is the other. "some" (the negation of
        "every" on the other side): shown when some corrected side is the claim's, refuted
        when every raw side is the other.
    """
    _check_side(claim_side, "claim_side", tie=False)
    r = np.asarray(raw, dtype=object)
    c = np.asarray(corrected, dtype=object)
    if r.shape != c.shape or r.ndim != 1 or r.size == 0:
        raise ValueError(
            f"raw, corrected: expected two non-empty sequences of one length but got"
            f" {r.shape}, {c.shape}"
        )
    for side in set(r.tolist()) | set(c.tolist()):
        _check_side(side, "raw, corrected")
    if np.any((c != r) & (c != "tie")):
        raise ValueError("corrected: expected each side equal to the raw one or a tie")
    other = MIRROR_SIDE[claim_side]
    if quantifier == "every":
        if np.all(r == claim_side):
            return "shown"
        return "refuted" if np.any(c == other) else "tie"
    if quantifier == "some":
        if np.any(c == claim_side):
            return "shown"
        return "refuted" if np.all(r == other) else "tie"
    raise ValueError(f"quantifier: expected 'every' or 'some' but got {quantifier!r}")


def decision_every_trial(claim_count: int, other_count: int, trials: int) -> Decision:
    """"In every trial", from exact per-trial orderings: the "every" test of
    :func:`decision_from_subtests` on counts (``claim_count`` trials on the claim's side,
    ``other_count`` on the other, the rest equal)."""
    if not 0 <= claim_count <= trials or not 0 <= other_count <= trials - claim_count:
        raise ValueError(
            f"claim_count, other_count, trials: expected counts of one set of trials but got"
            f" {claim_count}, {other_count}, {trials}"
        )
    if trials == 0:
        raise ValueError("trials: expected at least one trial but got 0")
    if claim_count == trials:
        return "shown"
    return "refuted" if other_count > 0 else "tie"


def decision_from_effect(
    low: float, high: float, margin: float, claim: EffectClaim = "effect"
) -> Decision:
    """A cell whose claim is an effect (or no effect) of a stated size.

    ``(low, high)`` is the interval of a signed effect (a log ratio, a relative change) whose
    equivalence region is ``(-margin, margin)``. "effect" is shown when the interval lies wholly
    outside ``[-margin, margin]`` and refuted when it lies wholly inside (the two one-sided
    tests of equivalence, TOST); "no effect" the other way round; an interval that reaches
    across ``+-margin`` (or an undefined one) is a tie.
    """
    if not margin > 0:
        raise ValueError(f"margin: expected a positive margin but got {margin!r}")
    if claim not in ("effect", "no effect"):
        raise ValueError(f"claim: expected 'effect' or 'no effect' but got {claim!r}")
    outside = bool(low > margin or high < -margin)
    inside = bool(-margin < low and high < margin)
    shown, refuted = (outside, inside) if claim == "effect" else (inside, outside)
    return "shown" if shown else ("refuted" if refuted else "tie")


def decision_exact(holds: bool) -> Decision:
    """A cell decided by exact or certified arithmetic (a rank, a symbolic identity): no tie."""
    return "shown" if holds else "refuted"


def sides_of_differences(differences: np.ndarray) -> np.ndarray:
    """Per-trial sides of exact differences ``b - a``: "above" (b larger), "below", "tie"
    (equal, or undefined)."""
    d = np.asarray(differences, dtype=float)
    return np.where(d > 0, "above", np.where(d < 0, "below", "tie"))


def tally(decisions: Iterable[str]) -> dict[str, int]:
    """The count of each decision: ``{"shown": .., "refuted": .., "tie": ..}``."""
    out: dict[str, int] = {d: 0 for d in DECISIONS}
    for d in decisions:
        if d not in out:
            raise ValueError(f"decision: expected one of {', '.join(DECISIONS)} but got {d!r}")
        out[d] += 1
    return out


def verdict_from_tally(counts: Mapping[str, int], split_by_gauge: bool = False) -> Verdict:
    """:data:`VERDICT_TABLE` on the counts of a claim's meaningful cells' decisions."""
    shown, refuted, tie = (int(counts.get(d, 0)) for d in DECISIONS)
    if min(shown, refuted, tie) < 0:
        raise ValueError(f"counts: expected non-negative counts but got {dict(counts)}")
    if shown + refuted + tie == 0 or split_by_gauge:
        return "ill-posed"
    if shown and not refuted and not tie:
        return "confirmed"
    if refuted and not shown and not tie:
        return "refuted"
    if shown and refuted:
        return "conditional"
    return "inconclusive"


def verdict_from_decisions(decisions: Iterable[str], split_by_gauge: bool = False) -> Verdict:
    """A claim's verdict from its meaningful cells' decisions (:data:`VERDICT_TABLE`).

    ``split_by_gauge``: cells that differ only by a change of gauge (the same geometry: the unit
    of translation, the projective frame) decide the claim both ways, so its answer is not a
    property of the geometry (C14).
    """
    return verdict_from_tally(tally(decisions), split_by_gauge)


#: The verdict of a claim from its meaningful cells (each row pinned by a test).
VERDICT_TABLE: tuple[tuple[str, str], ...] = (
    ("no meaningful cell, or cells differing by a change of gauge alone decide both ways", "ill-posed"),
    ("every cell shown", "confirmed"),
    ("every cell refuted", "refuted"),
    ("some cells shown and some refuted (ties or not)", "conditional"),
    ("shown in some cells, ties in the others", "inconclusive"),
    ("refuted in some cells, ties in the others", "inconclusive"),
    ("every cell a tie", "inconclusive"),
)

#: How one cell is decided: (test, shown, refuted, tie).
CELL_TESTS: tuple[tuple[str, str, str, str], ...] = (
    (
        "side of a share (Wilson) or of a difference (paired bootstrap)",
        "the interval lies wholly on the claim's side of 1/2 (of 0)",
        "it lies wholly on the other side",
        "it holds 1/2 (0)",
    ),
    (
        "every sub-test (trial, level, step, gauge)",
        "every sub-test on the claim's side at the raw level (an intersection needs no correction)",
        "some sub-test on the other side after the correction across the cell's sub-tests",
        "otherwise",
    ),
    (
        "an effect against a stated margin m (TOST)",
        "'effect': the interval wholly outside [-m, m]; 'no effect': wholly inside (-m, m)",
        "the other of the two",
        "the interval reaches across -m or m",
    ),
    (
        "exact or certified arithmetic",
        "the exact fact holds",
        "it fails",
        "none",
    ),
)


#: The cell tests a rule can use, by name: "side" (:func:`decision_from_side`), "every"
#: (:func:`decision_from_subtests`, :func:`decision_every_trial`), "effect"
#: (:func:`decision_from_effect`), "exact" (:func:`decision_exact`).
TESTS = ("side", "every", "effect", "exact")


@dataclass(frozen=True)
class Rule:
    """How one claim's cells are formed and decided (printed in the report): the cells, the
    test in words, the cell tests it uses (:data:`TESTS`) and whether a change of gauge alone
    can make it ill-posed."""

    cells: str
    test: str
    tests: tuple[str, ...] = ()
    gauge_split: bool = False


#: Every claim's and finding's cells and cell test, in report order. The numbers of a rule are
#: ``str.format`` fields filled in from the run's statistics (``claims.json``): ``material_change``
#: (C6, C10), ``dependence_factor`` (C7), ``close_levels`` and ``far_level`` (C9),
#: ``min_converged`` (B2).
RULES: dict[str, Rule] = {
    "C1": Rule(
        "(setting, kind), exact scales",
        "every trial: cond(B) > cond(A) in every trial shows it, a trial with cond(B) < cond(A)"
        " refutes it",
        tests=("every",),
    ),
    "C2": Rule(
        "(setting, noise law, kind)",
        "every level: the paired bootstrap intervals of the mean and spread differences B - A"
        " above 0 at every level; A larger at a level after Holm across the cell's levels refutes",
        tests=("every",),
    ),
    "C3": Rule("(setting, kind) for each image count of the claim, exact scales", "as C1", tests=("every",)),
    "C4": Rule("(setting, noise law, kind) for each image count of the claim", "as C2", tests=("every",)),
    "C5": Rule(
        "(setting, method, kind)",
        "every step: the paired bootstrap intervals of each fall med(n) / med(n + 1) and of the"
        " first fall over each later one above 1; one below 1 at the cell's Bonferroni level refutes",
        tests=("every",),
    ),
    "C6": Rule(
        "(method, kind)",
        "effect against the margin {material_change}: the median over trials of the largest"
        " relative change of cond over the translation scales; Kruppa 'no effect', the quadric"
        " 'effect'",
        tests=("effect",),
    ),
    "C7": Rule(
        "(method, kind)",
        "effect against the factor {dependence_factor}: the paired ratio of the medians at the"
        " sweep's end points (its first and last angle not at rounding level), fixed before the data",
        tests=("effect",),
    ),
    "C8": Rule(
        "(scale noise, method, kind)",
        "every trial: the normalised rows give the lower cond in every trial",
        tests=("every",),
    ),
    "C9": Rule(
        "(noise law, closeness threshold tau)",
        "every (method, level): the median worst error (a failure the largest) below tau at the"
        " 'close' levels {close_levels}, above tau at the 'far' level {far_level}; one on the"
        " other side at the Bonferroni level refutes",
        tests=("every",),
    ),
    "C10": Rule(
        "(frame, kind), the quadric",
        "no effect against the margin {material_change}: the median relative change of cond(B)"
        " against the paper's frame",
        tests=("effect",),
    ),
    "C11": Rule("one exact cell", "exact ranks of the constraints", tests=("exact",)),
    "C12": Rule("one exact cell", "the scales against their rounding bound, and the proof", tests=("exact",)),
    "C13": Rule("one exact cell", "the rank gap and the projection residual", tests=("exact",)),
    "C14": Rule(
        "(kind, gauge setting) at exact scales, and the linear calibration at C9's 'far' level",
        "side: Kruppa's cond lower in most trials (Wilson), Kruppa's median error lower (paired"
        " bootstrap); ill-posed where the gauge alone decides a kind both ways",
        tests=("side",),
        gauge_split=True,
    ),
    "B1": Rule(
        "(rig, method, kind)",
        "side of the stratified rank correlation of cond and error (geometries resampled) against 0",
        tests=("side",),
    ),
    "B2": Rule(
        "(rig, coordinates, noise level) where both refinements converged in at least"
        " {min_converged} of the trials",
        "side of the paired median difference of the refined errors (a failure the largest)",
        tests=("side",),
    ),
    "B3": Rule(
        "(kind, scales)",
        "every gauge: both measures invariant shows it; a gauge that moves the share"
        " cond(B) > cond(A) (two options' Wilson intervals disjoint at the Bonferroni level) refutes",
        tests=("every",),
    ),
    "B4": Rule("one exact cell", "agreement within the stated tolerance in every trial", tests=("exact",)),
    "B5": Rule(
        "(rig, method, noise level)",
        "side of the paired median difference, pixels minus normalised (a failure the largest)",
        tests=("side",),
    ),
    "B6": Rule("one exact cell", "exact ranks over the motion families", tests=("exact",)),
    "B7": Rule(
        "rig",
        "every geometry: the paired bootstrap interval of the observed RMS difference (a failure"
        " the largest error) on the side the prediction names; the other side at the rig's"
        " Bonferroni level refutes",
        tests=("every",),
    ),
    "R1": Rule(
        "(capture, priors, start) of each bundle adjustment that returned K with a std",
        "exact: |error| of fx and fy within k predicted std shows it, outside refutes",
        tests=("exact",),
    ),
    "R2": Rule(
        "(capture, priors, route, linear or bundle)",
        "exact: fx and fy within the stated share of the ground truth shows it; outside, or a"
        " refusal, refutes",
        tests=("exact",),
    ),
    "R3": Rule(
        "(capture, priors, route, linear or bundle) whose status is ok",
        "exact: fx and fy within the stated share of the ground truth shows it, outside refutes",
        tests=("exact",),
    ),
    "R4": Rule(
        "(capture, priors, linear or bundle, dual quadric)",
        "exact comparison of the larger relative error of fx and fy (a refusal the worst): Kruppa"
        " lower shows it, the quadric lower refutes, equal (both refused) is a tie",
        tests=("side",),
    ),
}
