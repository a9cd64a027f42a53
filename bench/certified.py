"""``make bench``: the certified recomputation with the float64 screen against arb on every trial.

For the runs the audit confirms at the paper's setting (fig. 1: one exact-scale run; fig. 2:
the 15 noise levels, 100 trials each, three kinds): the best time of ``rounds`` calls of
:func:`selfcal.precise.confirm_monte_carlo` with the screen (rigorous float64 bounds first,
arb's eigenvalue enclosures only where they leave a comparison open) and without it (arb on
every trial), their ratio, how many trials the screen sent to arb, and whether the two give
the same counts (confirmed, flipped, undecided, certified). Prints one JSON line.

``python bench/certified.py --quick`` is a smoke run: the same keys, small sizes.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import selfcal  # noqa: E402
from bench._timing import best  # noqa: E402
from selfcal.precise import confirm_monte_carlo, json_from_confirmation  # noqa: E402

SEED = 20060104
KINDS = ("plain", "effective", "dehomogenised")


def _counts(result: dict) -> str:
    data = json_from_confirmation(result)
    data.pop("screening")
    return json.dumps(data, sort_keys=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/certified.py")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    rounds = 1 if args.quick else 3
    trials = 5 if args.quick else 100
    levels = (0.1, 0.7) if args.quick else tuple(round(0.1 * i, 10) for i in range(1, 16))
    settings = {
        "fig1": [selfcal.monte_carlo(3, trials, SEED, experiment="C1", kinds=KINDS)],
        "fig2": [
            selfcal.monte_carlo(3, trials, SEED, experiment="C2", scale_noise=v, kinds=KINDS)
            for v in levels
        ],
    }
    out: dict[str, object] = {"quick": args.quick, "rounds": rounds, "trials": trials}
    agree = True
    for name, runs in settings.items():
        screened_s = best(lambda: confirm_monte_carlo(runs), rounds)  # noqa: B023
        arb_s = best(lambda: confirm_monte_carlo(runs, screen=False), rounds)  # noqa: B023
        screened = confirm_monte_carlo(runs)
        same = _counts(screened) == _counts(confirm_monte_carlo(runs, screen=False))
        agree &= same
        out[name] = {
            "runs": len(runs),
            "trials": screened["screening"]["trials"],
            "sent_to_arb": screened["screening"]["sent_to_arb"],
            "screened_s": screened_s,
            "arb_s": arb_s,
            "arb_over_screened": arb_s / screened_s,
            "same_counts": same,
        }
    out["agree"] = agree
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
