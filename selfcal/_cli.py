"""The ``selfcal`` command line: ``audit``, ``experiment``, ``appendix``, ``diagnose``,
``calibrate``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

__all__ = ["main"]

DEFAULT_SEED = 20060104  # the paper's revision date, 2006-01-04


class _Parser(argparse.ArgumentParser):
    """argparse with exit code 2 and a one-line message for bad input (no traceback)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--seed", type=int, default=DEFAULT_SEED, help="root seed (default: %(default)s)"
    )
    p.add_argument(
        "--trials",
        type=int,
        default=None,
        help="trials per setting (default: 100; 20 with --quick)",
    )
    p.add_argument("--quick", action="store_true", help="a small, fast run (CI smoke test)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the sweeps on a Dask distributed scheduler, e.g. tcp://host:8786",
    )
    p.add_argument(
        "--images",
        type=int,
        default=3,
        help="images per trial in section 4's experiments (default: 3)",
    )
    p.add_argument(
        "--noise",
        default="",
        help="comma-separated scale-noise levels (default: 0.1 to 1.5 by 0.1)",
    )


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="selfcal",
        description=(
            "Numerical audit of Kruppa vs absolute-dual-quadric self-calibration (Huang, Sun and"
            " Hu, Acta Automatica Sinica 2006)."
        ),
    )
    sub = parser.add_subparsers(
        dest="command", required=True, parser_class=_Parser, metavar="COMMAND"
    )
    audit = sub.add_parser(
        "audit",
        help="run every experiment and write the report folder",
        description="Run every experiment, judge every claim C1..C14 and write README.md,"
        " claims.json, figures/ and data/ into the report folder.",
    )
    audit.add_argument(
        "--out", default="audit_reports", help="report folder (default: %(default)s)"
    )
    audit.add_argument(
        "--only",
        default="",
        help="comma-separated ids: claims C1..C14, the findings beyond the paper B1..B7 and the"
        " real captures' R1..R4, e.g. C1,C6 or C1,B1 (a B or R id runs that study and keeps the"
        " named findings)",
    )
    audit.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local processes for the independent stages (default: the CPU count; 1 runs"
        " everything one after another)",
    )
    audit.add_argument(
        "--stability",
        default=None,
        metavar="N1,N2,...",
        help="also judge the claims at these trial counts per setting and write stability.md"
        " and stability.json beside the report; the headline gives the verdicts at the largest"
        " (default: 100,1000,10000; none with --quick or --only without a claim; 'none': no"
        " study)",
    )
    audit.add_argument(
        "--timings",
        action="store_true",
        help="print each stage's wall and CPU seconds when the report is written",
    )
    _common(audit)
    experiment = sub.add_parser(
        "experiment",
        help="run one claim's experiment and print its verdict and evidence as JSON",
        description="Run the experiment of one claim (C1..C14) and print its finding as JSON.",
    )
    experiment.add_argument("id", help="claim id, C1..C14")
    _common(experiment)
    appendix = sub.add_parser(
        "appendix",
        help="audit the printed formulas of the appendix (writes appendix.md and appendix.json)",
    )
    appendix.add_argument(
        "--out", default="audit_reports", help="report folder (default: %(default)s)"
    )
    diagnose = sub.add_parser(
        "diagnose",
        help="diagnose a capture: which self-calibration is critical for these cameras",
        description="Read cameras (JSON or NPZ: P; or R, t, K; or F, e, K) and report, per"
        " method, rank, null-space dimension, condition numbers, the nearest critical motion"
        " family and a verdict (ok, near-critical, critical).",
    )
    diagnose.add_argument("file", metavar="FILE", help="a .json or .npz file")
    diagnose.add_argument("--json", action="store_true", help="print the diagnosis as JSON")
    diagnose.add_argument(
        "--pairs", default="all", choices=("first", "all"), help="Kruppa pairs (default: all)"
    )
    calibrate = sub.add_parser(
        "calibrate",
        help="self-calibrate K from tracks (NaN = not seen) with every route and a diagnosis",
        description="Read tracks x (n_images, n_points, 2) in pixels, NaN where a point is not"
        " seen (an .npz or .json file, optionally with image_size, or a shipped capture's name)"
        " and self-calibrate: F of every pair by RANSAC, the reconstruction of partial tracks,"
        " the linear Kruppa and dual-quadric routes, optionally the priors and the bundle"
        " adjustment; per method K, its parameters, std, residual and diagnosis.",
    )
    calibrate.add_argument("file", metavar="FILE", help="a .npz or .json file, or a dataset name")
    calibrate.add_argument(
        "--method", default="all", choices=("kruppa", "quadric", "quadric_rank3", "all"),
        help="route (default: all)",
    )
    calibrate.add_argument(
        "--prior", action="append", default=[], metavar="PRIOR",
        help="zero-skew, square-pixels or principal-point=U,V (px); repeatable",
    )
    calibrate.add_argument(
        "--sigma", type=float, default=None, metavar="PX",
        help="pixel noise (px) for the std of K (the bundle adjustment's maximum-likelihood covariance)",
    )
    calibrate.add_argument("--bundle", action="store_true", help="refine by the metric bundle adjustment")
    calibrate.add_argument("--json", action="store_true", help="print the result as JSON")
    from selfcal._export import add_export_parser

    add_export_parser(sub)
    return parser


def _experiment(args: Any) -> int:
    from selfcal._io import dumps_json
    from selfcal.audit import config_from_args, run_claims
    from selfcal.audit._config import CLAIM_IDS

    cid = args.id.strip().upper()
    if cid not in CLAIM_IDS:
        raise ValueError(f"id: expected a claim id among C1..C14 but got {args.id!r}")
    only = (cid,) if cid != "C14" else CLAIM_IDS
    cfg = config_from_args(args, only)
    log = (
        (lambda m: None)
        if args.quiet
        else (lambda m: print(f"selfcal experiment: {m}", file=sys.stderr))
    )
    from selfcal.audit._run import _cluster

    with _cluster(args.scheduler):
        finding = run_claims(cfg, log)[cid]
    sys.stdout.write(dumps_json({"seed": cfg.seed, **finding.to_json()}))
    return 0


def _appendix(args: Any) -> int:
    from pathlib import Path

    from symbolic.appendix_audit import write_appendix_report

    for path in write_appendix_report(Path(args.out)):
        print(f"wrote {path}", file=sys.stderr)
    return 0


def _diagnose(args: Any) -> int:
    from selfcal._diagnose import diagnosis_from_file, summary_from_diagnosis
    from selfcal._io import dumps_json

    diagnosis = diagnosis_from_file(args.file, args.pairs)
    sys.stdout.write(dumps_json(diagnosis) if args.json else summary_from_diagnosis(diagnosis))
    return 0


def _calibrate(args: Any) -> int:
    import math

    from selfcal._io import dumps_json
    from selfcal._tracks_file import calibration_report, summary_from_report, tracks_from_file
    from selfcal.images._calibration import IMAGE_METHODS
    from selfcal.images._priors import priors_from_text

    if args.sigma is not None and not (math.isfinite(args.sigma) and args.sigma >= 0):
        raise ValueError(f"--sigma: expected a pixel noise level >= 0 but got {args.sigma!r}")
    priors = priors_from_text(args.prior)
    tracks = tracks_from_file(args.file)
    methods = IMAGE_METHODS if args.method == "all" else (args.method,)
    report = calibration_report(
        tracks["x"], methods, priors=None if priors.empty else priors, sigma=args.sigma,
        bundle=args.bundle, image_size=tracks["image_size"],
    )
    sys.stdout.write(dumps_json(report) if args.json else summary_from_report(report))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _build_parser().parse_args(argv)
    try:
        if args.command == "audit":
            from selfcal.audit import run_audit

            return run_audit(args)
        if args.command == "experiment":
            return _experiment(args)
        if args.command == "appendix":
            return _appendix(args)
        if args.command == "diagnose":
            return _diagnose(args)
        if args.command == "calibrate":
            return _calibrate(args)
        if args.command == "export":
            from selfcal._export import run_export

            return run_export(args)
    except ValueError as error:
        print(f"selfcal {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            f"selfcal {args.command}: interrupted; the previous report is unchanged",
            file=sys.stderr,
        )
        return 130
    return 2
