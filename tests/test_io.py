"""Atomic, deterministic report files (selfcal._io): a figure is written to the bytes that
``savefig`` gives, drawn once, and a write that fails leaves the previous file whole."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.layout_engine import ConstrainedLayoutEngine  # noqa: E402

from selfcal._io import write_figure_atomic, write_text_atomic  # noqa: E402

DPI = 80


def _laid_out_figure() -> plt.Figure:
    fig, axes = plt.subplots(1, 2, figsize=(6, 3))
    x = np.linspace(1.0, 10.0, 50)
    axes[0].semilogy(x, np.exp(x), ".-", label="exp")
    axes[1].plot(x, np.sin(x))
    axes[0].legend()
    fig.suptitle("a figure laid out before it is saved")
    fig.tight_layout()
    return fig


def _draws(fig: plt.Figure) -> list[object]:
    seen: list[object] = []
    fig.canvas.mpl_connect("draw_event", seen.append)
    return seen


def test_a_laid_out_figure_is_drawn_once_to_the_bytes_savefig_writes(tmp_path: Path) -> None:
    reference = _laid_out_figure()
    reference_draws = _draws(reference)
    buffer = io.BytesIO()
    reference.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    plt.close(reference)
    fig = _laid_out_figure()
    draws = _draws(fig)
    write_figure_atomic(fig, tmp_path / "figure.png", DPI)
    plt.close(fig)
    assert (tmp_path / "figure.png").read_bytes() == buffer.getvalue()
    assert len(draws) == 1
    # the control: savefig alone draws a laid-out figure twice
    assert len(reference_draws) == 2


def test_a_figure_with_a_layout_engine_keeps_it(tmp_path: Path) -> None:
    fig, ax = plt.subplots(figsize=(3, 2), layout="constrained")
    ax.plot([0, 1], [1, 0])
    write_figure_atomic(fig, tmp_path / "constrained.png", DPI)
    assert isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)
    plt.close(fig)
    assert (tmp_path / "constrained.png").stat().st_size > 0


def test_a_failed_write_leaves_the_previous_file_whole(tmp_path: Path) -> None:
    path = tmp_path / "report.md"
    write_text_atomic(path, "previous\n")

    # a write that fails half-way: the text is not a str
    with pytest.raises(TypeError):
        write_text_atomic(path, 1)  # type: ignore[arg-type]
    assert path.read_text() == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["report.md"]
