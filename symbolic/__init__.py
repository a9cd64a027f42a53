"""Symbolic side of selfcal: the SymPy derivation of both coefficient families and the code
generators that print it for every target (``selfcal._generated`` for NumPy,
``selfcal._generated_xp`` for array-API libraries, ``kernels/c`` for C and C++,
``selfcal._generated_chain`` for the fused Monte Carlo chain), all through one printing layer
(``symbolic._printing``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

__all__ = ["check", "generate"]


def generate(root: str | Path | None = None, targets: Sequence[str] | None = None) -> list[Path]:
    """Write the generated kernels of every target (or of ``targets``) under ``root`` (default:
    the repository)."""
    from symbolic import codegen

    return codegen.generate(codegen.ROOT if root is None else root, targets)


def check(root: str | Path | None = None, targets: Sequence[str] | None = None) -> list[str]:
    """Unified diff between the committed kernels and the derivation; empty when current."""
    from symbolic import codegen

    return codegen.check(codegen.ROOT if root is None else root, targets)
