"""Rendering of the beyond-the-paper data: CSV / NPZ raw data, PNG figures, Markdown. Reads data
only; computes nothing that a finding depends on."""

from __future__ import annotations

import io
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from selfcal._figure_ticks import readable_log_ticks
from selfcal._io import write_figure_atomic, write_text_atomic

#: Resolution of the PNG figures: readable axes at screen size, quick to render.
FIGURE_DPI = 80

__all__ = ["write_trials_csv", "write_rows_csv", "write_npz", "save_figure", "fmt"]


def fmt(value: Any, digits: int = 3) -> str:
    """A number for a report: ``digits`` significant digits, "n/a" for None / NaN."""
    if value is None:
        return "n/a"
    if isinstance(value, str):
        return value
    v = float(value)
    if not np.isfinite(v):
        return "n/a" if np.isnan(v) else ("inf" if v > 0 else "-inf")
    return f"{v:.{digits}g}"


def _cell(v: Any) -> str:
    if isinstance(v, bool | np.bool_):
        return "1" if v else "0"
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        return repr(float(v))
    return str(v)


def write_trials_csv(path: Path, data: dict[str, Any]) -> None:
    """One row per (level, trial), one column per per-trial array of ``data`` (sorted names)."""
    cols = sorted(k for k, v in data.items() if isinstance(v, np.ndarray))
    n = len(data[cols[0]])
    lines = [",".join(cols)]
    for r in range(n):
        lines.append(",".join(_cell(data[c][r]) for c in cols))
    write_text_atomic(path, "\n".join(lines) + "\n")


def write_rows_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    cols = sorted({k for r in rows for k in r})
    lines = [",".join(cols)] + [",".join(_cell(r.get(c, "")) for c in cols) for r in rows]
    write_text_atomic(path, "\n".join(lines) + "\n")


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """An ``.npz`` readable by ``numpy.load``, byte-identical for identical arrays (fixed zip
    timestamps, sorted names), written atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
            for name in sorted(arrays):
                buf = io.BytesIO()
                np.lib.format.write_array(buf, np.asarray(arrays[name]), allow_pickle=False)
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                z.writestr(info, buf.getvalue())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_figure(fig: Any, path: Path) -> None:
    """PNG without a timestamp or version in its metadata, written atomically; readable tick
    labels on its logarithmic axes."""
    readable_log_ticks(fig)
    write_figure_atomic(fig, path, FIGURE_DPI)
