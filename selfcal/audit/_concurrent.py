"""The audit on several local processes: independent stages and certified recomputations at once.

The stages of :mod:`selfcal.audit._stages` and the certified recomputations of
:mod:`selfcal.audit._precision` read nothing of each other, and every random draw is keyed by
(seed, experiment, trial) (:mod:`selfcal._random`), so running them on a pool of processes gives
the same files, byte for byte, as running them one after another: only the wall time changes.
Processes, not threads: the certified (arb) arithmetic and SymPy hold the GIL.
"""

from __future__ import annotations

import multiprocessing
import shutil
import tempfile
import threading
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

from selfcal.audit._config import AuditConfig
from selfcal.audit._finding import Finding
from selfcal.audit._precision import apply_confirmation, confirmation_tasks
from selfcal.audit._priority import PriorityPool
from selfcal.audit._render import PLOTTERS, plot_finding
from selfcal.audit._stages import (
    STAGE_NAMES,
    Stages,
    appendix_stage,
    beyond_stage,
    conformance_stage,
    covariance_part_stage,
    critical_stage,
    ladder_stage,
    real_stage,
)
from selfcal.audit._timings import CLOCK, timed_call

__all__ = ["one_blas_thread", "process_pool", "PoolConfirmation", "ConcurrentStages"]


def one_blas_thread() -> None:
    """Limit every BLAS / OpenMP library of this process to one thread, for good.

    The audit's parallelism is its processes: a pool worker whose BLAS starts a thread per
    core oversubscribes the machine (measured on 2 cores: the bundle adjustments of finding B7
    took 4.4 times as long on two such workers as on two single-threaded ones), and a BLAS
    reduction may round differently with another thread count, so one thread everywhere also
    keeps the numbers independent of the machine's core count.
    """
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """``workers`` local processes, started with spawn (forking a process that runs threads,
    as numpy's and monte_carlo's do, can deadlock), each with one BLAS thread
    (:func:`one_blas_thread`)."""
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=one_blas_thread,
    )


#: The certified recomputation's name in ``selfcal audit --timings``.
CONFIRMATION_STAGE = "certified recomputation (arb)"


def _timed_result(stage: str, future: Future[Any]) -> Any:
    """The result of a :func:`~selfcal.audit._timings.timed_call` sent to the pool, its
    seconds recorded for ``stage``."""
    result, wall, cpu = future.result()
    CLOCK.record(stage, wall, cpu)
    return result


class PoolConfirmation:
    """Certified recomputations submitted as soon as their claim is measured, folded in at the
    end in the order :func:`~selfcal.audit._precision.confirmation_tasks` gives. A task whose
    key was submitted before (by this object, for any run of claims) is not sent again: its
    result is that of the first, and its seconds are counted once.

    Runs of the claims may share it from several threads at once: each call folds in the
    recomputations of the findings it is given (the same objects that were submitted), and
    leaves those of other runs pending.
    """

    def __init__(self, pool: Executor) -> None:
        self._pool = pool
        self._lock = threading.Lock()
        self._pending: list[tuple[Finding, tuple[str, str], str]] = []
        self._futures: dict[str, Future[Any]] = {}
        self._results: dict[str, Any] = {}

    def submit(self, cid: str, finding: Finding) -> None:
        with self._lock:
            for c, label, key, task in confirmation_tasks({cid: finding}):
                if key not in self._futures:
                    self._futures[key] = self._pool.submit(timed_call, task)
                self._pending.append((finding, (c, label), key))

    def _result(self, key: str) -> Any:
        with self._lock:
            if key in self._results:
                return self._results[key]
            future = self._futures[key]
        result = future.result()  # waited for outside the lock
        with self._lock:
            if key not in self._results:  # another run may have folded it in meanwhile
                wall, cpu = result[1:]
                CLOCK.record(CONFIRMATION_STAGE, wall, cpu)
                self._results[key] = result[0]
            return self._results[key]

    def __call__(self, findings: dict[str, Finding]) -> None:
        with self._lock:
            mine = [p for p in self._pending if findings.get(p[1][0]) is p[0]]
            self._pending = [p for p in self._pending if findings.get(p[1][0]) is not p[0]]
        results = {run: self._result(key) for _, run, key in mine}
        apply_confirmation(findings, results)


def _move_into(source: Path, target: Path) -> None:
    """Move every file of ``source`` into ``target`` (same relative paths)."""
    for path in sorted(source.rglob("*")):
        if path.is_file():
            goal = target / path.relative_to(source)
            goal.parent.mkdir(parents=True, exist_ok=True)
            path.replace(goal)


class ConcurrentStages(Stages):
    """The stages started on ``pool`` at once, each writing into its own scratch folder of the
    same name; asking for a stage waits for it and moves its files where the report wants them.

    Parameters
    ----------
    pool : PriorityPool
        The stages go to its background queue; the figures ahead of them.
    cfg : AuditConfig
    scratch : Path
        A folder on the report's file system (files are moved, not copied).
    wanted : set of {"beyond", "critical", "real", "covariance", "conformance", "ladder", "appendix"}
        The stages the report will ask for; only these are started.
    """

    def __init__(
        self, pool: PriorityPool, cfg: AuditConfig, scratch: Path, wanted: set[str]
    ) -> None:
        scratch.mkdir(parents=True, exist_ok=True)
        self._pool = pool
        self._root = Path(tempfile.mkdtemp(prefix=".stages-", dir=scratch))
        self._futures: dict[str, Future[Any]] = {}
        # longest first, so the pool's last task is a short one
        if "beyond" in wanted:
            self._futures["beyond"] = pool.submit_background(
                timed_call, beyond_stage, cfg, self._root / "beyond"
            )
        if "critical" in wanted:
            self._futures["critical"] = pool.submit_background(
                timed_call, critical_stage, cfg, self._root / "critical"
            )
        if "real" in wanted:
            self._futures["real"] = pool.submit_background(timed_call, real_stage, cfg, self._root / "real")
        if "ladder" in wanted:
            self._futures["ladder"] = pool.submit_background(timed_call, ladder_stage, cfg)
        self._covariance: list[Future[Any]] = []
        if "covariance" in wanted:
            from selfcal.audit._covariance import covariance_parts

            self._covariance = [
                pool.submit_background(timed_call, covariance_part_stage, cfg, part)
                for part in covariance_parts(cfg.quick)
            ]
        if "conformance" in wanted:
            self._futures["conformance"] = pool.submit_background(timed_call, conformance_stage, cfg)
        if "appendix" in wanted:
            self._futures["appendix"] = pool.submit_background(
                timed_call, appendix_stage, self._root / "appendix"
            )

    def _result(self, name: str) -> Any:
        future = self._futures.get(name)
        if future is None:
            raise ValueError(f"stage: expected one of {sorted(self._futures)} but got {name!r}")
        return _timed_result(STAGE_NAMES[name], future)

    def beyond(self, cfg: AuditConfig, folder: Path) -> dict[str, Any]:
        result = self._result("beyond")
        _move_into(self._root / "beyond", folder)
        return result

    def critical(self, cfg: AuditConfig, folder: Path) -> dict[str, Any]:
        result = self._result("critical")
        _move_into(self._root / "critical", folder)
        return result

    def ladder(self, cfg: AuditConfig) -> dict[str, Any]:
        return self._result("ladder")

    def real(self, cfg: AuditConfig, folder: Path) -> dict[str, Any]:
        result = self._result("real")
        _move_into(self._root / "real", folder)
        return result

    def covariance(self, cfg: AuditConfig) -> dict[str, Any]:
        from selfcal.audit._covariance import covariance_merge

        if not self._covariance:
            raise ValueError(f"stage: expected one of {sorted(self._futures)} but got 'covariance'")
        stage = STAGE_NAMES["covariance"]
        return covariance_merge(
            cfg.seed, cfg.quick, [_timed_result(stage, f) for f in self._covariance]
        )

    def conformance(self, cfg: AuditConfig) -> dict[str, Any]:
        return self._result("conformance")

    def appendix(self, folder: Path) -> None:
        self._result("appendix")
        _move_into(self._root / "appendix", folder)

    def plots(self, findings: dict[str, Finding], folder: Path) -> dict[str, list[str]]:
        # the recomputations' runs stay here: the plots do not read them; a finding without a
        # figure sends nothing (a run of such findings alone starts no process)
        futures = {
            cid: self._pool.submit(
                timed_call, plot_finding, replace(finding, confirm_runs={}), folder
            )
            for cid, finding in findings.items()
            if finding.id in PLOTTERS
        }
        return {
            cid: _timed_result(STAGE_NAMES["plots"], futures[cid]) if cid in futures else []
            for cid in findings
        }

    def close(self) -> None:
        """Cancel what has not started and remove the scratch folder."""
        for future in [*self._futures.values(), *self._covariance]:
            future.cancel()
        shutil.rmtree(self._root, ignore_errors=True)
