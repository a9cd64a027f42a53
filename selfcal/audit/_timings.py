"""Wall and CPU seconds of the audit's stages (``selfcal audit --timings``).

A stage's CPU seconds are those of the process that ran it (``time.process_time``: every thread
of that process, so the Monte Carlo's threads count), measured where it ran: in this process,
or in a worker of the pool, whose seconds come back with the stage's result
(:func:`timed_call`). A claim's CPU seconds add those of its sweep points wherever they ran;
where the claims of several trial counts are measured side by side, each in a thread of this
process, a claim counts its own thread's seconds (``time.thread_time``) and its points'.

A stage's wall seconds are its elapsed time where it ran in one piece (every stage with
``--workers 1``); a stage sent to the pool gets its elapsed time in the pool's process, and one
cut into parts there (the certified recomputation, finding B7's data, the figures) the sum of
its parts' elapsed times, its share of the pool's time, which the pool's processes overlap. A
claim's wall seconds are those this process spent on it, waiting for its sweep points included
(on the pool they queue behind the stages started before them). The audit's own wall and CPU seconds (this
process and every process it started, ``resource.getrusage``) close the table.

The clock is this process's (:data:`CLOCK`); it measures only, and the report's bytes do not
depend on it.
"""

from __future__ import annotations

import contextlib
import resource
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

__all__ = ["CLOCK", "StageClock", "process_cpu_seconds", "timed_call"]

T = TypeVar("T")


def process_cpu_seconds() -> float:
    """CPU seconds of this process and of its finished children (user + system)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def timed_call(fn: Callable[..., T], *args: Any, **kwargs: Any) -> tuple[T, float, float]:
    """``(fn(*args, **kwargs), wall seconds, CPU seconds)`` measured in the process that runs it
    (picklable: a pool's worker runs it and sends the seconds back with the result)."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = fn(*args, **kwargs)
    return result, time.perf_counter() - wall, time.process_time() - cpu


class StageClock:
    """The stages' seconds, in the order they were first recorded.

    ``record`` adds seconds to a stage; ``measure`` times a block of this process as a stage
    (nested blocks each count their own stage; seconds added with ``add_cpu`` inside a block,
    the CPU of work sent to the pool on its behalf, go to the innermost one).
    """

    def __init__(self) -> None:
        self._stages: dict[str, list[float]] = {}
        self._lock = threading.Lock()
        self._local = threading.local()  # each thread's open blocks
        self._start = (time.perf_counter(), process_cpu_seconds())

    def _open(self) -> list[str]:
        if not hasattr(self._local, "open"):
            self._local.open = []
        return self._local.open

    def reset(self) -> None:
        """Forget every stage and restart the audit's own clock."""
        self.__init__()  # type: ignore[misc]

    def record(self, stage: str, wall: float, cpu: float) -> None:
        with self._lock:
            entry = self._stages.setdefault(stage, [0.0, 0.0])
            entry[0] += wall
            entry[1] += cpu

    def add_cpu(self, cpu: float) -> None:
        """CPU seconds spent elsewhere for this thread's innermost open stage (none open:
        dropped)."""
        open_blocks = self._open()
        if open_blocks:
            self.record(open_blocks[-1], 0.0, cpu)

    @contextlib.contextmanager
    def measure(self, stage: str, *, thread: bool = False) -> Iterator[None]:
        """Time the block as ``stage``: its CPU seconds those of this process (every thread,
        so local worker threads count), or with ``thread`` those of the calling thread only
        (a block that sends its work elsewhere, while other threads of this process measure
        blocks of their own at the same time)."""
        clock = time.thread_time if thread else time.process_time
        wall, cpu = time.perf_counter(), clock()
        open_blocks = self._open()
        open_blocks.append(stage)
        try:
            yield
        finally:
            open_blocks.pop()
            self.record(stage, time.perf_counter() - wall, clock() - cpu)

    def stages(self) -> dict[str, tuple[float, float]]:
        """stage -> (wall seconds, CPU seconds)."""
        with self._lock:
            return {name: (w, c) for name, (w, c) in self._stages.items()}

    def total(self) -> tuple[float, float]:
        """The audit's wall and CPU seconds since the clock started (its pool's processes
        counted once they have ended)."""
        return time.perf_counter() - self._start[0], process_cpu_seconds() - self._start[1]

    def markdown(self) -> str:
        """The table ``--timings`` prints: every stage, then the audit as a whole."""
        rows = ["| stage | wall s | CPU s |", "|---|---:|---:|"]
        for name, (wall, cpu) in self.stages().items():
            rows.append(f"| {name} | {wall:.1f} | {cpu:.1f} |")
        wall, cpu = self.total()
        rows.append(f"| the audit (its processes) | {wall:.1f} | {cpu:.1f} |")
        return "\n".join(rows)


#: This process's clock.
CLOCK = StageClock()
