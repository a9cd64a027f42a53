"""The precision ladder: claim C1's exact-scale setting at double, 30, 50 and 100 digits.

Which of the paper's double-precision numbers (section 4 (1), fig. 1) mean anything? The
same trials are recomputed at each rung of working precision (:mod:`selfcal.precise._mp`)
and enclosed by certified intervals (:mod:`selfcal.precise._arb`): a number that means
something converges up the ladder, one that measures rounding grows with the precision.
:func:`precision_ladder` computes the data, :func:`plot_precision_ladder` only reads it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from selfcal._linalg import condition_number, row_normalize
from selfcal._matrices import kruppa_matrix, quadric_matrix
from selfcal._simulate import simulate
from selfcal.precise._arb import ConditionEnclosure
from selfcal.precise._certified import monte_carlo_certified
from selfcal.precise._chain import KINDS, METHODS, _digits, _json_floats, _names
from selfcal.precise._mp import monte_carlo_precise

__all__ = ["LADDER_DIGITS", "precision_ladder", "plot_precision_ladder"]

#: The precisions of the precision ladder (besides double), in decimal digits.
LADDER_DIGITS: tuple[int, ...] = (30, 50, 100)
#: Decimal digits of float64 (53 bits), the ladder's first rung.
DOUBLE_DIGITS = 53 * math.log10(2)


def _log10(values: NDArray[np.float64]) -> NDArray[np.float64]:
    with np.errstate(divide="ignore"):
        return np.log10(values)


def _finite_or_none(x: float) -> float | str | None:
    if x != x:
        return None
    return "inf" if x == np.inf else ("-inf" if x == -np.inf else float(x))


def precision_ladder(
    n_images: int = 3,
    trials: int = 100,
    seed: int = 0,
    *,
    digits: Sequence[int] = LADDER_DIGITS,
    experiment: str = "C1",
    kinds: Sequence[str] = ("plain", "effective"),
    normalize: bool = True,
    certify: bool = True,
    singular: Literal["mpmath", "flint"] = "flint",
    **motion: Any,
) -> dict[str, Any]:
    """Condition numbers of the same trials at double and at higher working precisions.

    The paper's exact-scale setting (C1, section 4 (1)): ``trials`` trials of ``n_images``
    images with exact scales, row-normalised A(s) and B(1). Each precision recomputes the whole
    chain from the same float64 draws: double is :func:`selfcal.monte_carlo`'s pipeline (the
    reference ``simulate`` -> ``kruppa_matrix`` / ``quadric_matrix`` -> ``row_normalize`` ->
    ``condition_number``), each ``d`` in ``digits`` is :func:`monte_carlo_precise` at ``d``
    digits (its mpmath chain; ``singular`` picks how the singular values of the ``d``-digit
    matrices are taken: ``"flint"``, their exact values by certified enclosures, the default
    because it is 3 to 4 times faster, or ``"mpmath"``, ``svd_r`` at ``d`` digits; the two
    agree on every number that means something). With ``certify``, :func:`monte_carlo_certified` adds the exact values' intervals
    (the limit the ladder climbs towards; ``[inf, inf]`` for the plain kind, whose exact
    smallest singular value is 0).

    A number that means something converges up the ladder (the effective one agrees with the
    exact interval to about ``digits - log10(cond)`` digits); one that measures rounding
    grows with the precision (the plain one: sigma_min is the working precision's noise).

    Returns
    -------
    dict (JSON-ready; ``+inf`` written as ``"inf"``)
        ``"seed"``, ``"settings"``, ``"precisions"`` (labels), ``"digits"`` (decimal digits of
        each rung, double = 15.95), ``"values"``: ``"{method}_{kind}"`` -> one list of
        per-trial values per rung, ``"exact"``: ``"{method}_{kind}"`` -> ``{"lower", "upper"}``
        lists (with ``certify``), and ``"summary"``: ``"{method}_{kind}"`` -> per rung
        ``{"log10_median", "log10_min", "log10_max", "median_log10_step"}`` (the median over
        trials of ``|log10 change|`` from the previous rung) and, with a finite exact interval,
        ``"max_relative_error"`` (largest ``|value / exact midpoint - 1|`` over the trials).
    """
    digit_list = [_digits(d) for d in digits]
    if not digit_list or sorted(set(digit_list)) != digit_list:
        raise ValueError(
            f"digits: expected increasing distinct digit counts but got {list(digits)}"
        )
    kinds = _names(kinds, "kinds", KINDS)
    sim = simulate(n_images, trials, seed, experiment=experiment, **motion)
    double_mats = {
        "kruppa": kruppa_matrix(sim.F, sim.e, sim.s),
        "quadric": quadric_matrix(sim.P, sim.s_quadric),
    }
    rungs: list[dict[str, NDArray[np.float64]]] = [
        {
            f"{m}_{k}": condition_number(row_normalize(M) if normalize else M, k)  # type: ignore[arg-type]
            for m, M in double_mats.items()
            for k in kinds
        }
    ]
    for d in digit_list:
        run = monte_carlo_precise(
            n_images,
            trials,
            seed,
            digits=d,
            experiment=experiment,
            normalize=normalize,
            kinds=kinds,
            singular=singular,
            **motion,
        )
        rungs.append(
            {
                key: np.asarray(np.frompyfunc(float, 1, 1)(run[key]), dtype=np.float64)
                for key in rungs[0]
            }
        )
    exact: dict[str, ConditionEnclosure] = {}
    if certify:
        cert = monte_carlo_certified(
            n_images,
            trials,
            seed,
            experiment=experiment,
            normalize=normalize,
            kinds=kinds,
            **motion,
        )
        exact = {key: cert[key] for key in rungs[0]}
    summary: dict[str, list[dict[str, Any]]] = {}
    for key in rungs[0]:
        rows = []
        previous: NDArray[np.float64] | None = None
        for rung in rungs:
            values = rung[key]
            logs = _log10(values)
            row: dict[str, Any] = {
                "log10_median": _finite_or_none(float(np.median(logs))),
                "log10_min": _finite_or_none(float(np.min(logs))),
                "log10_max": _finite_or_none(float(np.max(logs))),
                "median_log10_step": None
                if previous is None
                else _finite_or_none(float(np.median(np.abs(logs - previous)))),
            }
            if key in exact and np.all(np.isfinite(exact[key].upper)):
                with np.errstate(invalid="ignore"):
                    error = np.abs(values / exact[key].midpoint - 1)
                row["max_relative_error"] = _finite_or_none(float(np.max(error)))
            rows.append(row)
            previous = logs
        summary[key] = rows
    return {
        "seed": int(seed),
        "settings": {
            "n_images": n_images,
            "trials": trials,
            "experiment": experiment,
            "scale_noise": 0.0,
            "normalize": bool(normalize),
            "kinds": list(kinds),
            "singular": singular,
            **sim.settings,
        },
        "precisions": ["double"] + [f"{d} digits" for d in digit_list],
        "digits": [DOUBLE_DIGITS] + [float(d) for d in digit_list],
        "values": {key: [_json_floats(r[key]) for r in rungs] for key in rungs[0]},
        "exact": {
            key: {"lower": _json_floats(e.lower), "upper": _json_floats(e.upper)}
            for key, e in exact.items()
        },
        "summary": summary,
    }


def _floats(values: Sequence[Any]) -> NDArray[np.float64]:
    return np.array(
        [np.inf if v == "inf" else (np.nan if v is None or v == "nan" else v) for v in values],
        dtype=np.float64,
    )


def plot_precision_ladder(data: Mapping[str, Any], path: str | Path) -> Path:
    """Plot :func:`precision_ladder`'s data (only reads it): one panel per kind, log scale.

    Each method's per-trial condition numbers against the working precision (median line,
    min-max band); the certified exact values as a dashed line (the median of the interval
    midpoints) where finite, or noted as +inf. Written atomically as PNG to ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import io

    import matplotlib.pyplot as plt

    kinds = list(data["settings"]["kinds"])
    x = np.asarray(data["digits"], dtype=np.float64)
    fig, axes = plt.subplots(1, len(kinds), figsize=(5.2 * len(kinds), 4.2), squeeze=False)
    colours = {"kruppa": "tab:blue", "quadric": "tab:red"}
    labels = {"kruppa": "Kruppa A(s)", "quadric": "quadric B(s')"}
    for ax, kind in zip(axes[0], kinds, strict=True):
        for method in METHODS:
            key = f"{method}_{kind}"
            if key not in data["values"]:
                continue
            values = np.stack([_floats(v) for v in data["values"][key]])
            median = np.median(values, axis=1)
            ax.plot(x, median, "o-", color=colours[method], label=f"{labels[method]}, median")
            ax.fill_between(
                x, values.min(axis=1), values.max(axis=1), color=colours[method], alpha=0.15
            )
            exact = data.get("exact", {}).get(key)
            if exact is not None:
                lo, hi = _floats(exact["lower"]), _floats(exact["upper"])
                if np.all(np.isfinite(hi)):
                    ax.axhline(
                        float(np.median(lo / 2 + hi / 2)),
                        color=colours[method],
                        ls="--",
                        lw=1,
                        label=f"{labels[method]}, exact (certified)",
                    )
                elif np.all(np.isinf(lo)):
                    ax.plot([], [], " ", label=f"{labels[method]}, exact: +inf")
        ax.set_yscale("log")
        ax.set_xticks(x, data["precisions"], rotation=0)
        ax.set_xlabel("working precision")
        ax.set_ylabel(f"{kind} condition number")
        ax.set_title(f"{kind}: {data['settings']['trials']} trials, seed {data['seed']}")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120)
    plt.close(fig)
    path = Path(path)
    _write_bytes_atomic(path, buffer.getvalue())
    return path


def _write_bytes_atomic(path: Path, payload: bytes) -> None:
    import os
    import tempfile

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
