"""Judges of the absolute-dual-quadric statements of the paper's text against the proofs.

Section 2.2 (rank 3, the canonical ``I~``, the projection ``C = P Omega* P^T``, eq. (3) and (4),
the five constraints, the 10-vector ``y``), the cameras of section 3.3 (``H``, ``a``, ``d``,
``s'``, footnote 2) and the appendix's stack of ``B``: each is judged by one ``_judge_*``
function against the symbolic proofs and exact counts of :mod:`symbolic.appendix_proofs`.
:data:`QUADRIC_JUDGES` maps the text item keys to them.
"""

from __future__ import annotations

import sympy as sp

from symbolic.appendix import (
    TextItem,
    Transcription,
)
from symbolic.appendix_compare import (
    _unknown_name,
)
from symbolic.appendix_proofs import (
    _rank,
    counts_at_rational_points,
    paper_setting,
    quadric_proof,
    quadric_scale_holds,
)
from symbolic.appendix_text_verdict import (
    TextVerdict,
    _fmt,
    _fraction_value,
    _int_value,
    _Judge,
    _judge_index_def,
    _judged,
    _ok,
    _one,
    _yes,
)
from symbolic.derivation import (
    VECH4_INDEX,
    symbols_Omega,
    vech4,
)

__all__ = ["QUADRIC_JUDGES"]


def _judge_rank3(item: TextItem, t: Transcription) -> TextVerdict:
    q = quadric_proof()
    rank, size = _int_value(item, "rank"), _int_value(item, "size")
    return _judged(
        item,
        rank == q.omega_rank and size == q.omega_size,
        "definition",
        f"Omega* = H^-1 diag(1,1,1,0) H^-T is {q.omega_size}x{q.omega_size} of rank {q.omega_rank}",
        "",
        f"rank of Omega* over Q(K, a, d): {q.omega_rank}",
    )


def _judge_tilde(item: TextItem, t: Transcription) -> TextVerdict:
    q = quadric_proof()
    c = counts_at_rational_points()
    corner = _int_value(item, "corner")
    stated = _int_value(t.item("rank3"), "rank")
    printed = sp.diag(1, 1, 1, corner)
    printed_rank = _rank(printed)
    correct = sp.diag(*([1] * q.omega_rank + [0] * (q.omega_size - q.omega_rank)))
    diagonal = ", ".join(str(correct[i, i]) for i in range(correct.rows))
    return _judged(
        item,
        printed_rank == stated and printed == correct,
        "definition",
        f"I~ = diag({diagonal}) (rank {_rank(correct)})",
        f"the printed I~ has rank {printed_rank}, the text states rank {stated} "
        f"(sec. {t.item('rank3').place.section}, line {t.item('rank3').place.line})",
        f"with the printed I~, P_k Omega* P_k^T = K K^T + e'_k e'_k^T: "
        f"{_yes(q.printed_tilde_adds_ee)}; rank [vech C, vech(P Omega* P^T)] = "
        f"{_fmt(c.printed_tilde_scale_rank)} at {c.points} rational points, so eq. (3) has no "
        "scale s' for k >= 2",
        f"with the correct I~: P_k Omega* P_k^T = K K^T: {_yes(q.projection_is_C)}",
    )


def _judge_projection(item: TextItem, t: Transcription) -> TextVerdict:
    q = quadric_proof()
    return _judged(
        item,
        q.projection_is_C and q.upper_left_is_C,
        "definition",
        "P_k Omega* P_k^T = K K^T for every camera (and P_1 = [I | 0])",
        "",
        f"P_k Omega* P_k^T = K K^T: {_yes(q.projection_is_C)}",
        f"upper-left 3x3 of Omega* = K K^T: {_yes(q.upper_left_is_C)}",
    )


def _judge_eq3(item: TextItem, t: Transcription) -> TextVerdict:
    q = quadric_proof()
    return _judged(
        item,
        q.projection_is_C,
        "definition",
        "C = s' P_k Omega* P_k^T (s' = 1 for the section-3.3 cameras)",
        "",
        f"C = 1 * P_k Omega* P_k^T: {_yes(q.projection_is_C)}",
    )


def _judge_five(item: TextItem, t: Transcription) -> TextVerdict:
    c = counts_at_rational_points()
    count = _int_value(item, "count")
    return _judged(
        item,
        _one(c.camera_eliminated) == count,
        "definition",
        f"{_fmt(c.camera_eliminated)} independent quadratic constraints per camera (s' eliminated)",
        "",
        f"rank of one block L - s'R(P) at s' = 1: {_fmt(c.camera_known_scale)}",
        f"rank of the Jacobian of the cross-multiplied ratios at the true Omega*: "
        f"{_fmt(c.camera_eliminated)}",
    )


def _judge_y10(item: TextItem, t: Transcription) -> TextVerdict:
    dim = _int_value(item, "dim")
    return _judged(
        item,
        dim == len(VECH4_INDEX),
        "definition",
        f"y = vech(Omega*) has {len(VECH4_INDEX)} entries",
        "",
        f"y = ({', '.join(_unknown_name(v) for v in vech4(symbols_Omega()))})",
    )


def _judge_eq4(item: TextItem, t: Transcription) -> TextVerdict:
    c = counts_at_rational_points()
    return _judged(
        item,
        c.quadric_null,
        "definition",
        "B(1) vech(Omega*) = 0",
        "",
        f"(L - R(P_k)) vech(Omega*) = 0 exactly at {c.points} rational points: "
        f"{_yes(c.quadric_null)}",
    )


def _judge_d(item: TextItem, t: Transcription) -> TextVerdict:
    q = quadric_proof()
    d = paper_setting(t)[2]
    return _judged(
        item,
        d != 0,
        "definition",
        f"d = {d} != 0, so H is invertible",
        "",
        f"det H = d / det K: {_yes(q.det_H_is_d_over_det_K)}",
    )


def _judge_H(item: TextItem, t: Transcription) -> TextVerdict:
    q = quadric_proof()
    return _judged(
        item,
        q.first_camera,
        "definition",
        "H = [[K^-1, 0], [a^T, d]], invertible iff d != 0; P_1 = K [I | 0] H = [I | 0]",
        "",
        f"K [I | 0] H = [I | 0]: {_yes(q.first_camera)}",
        f"det H = d / det K: {_yes(q.det_H_is_d_over_det_K)}",
    )


_PLANES = {"a": "(a^T, 1)^T", "(a, d)": "(a^T, d)^T"}


def _judge_a_plane(item: TextItem, t: Transcription) -> TextVerdict:
    q = quadric_proof()
    plane = item.value("plane")
    if plane not in _PLANES:
        raise ValueError(
            f"text item {item.key!r}: expected a plane in {sorted(_PLANES)} but got {plane!r}"
        )
    holds = q.plane_at_infinity_null if plane == "(a, d)" else q.a_with_one_null
    return _judged(
        item,
        holds,
        "definition",
        "the plane at infinity in the projective frame is H^T (0, 0, 0, 1)^T = (a^T, d)^T, the "
        "null vector of Omega*; the 3-vector a gives it only when d = 1 (in general a / d)",
        f"a has three numbers; read as a plane of P^3 it is {_PLANES[plane]}, which Omega* "
        f"annihilates only when d = 1 (the paper's d = {paper_setting(t)[2]})",
        f"H^T (0,0,0,1)^T = (a^T, d)^T: {_yes(q.plane_at_infinity_from_H)}",
        f"Omega* (a^T, d)^T = 0: {_yes(q.plane_at_infinity_null)}",
        f"Omega* (a^T, 1)^T = 0 identically: {'yes' if q.a_with_one_null else 'no'}",
    )


def _judge_s_prime(item: TextItem, t: Transcription) -> TextVerdict:
    value = _fraction_value(item, "s_prime")
    return _judged(
        item,
        quadric_scale_holds(value),
        "definition",
        "s' = 1",
        "",
        f"C = {value} * P_k Omega* P_k^T identically: {_yes(quadric_scale_holds(value))}",
    )


def _judge_any(item: TextItem, t: Transcription) -> TextVerdict:
    q = quadric_proof()
    return _ok(
        item,
        "any a, and any d != 0 (H is singular at d = 0)",
        "the identities hold for symbolic a, d; whether the condition numbers depend on "
        "a and d is a numerical claim (C10), judged by the audit",
        f"det H = d / det K: {_yes(q.det_H_is_d_over_det_K)}",
        f"s' = 1 for symbolic a, d: {_yes(q.projection_is_C)}",
    )


def _judge_b_stack(item: TextItem, t: Transcription) -> TextVerdict:
    c = counts_at_rational_points()
    return _judged(
        item,
        c.quadric_null,
        "definition",
        "B(s') = [L - s'_k R(P_k)]_k, each block eq. (3) of one camera",
        "block 1 is zero: P_1 = K [I | 0] H = [I | 0] and s'_1 = 1, so only k = 2..n carry "
        f"equations (P_1 = [I | 0] and L - R(P_1) = 0: {_yes(c.first_quadric_block_zero)})",
        f"(L - R(P_k)) vech(Omega*) = 0: {_yes(c.quadric_null)}",
    )


#: The judge of each absolute-dual-quadric text item, by its key.
QUADRIC_JUDGES: dict[str, _Judge] = {
    "rank3": _judge_rank3,
    "I-tilde": _judge_tilde,
    "projection": _judge_projection,
    "eq3": _judge_eq3,
    "five-constraints": _judge_five,
    "y-10": _judge_y10,
    "eq4": _judge_eq4,
    "H-formula": _judge_H,
    "a-plane": _judge_a_plane,
    "d-value": _judge_d,
    "s-prime": _judge_s_prime,
    "a-d-any": _judge_any,
    "B-stack": _judge_b_stack,
    "P-k-def": _judge_index_def("P", "quadric.R"),
}
