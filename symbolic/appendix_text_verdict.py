"""The verdict on one statement of the paper's text, and the readers of its printed values.

A :class:`TextVerdict` judges one transcribed text item (:class:`symbolic.appendix.TextItem`)
against the derivation: ``kind`` is ``None`` when the statement agrees, else the discrepancy
kind. The values a judge reads from the printed text (a count, possibly a Chinese numeral, a
rank, a rational scale) are read by :func:`int`, :class:`fractions.Fraction` and regular
expressions only. The judges themselves are in :mod:`symbolic.appendix_text_kruppa` (section 2.1
and the two-view setting of section 3.3) and :mod:`symbolic.appendix_text_quadric` (section 2.2
and the cameras of section 3.3); :mod:`symbolic.appendix_text` dispatches to them.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

from symbolic.appendix import (
    TextItem,
    Transcription,
)
from symbolic.appendix_compare import (
    comparison_from_matrix,
)

__all__ = ["TextVerdict"]


@dataclass(frozen=True)
class TextVerdict:
    """The judgement of one text item: ``kind`` is ``None`` when it agrees with the derivation."""

    item: TextItem
    kind: str | None
    derived: str
    note: str
    evidence: tuple[str, ...]


def _one(values: tuple[int, ...]) -> int | None:
    """The common value of a count over the points, ``None`` when the points disagree."""
    return values[0] if len(set(values)) == 1 else None


def _fmt(values: tuple[int, ...]) -> str:
    v = _one(values)
    return str(v) if v is not None else f"{min(values)}..{max(values)}"


def _yes(flag: bool) -> str:
    return "proved" if flag else "FAILS"


#: Chinese numerals as the text writes small counts ("两个独立二次约束", "五个二次约束").
_NUMERALS = {
    "一": 1,
    "二": 2,
    "两": 2,
    "三": 3,
    "四": 4,
    "五": 5,
    "六": 6,
    "七": 7,
    "八": 8,
    "九": 9,
    "十": 10,
}


def _int_value(item: TextItem, name: str) -> int:
    text = item.value(name)
    if text in _NUMERALS:
        return _NUMERALS[text]
    if re.fullmatch(r"-?[0-9]+", text) is None:
        raise ValueError(f"text item {item.key!r}: expected an integer {name} but got {text!r}")
    return int(text)


def _fraction_value(item: TextItem, name: str) -> Fraction:
    text = item.value(name)
    if re.fullmatch(r"-?[0-9]+(/[1-9][0-9]*)?", text) is None:
        raise ValueError(f"text item {item.key!r}: expected a rational {name} but got {text!r}")
    return Fraction(text)


_Judge = Callable[[TextItem, Transcription], TextVerdict]


def _ok(item: TextItem, derived: str, note: str, *evidence: str) -> TextVerdict:
    return TextVerdict(item, None, derived, note, tuple(evidence))


def _judged(
    item: TextItem, holds: bool, kind: str, derived: str, note: str, *evidence: str
) -> TextVerdict:
    return TextVerdict(item, None if holds else kind, derived, note, tuple(evidence))


def _judge_index_def(letter: str, key: str) -> _Judge:
    def judge(item: TextItem, t: Transcription) -> TextVerdict:
        comparison = comparison_from_matrix(t.matrix(key))
        index = [
            d for d in comparison.discrepancies if d.kind == "symbol" and "monomials" in d.note
        ]
        return _judged(
            item,
            not index,
            "definition",
            f"{letter}_k^{{ij}} = row i, column j of the k-th matrix",
            "",
            f"{comparison.checked} entries of {key} read with this convention; index "
            f"mismatches: {len(index)}",
        )

    return judge
