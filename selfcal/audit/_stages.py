"""The audit's stages besides the claims' experiments, each a picklable function of the settings.

The figures of the claims (:func:`selfcal.audit._render.plot_finding`), the study beyond the
paper (B1..B5, :mod:`selfcal.beyond`), the critical motions (B6,
:mod:`selfcal.audit._critical`), the predicted error (B7, :mod:`selfcal.audit._covariance`),
the real captures (R1..R4, :mod:`selfcal.audit._real`), the conformance runs
(:mod:`selfcal.audit._conformance`), the precision ladder (:mod:`selfcal.audit._precision`) and the
symbolic audit of the printed appendix (:mod:`symbolic.appendix_audit`) read nothing of each other
or of the claims, so :class:`Stages` may run them anywhere: here, one after another (this class),
or on other processes (:class:`selfcal.audit._concurrent.ConcurrentStages`) with the same files.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from selfcal.audit._config import AuditConfig
from selfcal.audit._finding import Finding
from selfcal.audit._precision import ladder_data
from selfcal.audit._render import plot_finding
from selfcal.audit._timings import CLOCK

__all__ = [
    "STAGE_NAMES",
    "Stages",
    "beyond_stage",
    "critical_stage",
    "ladder_stage",
    "appendix_stage",
    "covariance_stage",
    "covariance_part_stage",
    "conformance_stage",
    "real_stage",
]


#: The stages' names in ``selfcal audit --timings``.
STAGE_NAMES = {
    "beyond": "beyond the paper (B1-B5)",
    "critical": "critical motions (B6)",
    "real": "real captures (R1-R4)",
    "covariance": "predicted error (B7): data",
    "ladder": "precision ladder",
    "appendix": "appendix audit",
    "conformance": "conformance",
    "plots": "figures of the claims",
}


def beyond_stage(cfg: AuditConfig, folder: Path) -> dict[str, Any]:
    """The study beyond the paper (findings B1..B5), its files in ``folder``; figure paths
    prefixed by the folder's name; ``seconds`` its wall time."""
    from selfcal.beyond import run_beyond

    start = time.perf_counter()
    result = run_beyond(folder, cfg.seed, cfg.quick)
    prefix = folder.name
    markdown = result["markdown"]
    for finding in result["findings"]:
        finding["claim"] = finding.get("statement", "")
        for name in finding["figures"]:
            markdown = markdown.replace(f"]({name})", f"]({prefix}/{name})")
        finding["figures"] = [f"{prefix}/{name}" for name in finding["figures"]]
    return {
        "findings": result["findings"],
        "markdown": markdown,
        "seconds": time.perf_counter() - start,
    }


def critical_stage(cfg: AuditConfig, folder: Path) -> dict[str, Any]:
    """The critical-motions section (finding B6), its files in ``folder``."""
    from selfcal.audit._critical_report import critical_section

    start = time.perf_counter()
    result = critical_section(folder, cfg.seed, cfg.quick)
    return dict(result, seconds=time.perf_counter() - start)


def real_stage(cfg: AuditConfig, folder: Path) -> dict[str, Any]:
    """The real captures' section (findings R1..R4), its files in ``folder``
    (:func:`selfcal.audit._real_report.real_section`)."""
    from selfcal.audit._real_report import real_section

    return real_section(folder, cfg.seed, cfg.quick)


def ladder_stage(cfg: AuditConfig) -> dict[str, Any]:
    """The precision ladder's data (:func:`selfcal.audit._precision.ladder_data`)."""
    return ladder_data(cfg)


def appendix_stage(folder: Path) -> None:
    """Write appendix.md and appendix.json into ``folder``."""
    from symbolic.appendix_audit import write_appendix_report

    write_appendix_report(folder)


def covariance_stage(cfg: AuditConfig) -> dict[str, Any]:
    """The data of finding B7 (:func:`selfcal.audit._covariance.covariance_data`)."""
    from selfcal.audit._covariance import covariance_data

    return covariance_data(cfg.seed, cfg.quick)


def covariance_part_stage(cfg: AuditConfig, part: tuple[str, str, float]) -> dict[str, Any]:
    """One part of finding B7's data (:func:`selfcal.audit._covariance.covariance_part`)."""
    from selfcal.audit._covariance import covariance_part

    return covariance_part(cfg.seed, cfg.quick, part)


def conformance_stage(cfg: AuditConfig) -> dict[str, Any]:
    """The conformance runs (:func:`selfcal.audit._conformance.conformance_data`)."""
    from selfcal.audit._conformance import conformance_data

    return conformance_data(cfg.quick)


class Stages:
    """The stages run here, one after another, when the report asks for them (each timed as
    its stage of :data:`STAGE_NAMES`)."""

    def beyond(self, cfg: AuditConfig, folder: Path) -> dict[str, Any]:
        with CLOCK.measure(STAGE_NAMES["beyond"]):
            return beyond_stage(cfg, folder)

    def critical(self, cfg: AuditConfig, folder: Path) -> dict[str, Any]:
        with CLOCK.measure(STAGE_NAMES["critical"]):
            return critical_stage(cfg, folder)

    def ladder(self, cfg: AuditConfig) -> dict[str, Any]:
        with CLOCK.measure(STAGE_NAMES["ladder"]):
            return ladder_stage(cfg)

    def real(self, cfg: AuditConfig, folder: Path) -> dict[str, Any]:
        with CLOCK.measure(STAGE_NAMES["real"]):
            return real_stage(cfg, folder)

    def appendix(self, folder: Path) -> None:
        with CLOCK.measure(STAGE_NAMES["appendix"]):
            appendix_stage(folder)

    def covariance(self, cfg: AuditConfig) -> dict[str, Any]:
        with CLOCK.measure(STAGE_NAMES["covariance"]):
            return covariance_stage(cfg)

    def conformance(self, cfg: AuditConfig) -> dict[str, Any]:
        with CLOCK.measure(STAGE_NAMES["conformance"]):
            return conformance_stage(cfg)

    def plots(self, findings: dict[str, Finding], folder: Path) -> dict[str, list[str]]:
        """Each finding's figures drawn into ``folder``: claim id -> file names."""
        with CLOCK.measure(STAGE_NAMES["plots"]):
            return {cid: plot_finding(finding, folder) for cid, finding in findings.items()}
