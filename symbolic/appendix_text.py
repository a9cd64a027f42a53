"""Checks of the statements of the paper's text (sections 2.1.1, 2.2 and 4) against the proofs.

Every transcribed text item (:class:`symbolic.appendix.TextItem`: an equation, a count, a
name, a value of the simulation setting) is judged by one ``_judge_*`` function against the
symbolic proofs and exact counts of :mod:`symbolic.appendix_proofs` or the matrix comparison
of :mod:`symbolic.appendix_compare`: the Kruppa statements in :mod:`symbolic.appendix_text_kruppa`,
the absolute-dual-quadric statements in :mod:`symbolic.appendix_text_quadric`.
:func:`verdict_from_text_item` returns the :class:`TextVerdict`
(:mod:`symbolic.appendix_text_verdict`; ``kind`` ``None`` when the statement agrees, else the
discrepancy kind).
"""

from __future__ import annotations

from symbolic.appendix import TRANSCRIPTION, TextItem, Transcription
from symbolic.appendix_text_kruppa import KRUPPA_JUDGES
from symbolic.appendix_text_quadric import QUADRIC_JUDGES
from symbolic.appendix_text_verdict import TextVerdict, _Judge

__all__ = [
    "TextVerdict",
    "verdict_from_text_item",
]


#: The judge of every text item, by its key.
_JUDGES: dict[str, _Judge] = {**KRUPPA_JUDGES, **QUADRIC_JUDGES}


def verdict_from_text_item(
    item: TextItem, transcription: Transcription = TRANSCRIPTION
) -> TextVerdict:
    """Judge one text item against the symbolic proofs and the counts."""
    if item.key not in _JUDGES:
        raise ValueError(f"expected a text item key among {sorted(_JUDGES)} but got {item.key!r}")
    return _JUDGES[item.key](item, transcription)
