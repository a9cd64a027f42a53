"""The algebra of the two methods: claims C11 (section 2.1.1), C12 (section 3.3), C13 (section 2.2).

C11: one fundamental matrix gives two independent constraints on C (rank of the Jacobian with
the scale eliminated). C12: s = 1/det(K)^2 and s' = 1 for the paper's F, e' and H. C13: the
absolute dual quadric is rank 3 and projects to C = K K^T (equation 3).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

import selfcal as sc
from selfcal._validation import EPS
from selfcal.audit._config import AuditConfig
from selfcal.audit._decisions import decision_exact, tally, verdict_from_decisions
from selfcal.audit._finding import Finding, fmt_g

__all__ = ["claim_C11", "claim_C12", "claim_C13", "RANK_GAP", "SCALE_FACTOR", "PRODUCT_TOL"]


#: Rank decisions from an SVD gap: sigma_r / sigma_(r+1) above this separates signal from
#: rounding (the data here are exact, so rounding sits near eps * sigma_1 * conditioning).
RANK_GAP = 1e6


# ---------------------------------------------------------------------- constraint counts
def _numeric_rank(M: NDArray[np.float64]) -> tuple[int, float]:
    """Rank from the largest SVD gap above :data:`RANK_GAP`, and that gap."""
    sv = np.linalg.svd(M, compute_uv=False)
    if sv[0] == 0:
        return 0, float("inf")
    sv = sv / sv[0]
    if sv.size == 1:
        return 1, float("inf")
    gaps = sv[:-1] / np.maximum(sv[1:], np.finfo(float).tiny)
    k = int(np.argmax(gaps))
    if gaps[k] < RANK_GAP:
        return len(sv), float(gaps[k])
    return k + 1, float(gaps[k])


def _constraints_on_C(sim: sc.Simulation, trial: int, pair_index: list[int]) -> tuple[int, float]:
    """Independent constraints on C from the pairs, with their scales unknown.

    The Jacobian of (x, s_1..s_m) -> (L_k - s_k R_k) x at the true point is
    [A(s) | -R_k x in block column k]; the constraints on C are rank(J) - rank(J_s). Columns
    are taken with respect to relative changes (J diag(x, s)), and rows normalised, so that
    c11 ~ 1e6 and s ~ 1e-13 do not masquerade as rank.
    """
    x = sc.vech(sim.C)
    m = len(pair_index)
    A = np.zeros((6 * m, 6))
    Js = np.zeros((6 * m, m))
    for j, k in enumerate(pair_index):
        L, R = sc.kruppa_blocks(sim.F[trial, k], sim.e[trial, k])
        s = sim.s[trial, k]
        A[6 * j : 6 * j + 6] = (L - s * R) * x
        Js[6 * j : 6 * j + 6, j] = -(R @ x) * s
    J = np.hstack([A, Js])
    J = J / np.linalg.norm(J, axis=1, keepdims=True)
    rank_J, gap = _numeric_rank(J)
    rank_s, _ = _numeric_rank(Js / np.linalg.norm(Js, axis=1, keepdims=True))
    return rank_J - rank_s, gap


def claim_C11(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    trials = min(cfg.trials, 20)
    rows: list[dict[str, Any]] = []
    modes: tuple[tuple[int, Literal["first", "all"]], ...] = (
        (3, "first"),
        (3, "all"),
        (4, "first"),
    )
    for n, mode in modes:
        sim = sc.simulate(n, trials, cfg.seed, experiment="C11", pairs=mode)
        counts_one = [_constraints_on_C(sim, t, [0])[0] for t in range(trials)]
        counts_all = [
            _constraints_on_C(sim, t, list(range(len(sim.pairs))))[0] for t in range(trials)
        ]
        rows.append(
            {
                "n_images": n,
                "pairs": mode,
                "pair_count": len(sim.pairs),
                "constraints_per_F": sorted(set(counts_one)),
                "constraints_total": sorted(set(counts_all)),
            }
        )
    per_f = sorted({c for r in rows for c in r["constraints_per_F"]})
    first3 = next(r for r in rows if r["n_images"] == 3 and r["pairs"] == "first")
    all3 = next(r for r in rows if r["n_images"] == 3 and r["pairs"] == "all")
    decision = decision_exact(per_f == [2] and max(all3["constraints_total"]) >= 5)
    verdict = verdict_from_decisions([decision])
    summary = (
        f"independent constraints on C per fundamental matrix (scale eliminated): {per_f}; so"
        f" 2 images give 2 < 5 and at least 3 are needed. 3 images with all pairs give"
        f" {all3['constraints_total']}, but with only the appendix's pairs (1, k) they give"
        f" {first3['constraints_total']} < 5 (then a 4th image, or known scales, is needed)"
    )
    return Finding(
        "C11",
        "One F gives at most two independent constraints on C; >= 3 images needed",
        "",
        verdict,
        summary,
        {
            "rows": rows,
            "trials": trials,
            "rank_gap": RANK_GAP,
            "decisions": tally([decision]),
            "deciding": {
                "text": (
                    f"Constraints on C per F: {per_f} in all {trials} trials (exact data, rank by an"
                    f" SVD gap above {RANK_GAP:.0e}); 3 images with all pairs:"
                    f" {all3['constraints_total']}."
                ),
            },
        },
    )


# ------------------------------------------------------------------------------ the scales
#: Least-squares scale s = <L x, R x> / <R x, R x> from exact-data F, e' (and s' from P, y):
#: each entry of x, y carries a few roundings of its own (products of K or H^-1 entries) and the
#: products and dot products of length <= 10 add gamma_10, so the error of s is at most a small
#: multiple of eps times the trial's conditioning ||(|L| + s|R|) |x| || / (s ||R x||) (the sizes
#: of the cancelling terms over the result); 64 covers those roundings (largest ratio seen:
#: about 10 for s and 1.5 for s' over 10^4 trials). The bound is per trial, so it does not
#: tighten as the trials grow.
SCALE_FACTOR = 64


def _scale_bounds(L: Any, R: Any, x: Any, s: Any) -> NDArray[np.float64]:
    """Per (trial, pair) bound SCALE_FACTOR eps ||(|L| + s|R|) |x| || / (s ||R x||) on the
    relative error of the least-squares scale s (see :data:`SCALE_FACTOR`)."""
    ax = np.abs(x)[..., None, :, None]
    sizes = (np.abs(L) @ ax)[..., 0] + s[..., None] * (np.abs(R) @ ax)[..., 0]
    Rx = (R @ x[..., None, :, None])[..., 0]
    return np.asarray(
        SCALE_FACTOR * EPS * np.linalg.norm(sizes, axis=-1) / (s * np.linalg.norm(Rx, axis=-1)),
        dtype=np.float64,
    )


def claim_C12(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    rng_K = [sc.PAPER_K, np.array([[800.0, 3.0, 300.0], [0.0, 950.0, 260.0], [0.0, 0.0, 1.0]])]
    errs_s, errs_sq, ratios_s, ratios_sq = [], [], [], []
    for i, K in enumerate(rng_K):
        sim = sc.simulate(3, cfg.trials, cfg.seed, experiment=f"C12-{i}", K=K)
        x = sc.vech(sim.C)
        L, R = sc.kruppa_blocks(sim.F, sim.e)
        lx, rx = L @ x, R @ x
        s_hat = np.sum(lx * rx, axis=-1) / np.sum(rx * rx, axis=-1)
        errs_s.append(np.abs(s_hat / sim.s - 1))
        ratios_s.append(errs_s[-1] / _scale_bounds(L, R, x, sim.s))
        y = sc.vech(sim.Omega)
        Lq, Rq = sc.quadric_blocks(sim.P)
        ly, ry = Lq @ y, Rq @ y
        sq_hat = np.sum(ly * ry, axis=-1) / np.sum(ry * ry, axis=-1)
        errs_sq.append(np.abs(sq_hat - 1))
        ratios_sq.append(errs_sq[-1] / _scale_bounds(Lq, Rq, y, np.ones_like(sq_hat)))
    max_s = float(np.max(errs_s))
    max_sq = float(np.max(errs_sq))
    symbolic = context.get("appendix_proofs", {})
    # the largest error relative to its own trial's bound (<= 1: within the rounding)
    worst_s, worst_sq = float(np.max(ratios_s)), float(np.max(ratios_sq))
    numeric = worst_s <= 1 and worst_sq <= 1
    proved = not symbolic or (
        symbolic["kruppa_identity_holds_for_det_K_exponents"] == [2]
        and symbolic["quadric_projection_is_C_with_s_prime_1"]
    )
    decision = decision_exact(numeric and proved)
    verdict = verdict_from_decisions([decision])
    summary = (
        f"least-squares scales from exact data: max |s / (1/det(K)^2) - 1| = {fmt_g(max_s)},"
        f" max |s' - 1| = {fmt_g(max_sq)}; the largest error is {fmt_g(worst_s)} (s) and"
        f" {fmt_g(worst_sq)} (s') of its trial's rounding bound ({SCALE_FACTOR} eps times the"
        f" conditioning), over {len(rng_K)} K and"
        f" {cfg.trials} trials"
        + (
            "; SymPy proves F C F^T = s [e']x C [e']x^T exactly for s = det(K)^-k with k in"
            f" {symbolic['kruppa_identity_holds_for_det_K_exponents']} only (fails for"
            f" {symbolic['kruppa_identity_fails_for_det_K_exponents']}), and P Omega* P^T = K K^T"
            f" with s' = 1: {symbolic['quadric_projection_is_C_with_s_prime_1']}"
            if symbolic
            else ""
        )
    )
    return Finding(
        "C12",
        "s = 1/det(K)^2 for F = K^-T [T]x R K^-1, e' = K T; s' = 1 for H as given",
        "",
        verdict,
        summary,
        {
            "max_relative_error_s": max_s,
            "max_error_s_quadric": max_sq,
            "largest_error_over_bound_s": worst_s,
            "largest_error_over_bound_s_quadric": worst_sq,
            "bound_factor_eps": SCALE_FACTOR,
            "symbolic": symbolic,
            "decisions": tally([decision]),
            "deciding": {
                "text": (
                    f"Max |s det(K)^2 - 1| = {fmt_g(max_s)}, max |s' - 1| = {fmt_g(max_sq)}: at most"
                    f" {fmt_g(max(worst_s, worst_sq))} of each trial's rounding bound"
                    + ("; proved symbolically." if symbolic else ".")
                ),
            },
        },
    )


# ------------------------------------------------------------------------ the dual quadric
#: Two matrix products of 3x4, 4x4, 4x3 factors: each entry is a sum of 16 products, so its
#: rounding error is below 2 * 16 eps times |P|^2 |Omega| entrywise; 64 eps leaves margin.
PRODUCT_TOL = 64 * EPS


def claim_C13(cfg: AuditConfig, context: dict[str, Any]) -> Finding:
    sim = sc.simulate(3, cfg.trials, cfg.seed, experiment="C13", a="random", d="random")
    sv = np.linalg.svd(sim.Omega, compute_uv=False)
    rank4_ratio = float(np.max(sv[:, 3] / sv[:, 0]))
    rank3_ratio = float(np.min(sv[:, 2] / sv[:, 0]))
    proj = sim.P @ sim.Omega[:, None] @ np.swapaxes(sim.P, -1, -2)
    C = sim.C
    # forward error of the product P Omega P^T: a few eps times |P|^2 |Omega| (Frobenius), so
    # the residual is judged relative to that bound, not to |C| alone
    bound = (
        np.linalg.norm(sim.P, axis=(-2, -1)) ** 2
        * np.linalg.norm(sim.Omega, axis=(-2, -1))[:, None]
    )
    residual = float(np.max(np.max(np.abs(proj - C), axis=(-2, -1)) / bound))
    gap = float(np.min(sv[:, 2] / np.maximum(sv[:, 3], np.finfo(float).tiny)))
    rank3 = gap >= RANK_GAP  # sigma_3 / sigma_4 separates signal from rounding in every trial
    printed_rank = context.get("printed_I_rank")
    decision = decision_exact(bool(rank3 and residual <= PRODUCT_TOL))
    verdict = verdict_from_decisions([decision])
    summary = (
        f"Omega* = H^-1 diag(1,1,1,0) H^-T with random a, d: max sigma_4/sigma_1 = {fmt_g(rank4_ratio)},"
        f" min sigma_3/sigma_1 = {fmt_g(rank3_ratio)}, min gap sigma_3/sigma_4 = {fmt_g(gap)}"
        f" ({'rank 3' if rank3 else 'not rank 3'}); max |P Omega* P^T - K K^T| ="
        f" {fmt_g(residual)} relative to |P|^2 |Omega*| (tolerance {fmt_g(PRODUCT_TOL)})"
        + (
            f"; the canonical form printed in section 2.2 has rank {printed_rank}, not 3"
            if printed_rank not in (None, 3)
            else ""
        )
    )
    return Finding(
        "C13",
        "The absolute dual quadric is rank 3 and projects to C = K K^T (eq. 3)",
        "",
        verdict,
        summary,
        {
            "max_sigma4_over_sigma1": rank4_ratio,
            "min_sigma3_over_sigma4": gap,
            "min_sigma3_over_sigma1": rank3_ratio,
            "max_projection_residual": residual,
            "printed_canonical_rank": printed_rank,
            "decisions": tally([decision]),
            "deciding": {
                "text": (
                    f"Min sigma_3/sigma_4 of Omega* = {fmt_g(gap)} (rank 3 if above {RANK_GAP:.0e});"
                    f" max projection residual {fmt_g(residual)} against {fmt_g(PRODUCT_TOL)}."
                ),
            },
        },
    )
