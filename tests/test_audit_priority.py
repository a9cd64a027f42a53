"""The audit's two-queue pool (selfcal.audit._priority): urgent tasks ahead of background ones."""

from __future__ import annotations

import math
import threading
from concurrent.futures import CancelledError, ProcessPoolExecutor, ThreadPoolExecutor

import pytest

from selfcal.audit._concurrent import process_pool
from selfcal.audit._priority import PriorityPool

#: Seconds a test waits for a task that should finish at once (a hang fails, never blocks).
PATIENCE = 30


def _orders(prioritised: bool) -> list[str]:
    """Start order of three background tasks and two urgent ones submitted after them, on one
    worker that the first background task holds until everything is queued."""
    started: list[str] = []
    gate = threading.Event()

    def task(name: str) -> str:
        started.append(name)
        if name == "b0":
            assert gate.wait(PATIENCE)
        return name

    with ThreadPoolExecutor(max_workers=1) as threads:
        pool = PriorityPool(threads, 1)
        background = pool.submit_background if prioritised else pool.submit
        futures = [background(task, f"b{i}") for i in range(3)]
        futures += [pool.submit(task, f"u{i}") for i in range(2)]
        gate.set()
        assert [f.result(timeout=PATIENCE) for f in futures] == ["b0", "b1", "b2", "u0", "u1"]
        pool.shutdown()
    return started


def test_urgent_tasks_start_before_queued_background_ones():
    assert _orders(prioritised=True) == ["b0", "u0", "u1", "b1", "b2"]
    # control: one queue is first in, first out
    assert _orders(prioritised=False) == ["b0", "b1", "b2", "u0", "u1"]


def test_errors_and_cancellations_reach_the_caller():
    gate = threading.Event()
    with ThreadPoolExecutor(max_workers=1) as threads:
        pool = PriorityPool(threads, 1)
        holding = pool.submit(gate.wait, PATIENCE)
        failing = pool.submit(math.sqrt, -1.0)
        queued = pool.submit_background(math.sqrt, 4.0)
        assert queued.cancel()
        gate.set()
        assert holding.result(timeout=PATIENCE) is True
        with pytest.raises(ValueError, match="math domain error"):
            failing.result(timeout=PATIENCE)
        with pytest.raises(CancelledError):
            queued.result(timeout=PATIENCE)
        pool.shutdown()
        with pytest.raises(RuntimeError, match="after shutdown"):
            pool.submit(math.sqrt, 1.0)


def test_shutdown_waits_for_every_queued_task():
    with ThreadPoolExecutor(max_workers=2) as threads:
        pool = PriorityPool(threads, 2)
        futures = [pool.submit_background(math.sqrt, float(i)) for i in range(20)]
        pool.shutdown(wait=True)
        assert all(f.done() for f in futures)
        assert [f.result() for f in futures] == [math.sqrt(i) for i in range(20)]


def test_a_process_pool_runs_the_tasks_of_both_queues():
    with process_pool(2) as processes, PriorityPool(processes, 2) as pool:
        assert isinstance(processes, ProcessPoolExecutor)
        futures = [pool.submit_background(math.factorial, n) for n in range(5)]
        futures += list(pool.map(math.factorial, range(5, 8)))  # type: ignore[arg-type]
        assert [f if isinstance(f, int) else f.result(timeout=PATIENCE) for f in futures] == [
            math.factorial(n) for n in range(8)
        ]


def test_slots_must_be_positive():
    with ThreadPoolExecutor(max_workers=1) as threads, pytest.raises(ValueError, match="slots"):
        PriorityPool(threads, 0)
