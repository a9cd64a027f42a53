"""The ``selfcal`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse with exit code 2 and a one-line message for bad input (no traceback)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="selfcal",
        description="Numerical audit of Kruppa vs absolute-dual-quadric self-calibration.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    audit = sub.add_parser("audit", help="run the audit and write the report folder")
    audit.add_argument("--out", default="audit_reports", help="report folder (default: %(default)s)")
    audit.add_argument("--seed", type=int, default=20060104, help="root seed (default: %(default)s)")
    audit.add_argument("--trials", type=int, default=100, help="trials per experiment")
    audit.add_argument("--quick", action="store_true", help="a small, fast run (CI smoke test)")
    audit.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = _build_parser().parse_args(argv)
    if args.command == "audit":
        from selfcal._audit import run_audit

        try:
            return run_audit(args)
        except ValueError as error:
            print(f"selfcal audit: error: {error}", file=sys.stderr)
            return 2
    return 2
