"""``selfcal audit``: the foundation's checks until the full audit lands (issue 5)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from selfcal._io import write_json_atomic, write_text_atomic
from selfcal._linalg import condition_number, row_normalize
from selfcal._matrices import kruppa_matrix, quadric_matrix
from selfcal._simulate import simulate
from selfcal._vech import vech

__all__ = ["run_audit"]


def run_audit(args: argparse.Namespace) -> int:
    out = Path(args.out)
    trials = 10 if args.quick else args.trials
    if trials < 1:
        raise ValueError(f"--trials: expected an integer >= 1 but got {trials}")
    sim = simulate(3, trials, args.seed, experiment="C1")
    A = row_normalize(kruppa_matrix(sim.F, sim.e, sim.s))
    B = row_normalize(quadric_matrix(sim.P, sim.s_quadric))
    data = {
        "seed": args.seed,
        "trials": trials,
        "settings": sim.settings,
        "residual_A_x": float(np.abs(A @ vech(sim.C)).max() / np.abs(vech(sim.C)).max()),
        "residual_B_y": float(np.abs(B @ vech(sim.Omega)).max() / np.abs(vech(sim.Omega)).max()),
        "condition": {
            kind: {
                "kruppa": condition_number(A, kind).tolist(),
                "quadric": condition_number(B, kind).tolist(),
            }
            for kind in ("plain", "effective", "dehomogenised")
        },
    }
    write_json_atomic(out / "foundation.json", data)
    lines = [
        "# selfcal audit (foundation stage)",
        "",
        f"Seed {args.seed}, {trials} trials of 3 images (paper section 3.3 setting).",
        "",
        "| kind | trials with cond(B) > cond(A) |",
        "|---|---|",
    ]
    for kind, values in data["condition"].items():
        larger = int(np.sum(np.array(values["quadric"]) > np.array(values["kruppa"])))
        lines.append(f"| {kind} | {larger} of {trials} |")
    write_text_atomic(out / "README.md", "\n".join(lines) + "\n")
    if not args.quiet:
        print(f"wrote {out / 'README.md'}", file=sys.stderr)
    return 0
