"""High-precision confirmation of the audit's double-precision comparisons, and the precision
ladder: which of the paper's numbers mean anything."""

from __future__ import annotations

import copy
import functools
import hashlib
from collections.abc import Callable
from typing import Any

import numpy as np

from selfcal._executor import run_sweep
from selfcal._io import dumps_json
from selfcal.audit._config import AuditConfig
from selfcal.audit._finding import Finding
from selfcal.precise import confirm_monte_carlo, json_from_confirmation, precision_ladder

__all__ = [
    "confirm_findings",
    "LocalConfirmation",
    "confirmation_tasks",
    "confirmation_key",
    "apply_confirmation",
    "certified_subsample",
    "CERTIFIED_TRIALS",
    "ladder_data",
    "ladder_markdown",
    "CONFIRMED_CLAIMS",
]

#: Claims whose comparisons are re-done with certified (arb) condition numbers: the per-trial
#: orderings of C1 and C3, and the per-level means and spreads of C2 and C4, at the paper's
#: setting (the runs each claim marks in ``Finding.confirm_runs``).
CONFIRMED_CLAIMS = ("C1", "C2", "C3", "C4")


#: At most this many trials per run are recomputed with certified numbers: trials 0 to
#: CERTIFIED_TRIALS - 1 of the seed's streams, exactly the paper-size run (100 trials a setting).
#: Every trial's draws are keyed by (seed, experiment, trial) and independent of the others, so
#: these are a seeded random sample of a larger run; certifying all of a 10,000-trial run would
#: cost 100 times the paper-size confirmation (arb arithmetic, about 0.1 s per trial and level).
CERTIFIED_TRIALS = 100


def certified_subsample(
    runs: list[dict[str, Any]], limit: int = CERTIFIED_TRIALS
) -> list[dict[str, Any]]:
    """The first ``limit`` trials of each ``monte_carlo`` run (the runs unchanged when shorter)."""
    out = []
    for run in runs:
        trials = int(run["settings"]["trials"])
        if trials <= limit:
            out.append(run)
            continue
        part = {k: v[:limit] for k, v in run.items() if k not in ("seed", "settings")}
        part["seed"] = run["seed"]
        part["settings"] = dict(run["settings"], trials=limit)
        out.append(part)
    return out


def _totals(counts: dict[str, Any], keys: tuple[str, ...]) -> dict[str, int]:
    out = {"compared": 0, "confirmed": 0, "flipped": 0, "undecided": 0, "certified": 0}
    for key in keys:
        for name in out:
            out[name] += int(counts[key][name])
    return out


def _confirmation(runs: list[dict[str, Any]]) -> dict[str, Any]:
    return json_from_confirmation(confirm_monte_carlo(runs))


def confirmation_key(runs: list[dict[str, Any]]) -> str:
    """A digest of the runs a certified recomputation reads (their seeds, settings and every
    array's bytes): two tasks with one key compute the same result. The stability study's
    runs at 1,000 and 10,000 trials certify trials 0-99 (:func:`certified_subsample`), the
    paper-size run's own trials, so each of their recomputations is one the audit has done."""
    digest = hashlib.sha256()
    for run in runs:
        digest.update(dumps_json({"seed": run["seed"], "settings": run["settings"]}).encode())
        for name in sorted(k for k in run if k not in ("seed", "settings")):
            value = np.ascontiguousarray(run[name], dtype=np.float64)
            digest.update(f"{name}{value.shape}".encode())
            digest.update(value.tobytes())
    return digest.hexdigest()


def confirmation_tasks(
    findings: dict[str, Finding],
) -> list[tuple[str, str, str, Callable[[], dict[str, Any]]]]:
    """Every certified recomputation the findings ask for, as ``(claim id, run label, key,
    task)`` (the key from :func:`confirmation_key`).

    The tasks are independent (certified arithmetic holds the GIL, so they run best on
    processes); :func:`apply_confirmation` folds their results, in this order, into the findings.
    """
    out: list[tuple[str, str, str, Callable[[], dict[str, Any]]]] = []
    for cid in CONFIRMED_CLAIMS:
        finding = findings.get(cid)
        if finding is None or not finding.confirm_runs:
            continue
        for label, runs in finding.confirm_runs.items():
            subsample = certified_subsample(runs)
            out.append((cid, label, confirmation_key(subsample), functools.partial(_confirmation, subsample)))
    return out


def apply_confirmation(
    findings: dict[str, Finding], results: dict[tuple[str, str], dict[str, Any]]
) -> None:
    """Add the certified counts ``results[(claim id, run label)]`` (confirmed, flipped,
    certified) to the findings' evidence and summary."""
    for cid in CONFIRMED_CLAIMS:
        finding = findings.get(cid)
        if finding is None or not finding.confirm_runs:
            continue
        per_run: dict[str, Any] = {}  # copies: a result may serve the runs of other trial counts
        totals: dict[str, dict[str, int]] = {}
        screening = {"trials": 0, "sent_to_arb": 0}
        for label, runs in finding.confirm_runs.items():
            counts = copy.deepcopy(results[(cid, label)])
            per_run[label] = counts
            keys = ("per_trial",) if len(runs) == 1 else ("mean", "spread")
            for kind, c in counts.items():
                if kind == "screening":
                    for name in screening:
                        screening[name] += int(c[name])
                    continue
                t = _totals(c, keys)
                acc = totals.setdefault(kind, dict.fromkeys(t, 0))
                for name, value in t.items():
                    acc[name] += value
        finding.evidence["high_precision"] = {
            "runs": per_run,
            "totals": totals,
            "screening": screening,
        }
        what = (
            "per-trial orderings"
            if all(len(r) == 1 for r in finding.confirm_runs.values())
            else "per-level mean and spread orderings"
        )
        trials = max(
            int(r["settings"]["trials"]) for rs in finding.confirm_runs.values() for r in rs
        )
        if trials > CERTIFIED_TRIALS:
            finding.evidence["high_precision"]["subsample"] = {
                "trials": CERTIFIED_TRIALS,
                "of": trials,
                "which": f"trials 0 to {CERTIFIED_TRIALS - 1} of every certified run",
            }
            what += f" (trials 0-{CERTIFIED_TRIALS - 1} of {trials})"
        finding.summary += (
            "; certified recomputation of the "
            + what
            + ": "
            + ", ".join(
                f"{kind} {t['confirmed']}/{t['compared']} confirmed, {t['flipped']} flipped,"
                f" {t['undecided']} undecided, {t['certified']} certified"
                for kind, t in totals.items()
            )
            + f" (arb recomputed {screening['sent_to_arb']} of the {screening['trials']} trials;"
            " the float64 screen's rigorous bounds decided the rest)"
        )


def confirm_findings(
    findings: dict[str, Finding], workers: int | None = None, done: dict[str, Any] | None = None
) -> None:
    """Recompute every marked comparison of the findings with certified condition numbers, and
    add the counts (confirmed, flipped, certified) to their evidence and summary.

    All recomputations are one sweep on local processes (``workers`` at once, default the CPU
    count; 1 runs them one after another in this process). ``done`` (key -> result, filled in
    here) holds the recomputations of earlier calls: one with the same key is not run again.
    """
    done = {} if done is None else done
    todo = confirmation_tasks(findings)
    fresh = {key: task for _, _, key, task in todo if key not in done}
    tasks = list(fresh.values())
    # certified arithmetic holds the GIL: processes, one per core
    results = (
        run_sweep(tasks, local="processes", workers=workers)
        if len(tasks) > 1
        else [t() for t in tasks]
    )
    done.update(zip(fresh, results, strict=True))
    apply_confirmation(findings, {(cid, label): done[key] for cid, label, key, _ in todo})


class LocalConfirmation:
    """The certified recomputations of every run of the claims in this process's sweep
    (:func:`confirm_findings`), each key computed once for all the runs; the interface of
    :class:`selfcal.audit._concurrent.PoolConfirmation`."""

    def __init__(self, workers: int | None = None) -> None:
        self._workers = workers
        self._done: dict[str, Any] = {}

    def submit(self, cid: str, finding: Finding) -> None:
        """Nothing to start: the sweep runs when the findings are folded in."""

    def __call__(self, findings: dict[str, Finding]) -> None:
        confirm_findings(findings, self._workers, self._done)


def ladder_data(cfg: AuditConfig) -> dict[str, Any]:
    """The precision ladder of the C1 setting (same trials at double, 30, 50, 100 digits): the
    first :data:`CERTIFIED_TRIALS` trials when the run has more (mpmath's cost grows with them)."""
    trials = min(cfg.trials, CERTIFIED_TRIALS)
    return precision_ladder(
        cfg.images, trials, cfg.seed, digits=cfg.precision_digits, experiment="C1"
    )


def ladder_markdown(data: dict[str, Any], figure: str) -> str:
    """README section for the ladder, every number read from ``data``."""
    labels = data["precisions"]
    header = "| quantity | " + " | ".join(labels) + " | exact (certified) |"
    rows = [header, "|" + "---|" * (len(labels) + 2)]
    for key, rungs in data["summary"].items():
        exact = data.get("exact", {}).get(key)
        if exact is None:
            exact_text = "-"
        elif all(v == "inf" for v in exact["lower"]):
            exact_text = "+inf (exact null vector)"
        else:
            err = rungs[0].get("max_relative_error")
            exact_text = "finite" + (
                f"; double's max rel. error {err:.2g}" if err is not None else ""
            )
        cells = [f"10^{r['log10_median']:.1f}" for r in rungs]
        rows.append(
            f"| median {key.replace('_', ' ')} | " + " | ".join(cells) + f" | {exact_text} |"
        )
    verdicts = []
    for key, rungs in data["summary"].items():
        steps = [r["median_log10_step"] for r in rungs[1:]]
        moves = max(steps) if steps else 0.0
        verdicts.append(
            f"{key.replace('_', ' ')}: {'grows with the precision (rounding noise)' if moves > 1 else 'stable'}"
            f" (largest median |log10 step| {moves:.2g})"
        )
    return "\n".join(
        [
            "## Precision ladder (C1 setting: exact scales, row-normalised)",
            "",
            f"The same {data['settings']['trials']} trials (seed {data['seed']}) recomputed from the"
            " same draws at each working precision; the exact values are certified arb enclosures.",
            "",
            *rows,
            "",
            "; ".join(verdicts) + ".",
            "",
            f"![precision ladder]({figure})",
            "",
        ]
    )
