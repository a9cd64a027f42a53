"""Atomic, deterministic file output for reports."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["write_text_atomic", "write_json_atomic", "write_figure_atomic", "dumps_json"]


def dumps_json(data: Any) -> str:
    """Canonical JSON: sorted keys, fixed indentation, floats as Python's shortest repr."""
    return json.dumps(data, indent=2, sort_keys=True, allow_nan=False) + "\n"


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename, so
    an interrupted run leaves the previous file whole."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.chmod(tmp, 0o644)  # mkstemp creates 0600; a report is for everyone to read
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
            handle.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json_atomic(path: str | Path, data: Any) -> None:
    write_text_atomic(path, dumps_json(data))


def write_figure_atomic(fig: Any, path: str | Path, dpi: int) -> None:
    """Save a matplotlib figure as PNG without a timestamp or version in its metadata (the same
    data give the same bytes), through a temporary file in the same folder and a rename.

    A figure laid out already (``fig.tight_layout()``) keeps a placeholder layout engine, for
    which ``savefig`` draws the whole figure once more before printing it, to lay it out again;
    the placeholder is dropped, so the figure is drawn once, to the same bytes (a quarter of
    the time of a figure of the report).
    """
    from matplotlib.layout_engine import PlaceHolderLayoutEngine

    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):
        fig.set_layout_engine(None)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        fig.savefig(tmp, format="png", dpi=dpi, metadata={"Software": None})
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; a report is for everyone to read
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
