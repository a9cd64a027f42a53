"""Shared cases of the tests of finding B7 (selfcal.audit._covariance_findings and
_covariance_report): made-up ranking rows and draws of known RMS, and the quick run's data."""

from __future__ import annotations

from functools import cache
from typing import Any

from selfcal.audit import _covariance as ac
from selfcal.audit import _covariance_findings as cf

DRAWS = 40


@cache
def quick_data() -> tuple[dict[str, Any], dict[str, Any]]:
    data = ac.covariance_data(20060104, quick=True)
    return data, cf.covariance_findings(data)


def errors_of_rms(rms: float, failures: int = 0, draws: int = DRAWS) -> list[float | None]:
    """Draws of RMS ``rms`` exactly (+-rms alternating), the last ``failures`` without an estimate."""
    e: list[float | None] = [rms if i % 2 else -rms for i in range(draws)]
    for i in range(failures):
        e[draws - 1 - i] = None
    return e


def ranking_row(kruppa: tuple[float | None, float], quadric: tuple[float | None, float], g: int,
              failures: tuple[int, int] = (0, 0)) -> dict[str, Any]:
    """A ranking row: (predicted, observed RMS) of each method."""
    row: dict[str, Any] = {"rig": "other", "geometry": g, "aim_spread": 0.1 * g, "draws": DRAWS}
    for (m, (p, o)), f in zip((("kruppa", kruppa), ("quadric", quadric)), failures, strict=True):
        row[f"predicted_{m}_normalised"] = row[f"predicted_{m}_pixels"] = p
        row[f"observed_{m}"] = o
        row.update({f"errors_fx_{m}": errors_of_rms(o, f), f"failed_draws_{m}": f, f"draws_{m}": DRAWS,
                    f"valid_draws_{m}": DRAWS - f, f"ratio_{m}": None if p is None else p / o,
                    f"zero_noise_error_{m}": 0.0, f"zero_noise_{m}": "exact"})
    return row


def ranking_data(rows: list[dict[str, Any]]) -> dict[str, Any]:
    return {"size": {"rigs": ["other"], "validation_draws": DRAWS, "geometries": len(rows),
                     "ranking_draws": DRAWS}, "seed": 1, "cells": [], "geometries": rows,
            "ranking_sigma": 0.5}


def ml_record(start: str, fx: list[float | None]) -> dict[str, Any]:
    return {"rig": "other", "start": start, "sigma": 0.5, "draws": len(fx), "aim_spread": 0.4,
            "predicted_ml_std_fx": 2.0, "fx_true": 800.0, "fx": fx}
