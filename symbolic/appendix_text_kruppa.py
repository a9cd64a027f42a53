"""Judges of the Kruppa statements of the paper's text against the proofs.

Section 2.1 (eq. (1) and (2), ``[e']_x``, ``C = K K^T`` and its name, the ratios and the counts of
section 2.1.1, the order of ``x``, the system ``A(s) x = 0``), the two-view setting of section 3.3
(``K``, ``F``, ``e'``, ``s``) and the appendix's stack of ``A`` and its ``e'_k``: each is judged
by one ``_judge_*`` function against the symbolic proofs and exact counts of
:mod:`symbolic.appendix_proofs`. :data:`KRUPPA_JUDGES` maps the text item keys to them.
"""

from __future__ import annotations

import re

from symbolic.appendix import (
    TextItem,
    Transcription,
)
from symbolic.appendix_compare import (
    _unknown_name,
)
from symbolic.appendix_proofs import (
    counts_at_rational_points,
    kruppa_proof,
    kruppa_scale_holds,
    paper_setting,
    quadric_proof,
)
from symbolic.appendix_text_verdict import (
    TextVerdict,
    _fmt,
    _int_value,
    _Judge,
    _judge_index_def,
    _judged,
    _ok,
    _one,
    _yes,
)
from symbolic.derivation import (
    VECH3_INDEX,
    symbols_C,
    vech3,
)

__all__ = ["KRUPPA_JUDGES"]


def _scale_exponent() -> int:
    holds = [m for m, ok in kruppa_proof().scale_exponents if ok]
    if len(holds) != 1:
        raise AssertionError(f"eq. (1) holds for the exponents {holds}")
    return holds[0]


def _kruppa_evidence() -> tuple[str, ...]:
    p = kruppa_proof()
    m = _scale_exponent()
    return (
        f"K adj(K) = det(K) I: {_yes(p.adjugate)}; Cayley N N^T = (1+|q|^2)^2 I: "
        f"{_yes(p.rotation_orthogonal)}; det N = (1+|q|^2)^3: {_yes(p.rotation_proper)}",
        "F C F^T = det(K)^-m [e']_x C [e']_x^T holds identically for m in "
        + str([mm for mm, ok in p.scale_exponents if ok])
        + " and fails for m in "
        + str([mm for mm, ok in p.scale_exponents if not ok]),
        f"so s = 1/det(K)^{m}",
    )


def _judge_eq1(item: TextItem, t: Transcription) -> TextVerdict:
    m = _scale_exponent()
    return _ok(
        item,
        f"F C F^T = s [e']_x C [e']_x^T with s = 1/det(K)^{m} (section 3.3 F, e')",
        "proved as a polynomial identity in generic K, Cayley R, T",
        *_kruppa_evidence(),
    )


def _judge_cross(item: TextItem, t: Transcription) -> TextVerdict:
    p = kruppa_proof()
    return _judged(
        item,
        p.cross_antisymmetric and p.cross_product,
        "definition",
        "[e']_x = [[0, -e'_3, e'_2], [e'_3, 0, -e'_1], [-e'_2, e'_1, 0]]",
        "",
        f"[e]_x + [e]_x^T = 0: {_yes(p.cross_antisymmetric)}",
        f"[e]_x v = e x v: {_yes(p.cross_product)}",
    )


_REFERENTS = {
    "IAC": "the image of the absolute conic, omega = (K K^T)^-1, with K^T omega K = I",
    "DIAC": "the dual image of the absolute conic, omega* = K K^T = P Omega* P^T",
}


def _judge_c_name(item: TextItem, t: Transcription) -> TextVerdict:
    q = quadric_proof()
    name = item.value("name")
    if name not in _REFERENTS:
        raise ValueError(
            f"text item {item.key!r}: expected a name in {sorted(_REFERENTS)} but got {name!r}"
        )
    # C = K K^T is the projection of the dual quadric; it is the IAC only if C = C^-1.
    is_iac = q.c_is_own_inverse
    holds = name == "DIAC" or (name == "IAC" and is_iac)
    return _judged(
        item,
        holds,
        "terminology",
        "C = K K^T is the DIAC, " + _REFERENTS["DIAC"] + "; the IAC is " + _REFERENTS["IAC"],
        f"the printed name {name} means {_REFERENTS[name]}",
        f"P_k Omega* P_k^T = K K^T (C is the image of the dual quadric): {_yes(q.projection_is_C)}",
        f"K^T C^-1 K = I (C^-1 is the IAC): {_yes(q.iac_pullback)}",
        f"C = C^-1 identically: {'yes' if q.c_is_own_inverse else 'no'}",
    )


def _judge_ratios(item: TextItem, t: Transcription) -> TextVerdict:
    c = counts_at_rational_points()
    return _judged(
        item,
        c.kruppa_null,
        "definition",
        "(L x)_i / (R x)_i equal for all six rows i (cross-multiplied: the 2x2 minors of "
        "[L x, R x] vanish)",
        "",
        f"(L - sR) vech(K K^T) = 0 exactly at {c.points} rational points: {_yes(c.kruppa_null)}",
    )


def _judge_two(item: TextItem, t: Transcription) -> TextVerdict:
    c = counts_at_rational_points()
    p = kruppa_proof()
    count, unknowns = _int_value(item, "count"), _int_value(item, "unknowns")
    got = max(c.pair_eliminated)
    holds = got <= count and unknowns == c.unknowns_kruppa
    return _judged(
        item,
        holds,
        "definition",
        f"{_fmt(c.pair_eliminated)} independent constraints per fundamental matrix on the "
        f"{c.unknowns_kruppa} unknowns of C up to scale",
        "",
        f"rank of one block L - sR at the true s: {_fmt(c.pair_known_scale)} (exact, "
        f"{c.points} rational points); symbolic bound: W(e') L(F) = 0 for every F with "
        f"e'^T F = 0 ({_yes(p.annihilates_L)}), W(e') R(e') = 0 ({_yes(p.annihilates_R)}), "
        f"rank W = {p.annihilator_rank}, so rank <= {len(VECH3_INDEX) - p.annihilator_rank}",
        f"rank of the Jacobian of the cross-multiplied ratios at the true C: {_fmt(c.pair_eliminated)}",
    )


def _min_images(per_pair: int, unknowns: int) -> int:
    n = 2
    while n * (n - 1) // 2 * per_pair < unknowns:
        n += 1
    return n


def _judge_three(item: TextItem, t: Transcription) -> TextVerdict:
    c = counts_at_rational_points()
    images = _int_value(item, "images")
    per_pair = _one(c.pair_eliminated)
    if per_pair is None:
        raise AssertionError(f"the per-pair count varies over the points: {c.pair_eliminated}")
    n_min = _min_images(per_pair, c.unknowns_kruppa)
    return _judged(
        item,
        images == n_min,
        "definition",
        f"at least {n_min} images ({per_pair} constraints per F, {c.unknowns_kruppa} unknowns, "
        "all pairs used)",
        f"with the appendix's pairs (1, k) only, three images give {_fmt(c.three_first_pairs)} "
        f"independent constraints (< {c.unknowns_kruppa}); all three pairs give "
        f"{_fmt(c.three_all_pairs)}",
        f"eliminated-scale rank, pairs (1,2), (1,3): {_fmt(c.three_first_pairs)}",
        f"eliminated-scale rank, pairs (1,2), (1,3), (2,3): {_fmt(c.three_all_pairs)}",
    )


def _judge_eq2(item: TextItem, t: Transcription) -> TextVerdict:
    m = _scale_exponent()
    return _ok(
        item,
        f"F_k C F_k^T = s_k [e'_k]_x C [e'_k]_x^T, s_k = 1/det(K)^{m} for every pair",
        "the x subscript of the second [e'_k] is lost in the transcription (like the "
        "epipole indices) and is not judged",
        *_kruppa_evidence(),
    )


def _judge_x_order(item: TextItem, t: Transcription) -> TextVerdict:
    grid = [int(v) for v in re.findall(r"c_([0-9]+)", item.value("C"))]
    order = [int(v) for v in re.findall(r"c_([0-9]+)", item.value("x"))]
    if len(grid) != 9:
        raise ValueError(f"text item {item.key!r}: expected 9 entries of C but got {len(grid)}")
    G = [grid[0:3], grid[3:6], grid[6:9]]
    symmetric = all(G[i][j] == G[j][i] for i in range(3) for j in range(3))
    vech_order = [G[i][j] for i, j in VECH3_INDEX]
    holds = symmetric and vech_order == order == sorted(set(order))
    names = ", ".join(
        f"c_{k} = {_unknown_name(c)}" for k, c in zip(order, vech3(symbols_C()), strict=False)
    )
    return _judged(
        item,
        holds,
        "definition",
        "x = vech(C) = (c11, c12, c13, c22, c23, c33)",
        f"the paper's {names}",
        f"printed C symmetric: {'yes' if symmetric else 'no'}",
        f"vech order of the printed C: {vech_order}; printed x: {order}",
    )


def _judge_a_system(item: TextItem, t: Transcription) -> TextVerdict:
    c = counts_at_rational_points()
    return _judged(
        item,
        c.kruppa_null,
        "definition",
        "A(s) vech(K K^T) = 0 at the true scales",
        "",
        f"(L - sR) vech(K K^T) = 0 exactly at {c.points} rational points: {_yes(c.kruppa_null)}",
    )


def _judge_K(item: TextItem, t: Transcription) -> TextVerdict:
    K = paper_setting(t)[0]
    upper = all(K[i, j] == 0 for i in range(3) for j in range(i))
    det = K.det()
    return _judged(
        item,
        upper and det != 0 and K[2, 2] == 1,
        "definition",
        "an upper-triangular K with K33 = 1, invertible",
        "",
        f"upper triangular: {'yes' if upper else 'no'}; det K = {det}",
    )


def _judge_F(item: TextItem, t: Transcription) -> TextVerdict:
    p = kruppa_proof()
    return _judged(
        item,
        p.epipolar_constraint,
        "definition",
        "F = K^-T [T]_x R K^-1 with x_k^T F x_1 = 0 (camera k = K [R | T])",
        "",
        f"x_k^T F x_1 = 0 for a generic point: {_yes(p.epipolar_constraint)}",
    )


def _judge_e(item: TextItem, t: Transcription) -> TextVerdict:
    p = kruppa_proof()
    return _judged(
        item,
        p.epipole_left_null,
        "definition",
        "e' = K T, the image of camera 1's centre in image k, with F^T e' = 0",
        "",
        f"F^T e' = 0: {_yes(p.epipole_left_null)}",
    )


def _judge_s(item: TextItem, t: Transcription) -> TextVerdict:
    exponent = _int_value(item, "exponent")
    holds = 0 <= exponent <= 4 and kruppa_scale_holds(exponent)
    return _judged(
        item, holds, "definition", f"s = 1/det(K)^{_scale_exponent()}", "", *_kruppa_evidence()
    )


def _judge_a_stack(item: TextItem, t: Transcription) -> TextVerdict:
    c = counts_at_rational_points()
    return _judged(
        item,
        c.kruppa_null,
        "definition",
        "A(s) = [L(F_k) - s_k R(e'_k)]_k, each block eq. (1) of one pair",
        "",
        f"(L - sR) vech(K K^T) = 0 at the true s: {_yes(c.kruppa_null)}",
    )


def _judge_e_k(item: TextItem, t: Transcription) -> TextVerdict:
    p = kruppa_proof()
    first = _int_value(t.item("A-stack"), "first_block")
    return _judged(
        item,
        first != 1,
        "definition",
        "block k pairs image 1 with image k for k = 2..n, so n images give n-1 Kruppa blocks "
        "(or, with blocks 1..n, the images are numbered 1..n+1)",
        f"A's blocks start at k = {first} (line {t.item('A-stack').place.line}); for k = 1 the "
        "pair is image 1 with itself",
        f"pair (1, 1): T = 0, F_1 = K^-T [0]_x K^-1 = 0 and e'_1 = 0, a zero block: "
        f"{_yes(p.pair_with_itself_zero)}",
    )


#: The judge of each Kruppa text item, by its key.
KRUPPA_JUDGES: dict[str, _Judge] = {
    "eq1": _judge_eq1,
    "cross-matrix": _judge_cross,
    "C-name": _judge_c_name,
    "ratios": _judge_ratios,
    "two-constraints": _judge_two,
    "three-images": _judge_three,
    "eq2": _judge_eq2,
    "x-order": _judge_x_order,
    "A-system": _judge_a_system,
    "K-value": _judge_K,
    "F-formula": _judge_F,
    "e-formula": _judge_e,
    "s-value": _judge_s,
    "A-stack": _judge_a_stack,
    "F-k-def": _judge_index_def("F", "kruppa.L"),
    "e-k-def": _judge_e_k,
}
