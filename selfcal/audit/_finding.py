"""The record of one audit experiment: a claim of the paper (C1..C14) or a finding beyond it.

A :class:`Finding` holds the verdict, a one-line summary built from the numbers, the JSON
evidence that decides it and raw per-trial tables (written as CSV for re-plotting). The
experiments fill it in; :mod:`selfcal.audit._render` only reads it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["Finding", "fmt_count", "fmt_g", "fmt_pct", "fmt_rate", "fmt_interval"]


@dataclass
class Finding:
    """The outcome of one experiment (a claim C1..C14, or a finding beyond the paper)."""

    id: str
    title: str
    claim: str
    verdict: str
    summary: str
    evidence: dict[str, Any]
    raw: dict[str, dict[str, Any]] = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)
    #: monte_carlo runs whose comparisons the precision stage re-does (label -> runs; one run:
    #: per-trial orderings, several: per-level summaries). Not serialised.
    confirm_runs: dict[str, list[dict[str, Any]]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "title": self.title,
            "claim": self.claim,
            "verdict": self.verdict,
            "summary": self.summary,
            "evidence": self.evidence,
            "figures": list(self.figures),
        }


def fmt_g(x: float) -> str:
    """A number to three significant digits, for summaries."""
    return f"{x:.3g}"


def fmt_pct(x: float) -> str:
    """A fraction as a whole percentage, for summaries."""
    return f"{100 * x:.0f} %"


def fmt_rate(x: float) -> str:
    """A rate or a bound on one as a percentage that never rounds to 0: whole percent from 1 %
    up, two significant digits below ("0.03 %" for 3 in 10,000)."""
    if x >= 0.01 or x == 0:
        return fmt_pct(x)
    return f"{100 * x:.2g} %"


def fmt_count(n: int, one: str, many: str) -> str:
    """``n`` with its noun: "1 geometry", "20 geometries"."""
    return f"{n} {one if n == 1 else many}"


def fmt_interval(interval: list[float] | tuple[float, float] | None, digits: int = 2) -> str:
    """A confidence interval of a share or statistic, for summaries: "95 % CI 0.40-0.60"
    (None: no resample defines the statistic, e.g. every trial failed)."""
    if interval is None:
        return "no interval: the statistic is undefined in every resample"
    low, high = interval
    if 0 <= low and high <= 1:
        return f"95 % CI {low:.{digits}f}-{high:.{digits}f}"
    return f"95 % CI {low:.{digits + 1}g} to {high:.{digits + 1}g}"
