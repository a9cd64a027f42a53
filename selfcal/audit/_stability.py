"""Verdict stability: every claim C1..C14 judged again at other trial counts.

The paper decides every claim on 100 trials per setting. Trial ``j``'s draws are keyed by
(seed, experiment, j) (:mod:`selfcal._random`), so a run of N trials contains the first 100 trials
of the paper-size run: a table of the verdicts at 100, 1,000 and 10,000 trials shows which
verdict rests on the small sample (a claim "in every trial" that holds at 100 and fails at
10,000) and which does not. The findings beyond the paper (B1..) keep their own trial counts.

The report's headline (its bottom line and summary) gives each claim's verdict at the largest
trial count the audit ran (:func:`headline_verdicts`), and beside it the verdict at the paper's
100 trials where the two differ: a verdict that more trials overturn is not a headline.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import Any

from selfcal.audit._config import CLAIM_IDS, AuditConfig
from selfcal.audit._finding import Finding

__all__ = [
    "PAPER_TRIALS",
    "DEFAULT_TRIAL_COUNTS",
    "headline_verdicts",
    "trial_counts_from_text",
    "study_trial_counts",
    "stability_data",
    "stability_markdown",
    "stability_flag",
    "claims_and_stability",
]


#: The paper's trial count (sections 4 and 5): the headline's reference count when it was run.
PAPER_TRIALS = 100

#: The study of a default audit: the paper's count, then ten and a hundred times as many. The
#: headline gives the verdicts at 10,000 trials (a "never" or "every trial" claim tested on
#: 10,000 trials per setting, a share's interval about +-1 %), and flags those that 100 or
#: 1,000 trials decide otherwise.
DEFAULT_TRIAL_COUNTS = (PAPER_TRIALS, 10 * PAPER_TRIALS, 100 * PAPER_TRIALS)


def headline_verdicts(
    findings: Mapping[str, Finding], trials: int, stability: Mapping[str, Any] | None
) -> dict[str, dict[str, Any]]:
    """Per claim, the verdict the headline gives: the one at the largest trial count the audit
    ran (``trials``, the report's own run, and the counts of the stability study), with its
    deciding sentence, and the verdict at the reference count (the paper's :data:`PAPER_TRIALS`
    if it was run, else the smallest count) for printing beside it where it differs.

    Returns
    -------
    dict
        claim id -> ``{"trials", "verdict", "deciding", "reference_trials",
        "reference_verdict", "differs"}``, for every claim of ``findings``.
    """
    rows: dict[str, dict[int, tuple[str, str]]] = {}
    for cid, finding in findings.items():
        deciding = finding.evidence.get("deciding", {})
        rows[cid] = {trials: (finding.verdict, str(deciding.get("text", finding.summary)))}
    for claim in (stability or {}).get("claims", []):
        if claim["id"] in rows:
            for row in claim["rows"]:
                rows[claim["id"]].setdefault(int(row["trials"]), (row["verdict"], row["deciding"]))
    out = {}
    for cid, by_count in rows.items():
        top = max(by_count)
        reference = PAPER_TRIALS if PAPER_TRIALS in by_count else min(by_count)
        verdict, deciding = by_count[top]
        out[cid] = {
            "trials": top,
            "verdict": verdict,
            "deciding": deciding,
            "reference_trials": reference,
            "reference_verdict": by_count[reference][0],
            "differs": by_count[reference][0] != verdict,
        }
    return out


def study_trial_counts(text: str | None, *, quick: bool, claims: bool) -> tuple[int, ...]:
    """The trial counts of a run's study: those of ``--stability`` (``text``, "none" for no
    study), else :data:`DEFAULT_TRIAL_COUNTS` where the run judges claims and is not a smoke
    test (``--quick``), else none."""
    if text is not None:
        return trial_counts_from_text(text)
    return DEFAULT_TRIAL_COUNTS if claims and not quick else ()


def trial_counts_from_text(text: str) -> tuple[int, ...]:
    """``"100,1000,10000"`` -> ``(100, 1000, 10000)``: distinct integers >= 2, ascending;
    ``"none"`` -> ``()`` (no study)."""
    if text.strip().lower() == "none":
        return ()
    try:
        counts = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(
            f"--stability: expected comma-separated trial counts such as 100,1000 but got {text!r}"
        ) from None
    if not counts:
        raise ValueError(f"--stability: expected at least one trial count but got {text!r}")
    bad = [n for n in counts if n < 2]
    if bad:
        # the intervals and spreads of a verdict need two trials at least
        raise ValueError(f"--stability: expected trial counts >= 2 but got {bad[0]}")
    return tuple(sorted(set(counts)))


def _numbers(value: Any, path: str = "") -> dict[str, float]:
    """The numeric leaves of a deciding record, by dotted path (the text left out)."""
    out: dict[str, float] = {}
    if isinstance(value, Mapping):
        for key, item in value.items():
            if key != "text":
                out.update(_numbers(item, f"{path}.{key}" if path else str(key)))
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            out.update(_numbers(item, f"{path}[{i}]"))
    elif isinstance(value, bool):
        return out
    elif isinstance(value, int | float):
        out[path] = float(value)
    return out


def stability_data(seed: int, runs: Sequence[tuple[int, Mapping[str, Finding]]]) -> dict[str, Any]:
    """The verdict and deciding record of every claim at every trial count (JSON-safe).

    Parameters
    ----------
    seed : int
    runs : sequence of (trials, findings)
        The findings of :func:`selfcal.audit.run_claims` at each trial count, ascending.
    """
    counts = [n for n, _ in runs]
    claims = []
    for cid in CLAIM_IDS:
        rows = []
        for trials, findings in runs:
            finding = findings.get(cid)
            if finding is None:
                continue
            deciding = finding.evidence.get("deciding", {})
            rows.append(
                {
                    "trials": trials,
                    "verdict": finding.verdict,
                    "deciding": str(deciding.get("text", finding.summary)),
                    "numbers": _numbers(deciding),
                }
            )
        if rows:
            verdicts = [r["verdict"] for r in rows]
            claims.append({"id": cid, "rows": rows, "changes": len(set(verdicts)) > 1})
    return {"seed": seed, "trial_counts": counts, "claims": claims}


def stability_markdown(data: Mapping[str, Any]) -> str:
    """stability.md: the verdict table, then each claim's deciding sentence at each count."""
    counts = data["trial_counts"]
    head = "| claim | " + " | ".join(f"{n} trials" for n in counts) + " | changes |"
    lines = [
        "# Verdict stability",
        "",
        f"Seed {data['seed']}; the claims judged again at {', '.join(map(str, counts))} trials"
        " per setting (trial j's draws are keyed by seed, experiment and j, so every run holds"
        " the smaller runs' trials). Numbers: `stability.json`.",
        "",
        head,
        "|---|" + "---|" * len(counts) + "---|",
    ]
    for claim in data["claims"]:
        by_n = {r["trials"]: r["verdict"] for r in claim["rows"]}
        cells = " | ".join(f"**{by_n[n]}**" if n in by_n else "-" for n in counts)
        lines.append(f"| {claim['id']} | {cells} | {'yes' if claim['changes'] else 'no'} |")
    lines.append("")
    for claim in data["claims"]:
        lines.append(f"## {claim['id']}")
        lines.append("")
        for row in claim["rows"]:
            lines.append(f"- {row['trials']} trials, **{row['verdict']}**: {row['deciding']}")
        lines.append("")
    return "\n".join(lines)


def stability_flag(data: Mapping[str, Any] | None) -> str:
    """The bottom line's sentence on verdicts that change with the trial count ("" if none ran)."""
    if not data:
        return ""
    counts = ", ".join(map(str, data["trial_counts"]))
    changed = [c for c in data["claims"] if c["changes"]]
    if not changed:
        return (
            f"Every verdict is the same at {counts} trials per setting"
            " ([stability.md](stability.md)).\n"
        )
    parts = []
    for claim in changed:
        steps = " -> ".join(f"{r['verdict']} at {r['trials']}" for r in claim["rows"])
        parts.append(f"{claim['id']} ({steps})")
    return (
        f"**Verdicts that change with the trial count** ({counts} trials per setting,"
        f" [stability.md](stability.md)): {'; '.join(parts)}.\n"
    )


def claims_and_stability(
    cfg: AuditConfig,
    counts: Sequence[int],
    claims_at: Callable[[AuditConfig], dict[str, Finding]],
    *,
    concurrent: bool = False,
) -> tuple[dict[str, Finding], dict[str, Any] | None]:
    """The claims at ``cfg.trials`` and the study of ``counts`` (None without counts): each
    trial count measured once by ``claims_at(config)``.

    ``concurrent`` measures the counts at once, each in a thread of this process, the largest
    first: ``claims_at`` must then send its work to a pool and be safe to call from several
    threads. A claim's sweep waits for its points on the pool, and a count's claims follow one
    another, so the counts side by side keep the pool's queue filled while each thread waits
    or computes its statistics. The findings are the same either way: every draw is keyed by
    (seed, experiment, trial) and the runs share no state.
    """
    wanted = sorted(set(counts) | {cfg.trials}, reverse=True)
    if concurrent and len(wanted) > 1:
        with ThreadPoolExecutor(max_workers=len(wanted), thread_name_prefix="claims") as threads:
            futures = {n: threads.submit(claims_at, replace(cfg, trials=n)) for n in wanted}
            measured = {n: future.result() for n, future in futures.items()}
    else:
        measured = {cfg.trials: claims_at(cfg)}
        for n in wanted:
            if n not in measured:
                measured[n] = claims_at(replace(cfg, trials=n))
    findings = measured[cfg.trials]
    if not counts:
        return findings, None
    return findings, stability_data(cfg.seed, [(n, measured[n]) for n in counts])
