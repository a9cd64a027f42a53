"""The audit runner: every experiment of the paper, a verdict per claim, and the report."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

from selfcal._io import dumps_json, write_json_atomic, write_text_atomic
from selfcal.audit._agreement import machine_fingerprint
from selfcal.audit._bottom_line import bottom_line_markdown
from selfcal.audit._claims import CLAIMS
from selfcal.audit._concurrent import (
    CONFIRMATION_STAGE,
    ConcurrentStages,
    PoolConfirmation,
    one_blas_thread,
    process_pool,
)
from selfcal.audit._config import (
    BEYOND_IDS,
    CLAIM_IDS,
    CLAIM_TEXT,
    COVARIANCE_IDS,
    CRITICAL_IDS,
    REAL_IDS,
    AuditConfig,
)
from selfcal.audit._finding import Finding
from selfcal.audit._precision import LocalConfirmation, ladder_markdown
from selfcal.audit._priority import PriorityPool
from selfcal.audit._progress import AuditProgress
from selfcal.audit._render import finding_markdown, intervals_markdown, write_raw
from selfcal.audit._stability import (
    claims_and_stability,
    headline_verdicts,
    stability_flag,
    stability_markdown,
    study_trial_counts,
)
from selfcal.audit._stages import Stages
from selfcal.audit._sweeps import execution, local_workers
from selfcal.audit._timings import CLOCK
from selfcal.precise import plot_precision_ladder

PAPER = (
    "Huang Feng-Rong, Sun Feng-Mei, Hu Zhan-Yi, 'Analysis on the Robustness of Camera"
    " Self-calibration in Terms of Conditioning Number', Acta Automatica Sinica, 2006"
)

Log = Callable[[str], None]
#: Where the certified recomputations of a run of the claims go.
Confirmations = PoolConfirmation | LocalConfirmation


def _quiet(_: str) -> None:
    pass


def _appendix_context() -> dict[str, Any]:
    """What the symbolic audit of the printed formulas (symbolic.appendix_audit) proves."""
    import sympy as sp

    from symbolic.appendix import TRANSCRIPTION
    from symbolic.appendix_audit import kruppa_proof, quadric_proof

    kp, qp = kruppa_proof(), quadric_proof()
    corner = sp.Rational(TRANSCRIPTION.item("I-tilde").value("corner"))
    return {
        "appendix_proofs": {
            "kruppa_identity_holds_for_det_K_exponents": [e for e, ok in kp.scale_exponents if ok],
            "kruppa_identity_fails_for_det_K_exponents": [
                e for e, ok in kp.scale_exponents if not ok
            ],
            "quadric_projection_is_C_with_s_prime_1": qp.projection_is_C,
            "omega_rank": qp.omega_rank,
        },
        "printed_I_rank": int(sp.diag(1, 1, 1, corner).rank()),
    }


def _confirm(findings: dict[str, Finding], log: Log, confirmations: Confirmations) -> None:
    """Certified recomputation of the double-precision comparisons (timed here, or part by
    part where the pool ran it)."""
    start = time.perf_counter()
    if isinstance(confirmations, PoolConfirmation):
        confirmations(findings)
    else:
        with CLOCK.measure(CONFIRMATION_STAGE):
            confirmations(findings)
    log(f"high-precision confirmation ({time.perf_counter() - start:.1f} s)")


def run_claims(
    cfg: AuditConfig,
    log: Log = _quiet,
    *,
    workers: int | None = None,
    pool: Executor | None = None,
    confirmations: Confirmations | None = None,
) -> dict[str, Finding]:
    """Run the experiments of the selected claims (all by default); C14 reads the others.

    ``workers`` local cores for the certified recomputation (default: all; 1: one after another
    in this process); with ``pool`` each claim's recomputation starts on it as soon as the claim
    is measured (the sweeps go where :func:`~selfcal.audit._sweeps.execution` sends them). The
    findings are the same either way. ``confirmations`` (a :class:`PoolConfirmation` of
    ``pool`` or a :class:`LocalConfirmation`) shared by several runs of the claims computes each
    certified recomputation once for all of them.
    """
    if confirmations is None:
        confirmations = PoolConfirmation(pool) if pool is not None else LocalConfirmation(workers)
    selected = [c for c in cfg.only if c in CLAIM_IDS] if cfg.only else list(CLAIM_IDS)
    context: dict[str, Any] = {"findings": {}}
    if {"C12", "C13"} & set(selected):
        context.update(_appendix_context())
    findings: dict[str, Finding] = {}
    order = [c for c in CLAIM_IDS if c in selected]
    for i, cid in enumerate(order, 1):
        if cid == "C14":
            _confirm(findings, log, confirmations)  # the synthesis reads the confirmed evidence
        start = time.perf_counter()
        # a claim on the pool sends its sweeps there: its own CPU is this thread's
        with CLOCK.measure(f"claim {cid} ({cfg.trials} trials)", thread=pool is not None):
            finding = CLAIMS[cid](cfg, context)
        finding.claim = CLAIM_TEXT[cid][1]
        findings[cid] = finding
        context["findings"][cid] = finding
        confirmations.submit(cid, finding)
        log(
            f"[{i}/{len(order)}] {cid} at {cfg.trials} trials: {finding.verdict}"
            f" ({time.perf_counter() - start:.1f} s)"
        )
    if "C14" not in order and findings:
        _confirm(findings, log, confirmations)
    return findings


def _statistics(cfg: AuditConfig) -> dict[str, Any]:
    """The settings of the verdicts' intervals and corrections, for the report."""
    from selfcal.audit import _intervals
    from selfcal.audit._noise import BOOTSTRAP_RESAMPLES
    from selfcal.audit._remarks import DEPENDENCE_FACTOR, DEPENDENCE_P, MATERIAL_CHANGE
    from selfcal.beyond._analysis import MIN_CONVERGED

    def pct(x: float) -> str:
        return f"{100 * x:g} %"

    return {
        # the numbers of the decision rules (selfcal.audit._decisions.RULES)
        "rule_numbers": {
            "material_change": pct(MATERIAL_CHANGE),
            "dependence_factor": f"x{DEPENDENCE_FACTOR:g}",
            "close_levels": ", ".join(pct(v) for v in cfg.calibration_levels[:-1]),
            "far_level": pct(cfg.calibration_levels[-1]),
            "min_converged": pct(MIN_CONVERGED),
        },
        "confidence": _intervals.CONFIDENCE,
        "family_level": _intervals.FAMILY_LEVEL,
        "trials": cfg.trials,
        "zero_failure_bound": _intervals.failure_upper_bound(0, cfg.trials),
        "dependence_p": DEPENDENCE_P,
        "mean_resamples": BOOTSTRAP_RESAMPLES,
        "median_resamples": _intervals.MEDIAN_RESAMPLES,
    }


#: The verdict words, as README.md defines them (the cells and their tests: the report's section
#: "Intervals and corrections", :mod:`selfcal.audit._decisions`).
VERDICT_WORDS = (
    "Verdicts, by the one decision table of the section [Intervals and corrections]"
    "(#intervals-and-corrections): `confirmed` (shown in every meaningful cell), `refuted`"
    " (refuted in every cell), `conditional` (shown in some cells and refuted in others: it holds"
    " only under the choices the report names), `inconclusive` (ties with one side or none: the"
    " data decide neither way), `ill-posed` (no cell measures anything, or a change of gauge alone"
    " decides it both ways: the quantity is undefined or meaningless as stated)."
)


def _verdict_cell(verdict: str, stable: dict[str, Any] | None) -> str:
    """A verdict for the summary table, with its trial count and the reference verdict where a
    stability study ran."""
    if stable is None:
        return f"**{verdict}**"
    note = f"{stable['trials']} trials" + (
        f"; {stable['reference_verdict']} at {stable['reference_trials']}" if stable["differs"] else ""
    )
    return f"**{stable['verdict']}** ({note})"


def _summary_table(
    findings: dict[str, Finding],
    beyond: list[dict[str, Any]],
    headline: dict[str, dict[str, Any]] | None = None,
) -> str:
    """The compact index of the findings: id, where in the paper, verdict (the headline's, at the
    largest trial count, where a stability study ran), link to the section."""
    lines = ["| claim | where | verdict | section |", "|---|---|---|---|"]
    for cid, f in findings.items():
        where = CLAIM_TEXT.get(cid, ("", ""))[0]
        cell = _verdict_cell(f.verdict, (headline or {}).get(cid))
        lines.append(f"| {cid} | {where} | {cell} | [{f.title}](#{cid.lower()}) |")
    for b in beyond:
        lines.append(
            f"| {b['id']} | beyond the paper | **{b['verdict']}** | [{b['statement']}](#{b['id'].lower()}) |"
        )
    return "\n".join(lines)


def _headline_note(trials: int, headline: dict[str, dict[str, Any]] | None) -> str:
    """The sentence that says which trial count the headline's verdicts are from."""
    if not headline:
        return ""
    top = max(h["trials"] for h in headline.values())
    if top == trials:
        return ""
    reference = next(iter(headline.values()))["reference_trials"]
    return (
        f" The bottom line and the summary give each claim's verdict at {top} trials per setting,"
        " the largest count the audit ran ([stability.md](stability.md)), with the verdict at"
        f" {reference} beside it where the two differ; the claims' sections show the evidence at"
        f" {trials}."
    )


def _appendix_section(appendix: dict[str, Any]) -> str:
    """README section for the appendix audit, read from appendix.json."""
    kinds: dict[str, int] = {}
    for d in appendix["discrepancies"]:
        kinds[d["kind"]] = kinds.get(d["kind"], 0) + 1
    rows = "\n".join(f"| {k} | {n} |" for k, n in sorted(kinds.items()))
    return (
        "## The printed formulas (appendix audit)\n\n"
        f"{appendix['checked_entries']} printed entries and formulas checked against the SymPy"
        f" derivation; {len(appendix['discrepancies'])} discrepancies. Details, corrections and the"
        " corrected matrices: [appendix.md](appendix.md) ([appendix.json](appendix.json)).\n\n"
        "| kind | count |\n|---|---|\n" + rows + "\n"
    )


def _beyond(cfg: AuditConfig, folder: Path, log: Log, stages: Stages) -> dict[str, Any]:
    """The study beyond the paper (findings B1..), its files in ``folder``."""
    result = stages.beyond(cfg, folder)
    log(f"beyond the paper: {len(result['findings'])} findings ({result['seconds']:.1f} s)")
    return {"findings": result["findings"], "markdown": result["markdown"]}


def _critical(cfg: AuditConfig, folder: Path, log: Log, stages: Stages) -> dict[str, Any]:
    """The critical-motions section (finding B6), its files in ``folder``."""
    result = stages.critical(cfg, folder)
    log(f"critical motions ({result.pop('seconds'):.1f} s)")
    return result


def wanted_stages(cfg: AuditConfig) -> set[str]:
    """The stages besides the claims that the report of ``cfg`` shows."""
    wanted = set()
    if not cfg.only or set(CRITICAL_IDS) & set(cfg.only):
        wanted.add("critical")
    if not cfg.only or set(BEYOND_IDS) & set(cfg.only):
        wanted.add("beyond")
    if not cfg.only or set(REAL_IDS) & set(cfg.only):
        wanted.add("real")
    if not cfg.only or set(COVARIANCE_IDS) & set(cfg.only):
        wanted.add("covariance")
    if not cfg.only:
        wanted |= {"ladder", "appendix", "conformance"}
    return wanted


def write_report(
    cfg: AuditConfig,
    findings: dict[str, Finding],
    out: Path,
    log: Log = _quiet,
    stages: Stages | None = None,
    stability: dict[str, Any] | None = None,
) -> list[Path]:
    """Write README.md, claims.json, figures/ and data/ for the findings into ``out``.

    ``stages`` runs the stages besides the claims (default: here, one after another);
    ``stability`` (:func:`~selfcal.audit._stability.stability_data`) adds stability.md and
    stability.json and the bottom line's sentence on verdicts that change with the trial count.

    Everything is written into a staging folder first and moved into place at the end, so an
    interrupted run leaves the previous report whole.
    """
    out.mkdir(parents=True, exist_ok=True)
    stages = stages or Stages()
    staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=out))
    try:
        critical: dict[str, Any] = {"findings": [], "markdown": ""}
        if "critical" in wanted_stages(cfg):
            critical = _critical(cfg, staging / "critical", log, stages)
            if "C14" in findings and critical["c14_note"] not in findings["C14"].summary:
                findings["C14"].summary += critical["c14_note"]
        real: dict[str, Any] = {"findings": [], "markdown": ""}
        if "real" in wanted_stages(cfg):
            real = stages.real(cfg, staging / "real")
            log(f"real captures, R1..R4 ({real['seconds']:.1f} s)")
            if "C14" in findings and real["c14_note"] not in findings["C14"].summary:
                findings["C14"].summary += real["c14_note"]
        sections = []
        headline = headline_verdicts(findings, cfg.trials, stability) if stability else None
        plotted = stages.plots(findings, staging / "figures")
        for cid, finding in findings.items():
            finding.figures = [f"figures/{name}" for name in plotted[cid]]
            raw_files = write_raw(finding, staging / "data")
            sections.append(
                finding_markdown(
                    finding, CLAIM_TEXT.get(cid, ("", ""))[0], cfg.seed, raw_files,
                    cfg.trials, (headline or {}).get(cid),
                )
            )
        from selfcal import __version__

        beyond: dict[str, Any] = {"findings": [], "markdown": ""}
        precision: dict[str, Any] = {}
        ladder_md = ""
        beyond_ids = [b for b in cfg.only if b in BEYOND_IDS] if cfg.only else list(BEYOND_IDS)
        if beyond_ids:
            beyond = _beyond(cfg, staging / "beyond", log, stages)
            if cfg.only:
                beyond["findings"] = [b for b in beyond["findings"] if b["id"] in beyond_ids]
        if "covariance" in wanted_stages(cfg):
            from selfcal.audit._covariance_report import covariance_stage

            start = time.perf_counter()
            data = stages.covariance(cfg)
            with CLOCK.measure("predicted error (B7): findings and figure"):
                b7, b7_markdown, c14_line = covariance_stage(
                    cfg.seed, cfg.quick, beyond["findings"], staging / "data",
                    data=data, figures_dir=staging / "figures",
                )
            log(f"predicted error, B7 ({time.perf_counter() - start:.1f} s)")
            if "C14" in findings:
                sections[list(findings).index("C14")] += "\n" + c14_line + "\n"
        else:
            b7, b7_markdown = None, ""
        if critical["findings"]:
            beyond["findings"] += critical["findings"]
            beyond["markdown"] += "\n" + critical["markdown"]
        if b7 is not None:
            beyond["findings"].append(b7)
            beyond["markdown"] += "\n" + b7_markdown
        if real["findings"]:
            real_ids = [r for r in cfg.only if r in REAL_IDS] if cfg.only else list(REAL_IDS)
            beyond["findings"] += [f for f in real["findings"] if f["id"] in real_ids]
            beyond["markdown"] += "\n" + real["markdown"]
        if not cfg.only:
            start = time.perf_counter()
            ladder = stages.ladder(cfg)
            plot_precision_ladder(ladder, staging / "figures" / "precision_ladder.png")
            write_text_atomic(staging / "data" / "precision_ladder.json", dumps_json(ladder))
            ladder_md = ladder_markdown(ladder, "figures/precision_ladder.png")
            precision = {
                "ladder": {k: v for k, v in ladder.items() if k not in ("values", "exact")}
            }
            log(f"precision ladder ({time.perf_counter() - start:.1f} s)")
        claims_json = {
            "paper": PAPER,
            "version": __version__,
            "seed": cfg.seed,
            "settings": cfg.to_json(),
            "claims": [f.to_json() for f in findings.values()] + beyond["findings"],
            "precision": precision,
            "statistics": _statistics(cfg),
            # what decides the rounding: two reports of one fingerprint are byte-identical, of
            # two fingerprints they agree as selfcal.audit._agreement says
            "machine": machine_fingerprint(),
        }
        write_json_atomic(staging / "claims.json", claims_json)
        if stability is not None:
            write_json_atomic(staging / "stability.json", stability)
            write_text_atomic(staging / "stability.md", stability_markdown(stability) + "\n")
        appendix_md = ""
        if not cfg.only:
            stages.appendix(staging)
            appendix = json.loads((staging / "appendix.json").read_text(encoding="utf-8"))
            appendix_md = _appendix_section(appendix)
        conformance_md = ""
        if "conformance" in wanted_stages(cfg):
            from selfcal.audit._conformance import conformance_markdown

            start = time.perf_counter()
            conformance = stages.conformance(cfg)
            write_text_atomic(staging / "data" / "conformance.json", dumps_json(conformance))
            conformance_md = conformance_markdown(conformance)
            log(f"conformance ({time.perf_counter() - start:.1f} s)")
        readme = "\n".join(
            [
                "# selfcal audit report",
                "",
                bottom_line_markdown(
                    [f.to_json() for f in findings.values()] + beyond["findings"], headline
                ),
                stability_flag(stability),
                f"Paper: {PAPER}. The paper's text is a transcription (figures missing, appendix"
                " indices partly lost); it is audited as the only copy there is.",
                "",
                f"Seed {cfg.seed}; {cfg.trials} trials per setting{' (quick run)' if cfg.quick else ''}."
                + _headline_note(cfg.trials, headline)
                + " Every number below is read from `claims.json`, `data/` and `stability.json`,"
                " written by `selfcal audit` (`make audit`).",
                "",
                VERDICT_WORDS,
                "",
                "Each claim about condition numbers is measured with three kinds (the paper does not"
                " say which it used): `plain` = sigma_max/sigma_min (MATLAB's cond; at exact scales"
                " sigma_min is 0, so the double value is rounding noise and the kind is marked"
                " ill-posed there), `effective` = sigma_max/sigma_(c-1) (the conditioning of the null"
                " vector), `dehomogenised` = sigma_max/sigma_min without the column of c33 = 1 (the"
                " least-squares problem of a linear calibration with K33 = 1). Every open choice of"
                " the paper is swept one at a time around the default on the same motions; a cell is a"
                " (setting, kind) pair. 'Certified recomputation': the comparisons at the paper's"
                " setting recomputed from the same draws in python-flint arb ball arithmetic;"
                " each condition number is first bounded rigorously from one float64 SVD of its"
                " arb matrix (Weyl's inequality with the rounding of every product bounded), and"
                " arb's eigenvalue enclosures are computed only for the trials those bounds leave"
                " undecided (the count is stated);"
                " `confirmed` = same order as double, `flipped` = opposite, `undecided` = the"
                " intervals overlap or both exact values are +inf, `certified` = intervals disjoint.",
                "",
                "## Summary",
                "",
                _summary_table(findings, beyond["findings"], headline),
                "",
                intervals_markdown(_statistics(cfg)),
                "",
                appendix_md,
                conformance_md,
                ladder_md,
                "## Claims",
                "",
                *sections,
                beyond["markdown"],
            ]
        )
        write_text_atomic(staging / "README.md", readme.rstrip() + "\n")
        written = []
        for path in sorted(staging.rglob("*")):
            if path.is_file():
                target = out / path.relative_to(staging)
                target.parent.mkdir(parents=True, exist_ok=True)
                path.replace(target)
                written.append(target)
        keep = set(written)
        if stability is None:  # a study of an earlier run is not this report's
            for name in ("stability.json", "stability.md"):
                (out / name).unlink(missing_ok=True)
        for sub in ("figures", "data", "beyond", "critical", "real"):
            for old in (out / sub).glob("*") if (out / sub).exists() else []:
                if old.is_file() and old not in keep:
                    old.unlink()
        return written
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def config_from_args(args: Any, only: tuple[str, ...] = ()) -> AuditConfig:
    """An :class:`AuditConfig` from command-line arguments; ``ValueError`` on bad input."""
    if args.trials is not None and args.trials < 1:
        raise ValueError(f"--trials: expected an integer >= 1 but got {args.trials}")
    if args.seed < 0:
        raise ValueError(f"--seed: expected a non-negative integer but got {args.seed}")
    if args.images < 3:
        raise ValueError(f"--images: expected at least 3 images (n >= 3) but got {args.images}")
    kw: dict[str, Any] = {"images": args.images}
    if args.noise:
        try:
            levels = tuple(float(v) for v in args.noise.split(","))
        except ValueError:
            raise ValueError(
                f"--noise: expected comma-separated numbers but got {args.noise!r}"
            ) from None
        bad = [v for v in levels if not (v >= 0 and v < float("inf"))]
        if bad:
            raise ValueError(f"--noise: expected non-negative noise levels but got {bad[0]:g}")
        kw["noise_levels"] = levels
    if args.quick:
        return AuditConfig.quick_config(args.seed, args.trials, only, **kw)
    return AuditConfig(seed=args.seed, trials=args.trials or 100, only=only, **kw)


@contextlib.contextmanager
def _cluster(scheduler: str | None) -> Iterator[None]:
    """Run the sweeps on the Dask scheduler at ``scheduler`` (None: locally), every worker with
    one BLAS thread (:mod:`selfcal.audit._dask_blas`)."""
    if not scheduler:
        yield
        return
    from selfcal._executor import _client_for

    try:
        client = _client_for(scheduler)
    except (OSError, TimeoutError) as error:
        raise ValueError(
            f"--scheduler: expected a reachable Dask scheduler but {scheduler!r} is not ({error})"
        ) from None
    try:
        from selfcal.audit._dask_blas import register_one_blas_thread

        register_one_blas_thread(client)
        with execution(client):
            yield
    finally:
        client.close()


def _workers_from_args(args: Any) -> int:
    """``--workers`` (default: the CPU count); ``ValueError`` unless an integer >= 1."""
    workers = getattr(args, "workers", None)
    if workers is None:
        return os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"--workers: expected an integer >= 1 but got {workers}")
    return int(workers)


def run_audit(args: Any) -> int:
    """Entry point of ``selfcal audit`` (the argparse namespace of the CLI)."""
    only = tuple(s.strip().upper() for s in (args.only or "").split(",") if s.strip())
    unknown = [c for c in only if c not in CLAIM_IDS + BEYOND_IDS + CRITICAL_IDS + COVARIANCE_IDS + REAL_IDS]
    if unknown:
        raise ValueError(
            f"--only: unknown id(s) {', '.join(unknown)}; expected ids among"
            f" {', '.join(CLAIM_IDS + BEYOND_IDS + CRITICAL_IDS + COVARIANCE_IDS + REAL_IDS)}"
        )
    cfg = config_from_args(args, only)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=out, prefix=".probe-", delete=True)
        probe.close()
    except OSError as error:
        raise ValueError(
            f"--out: expected a writable folder but {out} is not ({error.strerror})"
        ) from None
    claims = [c for c in CLAIM_IDS if not cfg.only or c in cfg.only]
    counts = study_trial_counts(getattr(args, "stability", None), quick=cfg.quick, claims=bool(claims))
    runs = len(set(counts) | {cfg.trials}) if claims else 0  # the trial counts measured
    log = AuditProgress(
        sys.stderr,
        quiet=bool(args.quiet),
        steps=runs * (len(claims) + 1) + len(wanted_stages(cfg)),
        prefix="selfcal audit",
    )
    start = time.perf_counter()
    CLOCK.reset()
    workers = _workers_from_args(args)
    # this process computes too (workers=1: everything): one BLAS thread, as in the pool
    one_blas_thread()
    if workers == 1:
        with _cluster(getattr(args, "scheduler", None)), local_workers(1):
            local = LocalConfirmation(1)
            findings, stability = claims_and_stability(
                cfg, counts, lambda c: run_claims(c, log, workers=1, confirmations=local)
            )
        write_report(cfg, findings, out, log, stability=stability)
    else:
        scheduler = getattr(args, "scheduler", None)
        with process_pool(workers) as processes, PriorityPool(processes, workers) as pool:
            # the stages in the background, longest first; the claims' sweep points, their
            # recomputations and the figures ahead of them
            stages = ConcurrentStages(pool, cfg, out, wanted_stages(cfg))
            try:
                with _cluster(scheduler) if scheduler else execution(pool):
                    pooled = PoolConfirmation(pool)
                    # the trial counts side by side: their sweeps keep the pool busy
                    findings, stability = claims_and_stability(
                        cfg, counts, lambda c: run_claims(c, log, pool=pool, confirmations=pooled),
                        concurrent=True,
                    )
                write_report(cfg, findings, out, log, stages, stability)
            finally:
                stages.close()
    log(f"wrote {out}/README.md and claims.json in {time.perf_counter() - start:.1f} s")
    log.close()
    if getattr(args, "timings", False):
        print(CLOCK.markdown(), flush=True)
    return 0
