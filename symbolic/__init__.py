"""Symbolic side of selfcal: the SymPy derivation of both coefficient families and the code
generator that turns it into the batched kernels of ``selfcal._generated``."""

from __future__ import annotations

from pathlib import Path

__all__ = ["check", "generate"]


def generate(output_dir: str | Path | None = None) -> list[Path]:
    """Write the generated kernels into ``output_dir`` (default: ``selfcal/_generated``)."""
    from symbolic import codegen

    return codegen.generate(codegen.DEFAULT_OUTPUT_DIR if output_dir is None else output_dir)


def check(output_dir: str | Path | None = None) -> list[str]:
    """Unified diff between the committed kernels and the derivation; empty when current."""
    from symbolic import codegen

    return codegen.check(codegen.DEFAULT_OUTPUT_DIR if output_dir is None else output_dir)
