"""Confirmation of the paper's double-precision comparisons by certified numbers.

Claims C1-C4 compare the condition numbers of Kruppa's A(s) and the quadric's B(s') in
double precision, per trial and through the means and spreads over the trials (section 4,
figs. 1 and 2). :func:`confirm_monte_carlo` recomputes every comparison of a double run with
the certified tier (:mod:`selfcal.precise._arb`) and counts what is confirmed, what flips,
and what is certified (:class:`OrderingCounts`); :func:`json_from_confirmation` writes the
counts for the audit report.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal.precise._arb import (
    CERTIFY_MAX_PREC,
    CERTIFY_PREC,
    CERTIFY_RTOL,
    ConditionEnclosure,
    Statistic,
    certify_order,
    summary_enclosure,
)
from selfcal.precise._certified import monte_carlo_certified, monte_carlo_screened
from selfcal.precise._chain import _SIMULATE_MOTION, KINDS, METHODS, _names

__all__ = [
    "OrderingCounts",
    "confirm_orderings",
    "confirm_summaries",
    "confirm_monte_carlo",
    "json_from_confirmation",
]


@dataclass(frozen=True)
class OrderingCounts:
    """How the orderings of a double-precision comparison fare at high precision.

    The comparison is "second > first" (for the audit: first = Kruppa's A, second = the
    quadric's B). Each item (a trial, or a noise level's summary) has an order in double
    (+1: second larger, -1: first larger, 0: equal or not a number), an order from the
    certified recomputation (the certified order where the intervals are disjoint, else the
    order of the interval midpoints when both are finite, else 0), and a certified order
    (:func:`certify_order`).

    Attributes
    ----------
    compared : int
        Items.
    confirmed, flipped : int
        Items whose high-precision order equals / is opposite to the double one (both non-0).
    undecided : int
        Items with a double order or a high-precision order of 0 (e.g. two exact infinities:
        the plain condition numbers of two matrices with exact null vectors are not ordered).
    certified : int
        Items whose order is certified (disjoint intervals), in either direction.
    certified_confirmed, certified_flipped : int
        Certified items whose certified order equals / is opposite to the double one.
    second_larger_double, second_larger_certified : int
        Items where double says second > first / where that is certified.
    double, precise, certified_order : ndarray of int8 (items,)
        The three orders of every item.
    """

    compared: int
    confirmed: int
    flipped: int
    undecided: int
    certified: int
    certified_confirmed: int
    certified_flipped: int
    second_larger_double: int
    second_larger_certified: int
    double: NDArray[np.int8]
    precise: NDArray[np.int8]
    certified_order: NDArray[np.int8]

    @classmethod
    def from_orders(cls, double: Any, precise: Any, certified: Any) -> OrderingCounts:
        d = np.asarray(double, dtype=np.int8).ravel()
        p = np.asarray(precise, dtype=np.int8).ravel()
        c = np.asarray(certified, dtype=np.int8).ravel()
        both = (d != 0) & (p != 0)
        return cls(
            compared=int(d.size),
            confirmed=int(np.sum(both & (d == p))),
            flipped=int(np.sum(both & (d == -p))),
            undecided=int(np.sum(~both)),
            certified=int(np.sum(c != 0)),
            certified_confirmed=int(np.sum((c != 0) & (c == d))),
            certified_flipped=int(np.sum((c != 0) & (c == -d))),
            second_larger_double=int(np.sum(d > 0)),
            second_larger_certified=int(np.sum(c > 0)),
            double=d,
            precise=p,
            certified_order=c,
        )

    def to_json(self) -> dict[str, Any]:
        """The counts, and the (flat) indices of the flipped and of the undecided items."""
        both = (self.double != 0) & (self.precise != 0)
        return {
            "compared": self.compared,
            "confirmed": self.confirmed,
            "flipped": self.flipped,
            "undecided": self.undecided,
            "certified": self.certified,
            "certified_confirmed": self.certified_confirmed,
            "certified_flipped": self.certified_flipped,
            "second_larger_double": self.second_larger_double,
            "second_larger_certified": self.second_larger_certified,
            "flipped_items": np.flatnonzero(both & (self.double == -self.precise)).tolist(),
            "undecided_items": np.flatnonzero(~both).tolist(),
        }


def _order(first: NDArray[np.float64], second: NDArray[np.float64]) -> NDArray[np.int8]:
    """+1 where second > first, -1 where second < first, 0 otherwise (ties, NaN, inf = inf)."""
    with np.errstate(invalid="ignore"):
        return np.where(second > first, 1, np.where(second < first, -1, 0)).astype(np.int8)


def _precise_order(first: ConditionEnclosure, second: ConditionEnclosure) -> tuple[Any, Any]:
    certified = certify_order(second, first)
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(first.upper) & np.isfinite(second.upper)
        mid = np.where(finite, _order(first.midpoint, second.midpoint), 0)
    return np.where(certified != 0, certified, mid).astype(np.int8), certified


def confirm_orderings(
    double_first: Any, double_second: Any, first: ConditionEnclosure, second: ConditionEnclosure
) -> OrderingCounts:
    """Recount per-item comparisons "second > first" of double values against certified ones.

    Parameters
    ----------
    double_first, double_second : array_like of float64, shape (...)
        The double-precision condition numbers (e.g. :func:`selfcal.monte_carlo`'s
        ``kruppa_effective`` and ``quadric_effective``).
    first, second : ConditionEnclosure, shape (...)
        The certified intervals of the same items (:func:`monte_carlo_certified`).
    """
    df = np.asarray(double_first, dtype=np.float64)
    ds = np.asarray(double_second, dtype=np.float64)
    for name, value, enc in (("double_first", df, first), ("double_second", ds, second)):
        if value.shape != enc.lower.shape:
            raise ValueError(
                f"{name}: expected shape {enc.lower.shape} (that of its enclosure) but got {value.shape}"
            )
    precise, certified = _precise_order(first, second)
    return OrderingCounts.from_orders(_order(df, ds), precise, certified)


def _double_summary(x: NDArray[np.float64], statistic: Statistic) -> NDArray[np.float64]:
    with np.errstate(invalid="ignore", over="ignore"):
        return np.mean(x, axis=-1) if statistic == "mean" else np.std(x, axis=-1, ddof=1)


def confirm_summaries(
    double_first: Any,
    double_second: Any,
    first: ConditionEnclosure,
    second: ConditionEnclosure,
    statistic: Statistic = "mean",
) -> OrderingCounts:
    """Recount per-level summary comparisons ("the mean (or spread) of second is larger").

    Parameters
    ----------
    double_first, double_second : array_like of float64, shape (levels, trials)
        Double-precision condition numbers, one row per noise level.
    first, second : ConditionEnclosure, shape (levels, trials)
        Their certified intervals.
    statistic : {"mean", "std"}
        Which summary; see :func:`summary_enclosure`. The double summary is ``np.mean`` or
        ``np.std(ddof=1)`` over the trials.
    """
    df = np.asarray(double_first, dtype=np.float64)
    ds = np.asarray(double_second, dtype=np.float64)
    for name, value, enc in (("double_first", df, first), ("double_second", ds, second)):
        if value.shape != enc.lower.shape or value.ndim != 2:
            raise ValueError(
                f"{name}: expected shape (levels, trials) = {enc.lower.shape} (that of its"
                f" enclosure) but got {value.shape}"
            )
    summaries = [
        ConditionEnclosure(
            *summary_enclosure(enc, statistic), np.zeros(df.shape[0], dtype=np.int64)
        )
        for enc in (first, second)
    ]
    precise, certified = _precise_order(summaries[0], summaries[1])
    order = _order(_double_summary(df, statistic), _double_summary(ds, statistic))
    return OrderingCounts.from_orders(order, precise, certified)


def json_from_confirmation(result: Mapping[str, Any]) -> dict[str, Any]:
    """The counts of :func:`confirm_monte_carlo`'s result, JSON-ready (kind -> per_trial,
    per_level, mean, spread as :meth:`OrderingCounts.to_json`; the certified runs left out)."""
    out: dict[str, Any] = {}
    for kind, entry in result.items():
        if kind == "certified":
            continue
        if kind == "screening":
            out[kind] = dict(entry)
            continue
        out[kind] = {
            name: [c.to_json() for c in value] if isinstance(value, list) else value.to_json()
            for name, value in entry.items()
        }
    return out


def _stack_enclosures(items: Sequence[ConditionEnclosure]) -> ConditionEnclosure:
    return ConditionEnclosure(
        np.stack([e.lower for e in items]),
        np.stack([e.upper for e in items]),
        np.stack([e.prec for e in items]),
    )


def confirm_monte_carlo(
    results: Sequence[Mapping[str, Any]],
    *,
    first: str = "kruppa",
    second: str = "quadric",
    kinds: Sequence[str] | None = None,
    prec: int = CERTIFY_PREC,
    max_prec: int = CERTIFY_MAX_PREC,
    rtol: float = CERTIFY_RTOL,
    certified: Sequence[Mapping[str, Any]] | None = None,
    screen: bool = True,
) -> dict[str, Any]:
    """Recompute every comparison of double-precision Monte Carlo runs with certified numbers.

    Parameters
    ----------
    results : sequence of dict
        :func:`selfcal.monte_carlo` outputs, one per noise level (e.g. the 15 levels of fig. 2,
        or one exact-scale run for fig. 1), each with the same number of trials. Each is redone
        by :func:`monte_carlo_certified` from its own ``"settings"`` and ``"seed"``, so the
        trials are exactly the double run's.
    first, second : {"kruppa", "quadric"}
        The comparison is "cond(second) > cond(first)".
    kinds : sequence of str, optional
        Kinds to confirm; default those of the runs.
    certified : sequence of dict, optional
        Already computed :func:`monte_carlo_certified` outputs matching ``results`` (reused,
        not recomputed).
    screen : bool
        First enclose every trial with the float64 screen (:func:`monte_carlo_screened`:
        rigorous, wider intervals from one SVD per matrix), and recompute with arb only the
        trials that some comparison needs: a per-trial ordering the screen leaves undecided,
        or every trial of a level whose mean or spread it leaves undecided (trials whose
        intervals are exactly ``[inf, inf]`` are never sent: arb gives the same). Every
        interval is rigorous either way; with ``screen=False`` arb encloses every trial.

    Returns
    -------
    dict
        kind -> ``{"per_trial": OrderingCounts over all levels and trials, "per_level":
        [OrderingCounts of each level's trials], "mean": OrderingCounts over the levels,
        "spread": OrderingCounts over the levels}`` (summaries need >= 2 trials); plus
        ``"certified"``: the certified outputs, for reuse.
    """
    if isinstance(results, Mapping) or not isinstance(results, Sequence) or not results:
        raise ValueError(
            f"results: expected a non-empty sequence of monte_carlo outputs but got {type(results).__name__}"
        )
    for role, method in (("first", first), ("second", second)):
        if method not in METHODS:
            raise ValueError(f"{role}: expected one of {list(METHODS)} but got {method!r}")
    if first == second:
        raise ValueError(
            f"second: expected a method other than first ({first!r}) but got {second!r}"
        )
    for i, r in enumerate(results):
        if not isinstance(r, Mapping) or "settings" not in r or "seed" not in r:
            raise ValueError(
                f"results[{i}]: expected a monte_carlo output with 'settings' and 'seed'"
            )
    trials = {int(r["settings"]["trials"]) for r in results}
    if len(trials) != 1:
        raise ValueError(
            f"results: expected runs with the same number of trials but got {sorted(trials)}"
        )
    kinds = _names(
        list(kinds) if kinds is not None else list(results[0]["settings"]["kinds"]), "kinds", KINDS
    )
    total = sum(int(r["settings"]["trials"]) for r in results)
    if certified is None:
        keywords = [_certified_keywords(r, kinds, first, second) for r in results]
        if screen:
            screened = [monte_carlo_screened(**kw, prec=prec) for kw in keywords]
            need = _trials_to_certify(screened, kinds, first, second)
            certified = []
            for kw, run, wanted in zip(keywords, screened, need, strict=True):
                certified.append(
                    _merged(
                        run,
                        monte_carlo_certified(
                            **kw,
                            prec=prec,
                            max_prec=max_prec,
                            rtol=rtol,
                            only=np.flatnonzero(wanted),
                        )
                        if wanted.any()
                        else None,
                        wanted,
                    )
                )
            sent = int(sum(int(w.sum()) for w in need))
        else:
            certified = [
                monte_carlo_certified(**kw, prec=prec, max_prec=max_prec, rtol=rtol)
                for kw in keywords
            ]
            sent = total
        screening = {"trials": total, "sent_to_arb": sent, "screened": bool(screen)}
    elif len(certified) != len(results):
        raise ValueError(
            f"certified: expected {len(results)} outputs (one per run) but got {len(certified)}"
        )
    else:
        screening = {"trials": total, "sent_to_arb": 0, "screened": False}
    out: dict[str, Any] = {}
    for kind in kinds:
        key_f, key_s = f"{first}_{kind}", f"{second}_{kind}"
        df = np.stack([np.asarray(r[key_f], dtype=np.float64) for r in results])
        ds = np.stack([np.asarray(r[key_s], dtype=np.float64) for r in results])
        ef = _stack_enclosures([c[key_f] for c in certified])
        es = _stack_enclosures([c[key_s] for c in certified])
        entry: dict[str, Any] = {
            "per_trial": confirm_orderings(df, ds, ef, es),
            "per_level": [
                confirm_orderings(df[i], ds[i], ef[i], es[i]) for i in range(len(results))
            ],
        }
        if df.shape[1] >= 2:
            entry["mean"] = confirm_summaries(df, ds, ef, es, "mean")
            entry["spread"] = confirm_summaries(df, ds, ef, es, "std")
        out[kind] = entry
    out["certified"] = list(certified)
    out["screening"] = screening
    return out


def _certified_keywords(
    run: Mapping[str, Any], kinds: Sequence[str], first: str, second: str
) -> dict[str, Any]:
    """The arguments of :func:`monte_carlo_certified` that redo ``run``'s trials."""
    st = dict(run["settings"])
    missing = [k for kind in kinds for k in (f"{first}_{kind}", f"{second}_{kind}") if k not in run]
    if missing:
        raise ValueError(f"results: expected keys {missing} in every run (its kinds and methods)")
    return dict(
        n_images=int(st["n_images"]),
        trials=int(st["trials"]),
        seed=int(run["seed"]),
        experiment=st["experiment"],
        scale_noise=st["scale_noise"],
        noise_law=st["noise_law"],
        normalize=st["normalize"],
        kinds=kinds,
        methods=(first, second),
        first_trial=int(st.get("first_trial", 0)),
        **{k: st[k] for k in _SIMULATE_MOTION if k in st},
    )


def _settled(enc: ConditionEnclosure) -> NDArray[np.bool_]:
    """Intervals that no precision narrows: exactly ``[inf, inf]`` (or a point)."""
    return np.asarray(enc.lower == enc.upper, dtype=bool)


def _trials_to_certify(
    screened: Sequence[Mapping[str, Any]], kinds: Sequence[str], first: str, second: str
) -> list[NDArray[np.bool_]]:
    """Per run, the trials whose screened intervals leave a comparison undecided: its own
    ordering, or the mean or spread of its level (then every unsettled trial of the level)."""
    levels, trials = len(screened), int(screened[0]["settings"]["trials"])
    need = np.zeros((levels, trials), dtype=bool)
    for kind in kinds:
        ef = _stack_enclosures([c[f"{first}_{kind}"] for c in screened])
        es = _stack_enclosures([c[f"{second}_{kind}"] for c in screened])
        unsettled = ~(_settled(ef) & _settled(es))
        need |= (certify_order(es, ef) == 0) & unsettled
        if trials >= 2:
            for statistic in ("mean", "std"):
                summaries = [
                    ConditionEnclosure(
                        *summary_enclosure(e, statistic), np.zeros(levels, dtype=np.int64)
                    )
                    for e in (ef, es)
                ]
                open_level = certify_order(summaries[1], summaries[0]) == 0
                need |= open_level[:, None] & unsettled
    return list(need)


def _merged(
    screened: Mapping[str, Any], certified: Mapping[str, Any] | None, wanted: NDArray[np.bool_]
) -> dict[str, Any]:
    """The screened run with the trials ``wanted`` replaced by their arb intervals."""
    if certified is None:
        return dict(screened)
    out = dict(screened)
    for key, enc in screened.items():
        if isinstance(enc, ConditionEnclosure):
            arb = certified[key]
            out[key] = ConditionEnclosure(
                np.where(wanted, arb.lower, enc.lower),
                np.where(wanted, arb.upper, enc.upper),
                np.where(wanted, arb.prec, enc.prec),
            )
    out["settings"] = {**screened["settings"], "sent_to_arb": int(wanted.sum())}
    return out
