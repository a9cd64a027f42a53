"""A process pool with two queues: the audit's urgent tasks run before its long background stages.

The claims' sweep points, their certified recomputations and the figures are what the report
waits for in turn; the independent stages (the study beyond the paper, the critical motions, the
real captures, finding B7's parts, conformance) only have to be done by the end. On a plain
first-in first-out pool the stages, submitted first, hold every worker while the claims wait
behind them, and the figures start only after the last stage: the report's wall time is the
stages' plus a tail of work that could have run beside them. Here tasks wait in two queues and
go to the workers one free slot at a time, urgent ones first, each queue in submission order.
Which process runs a task, and when, does not change its result (every draw is keyed by seed,
experiment and trial, :mod:`selfcal._random`): only the wall time changes.
"""

from __future__ import annotations

import functools
import threading
from collections import deque
from collections.abc import Callable
from concurrent import futures
from concurrent.futures import CancelledError, Executor, Future
from typing import Any

__all__ = ["PriorityPool"]

_Task = tuple["Future[Any]", Callable[..., Any], tuple[Any, ...], dict[str, Any]]


class PriorityPool(Executor):
    """``pool``'s workers fed from two queues (module docstring).

    Parameters
    ----------
    pool : Executor
        The processes; closed with this executor.
    slots : int
        Tasks in flight on ``pool`` at once: its worker count (a larger number lets the pool
        queue tasks of its own, first in first out, and the priority is lost for them).

    :meth:`submit` queues an urgent task (what ``concurrent.futures`` callers, such as the
    sweeps of :mod:`selfcal.audit._sweeps`, submit), :meth:`submit_background` a background
    one. A queued task can be cancelled; a running one finishes.
    """

    def __init__(self, pool: Executor, slots: int) -> None:
        if slots < 1:
            raise ValueError(f"slots: expected at least 1 task in flight but got {slots}")
        self._pool = pool
        self._slots = slots
        self._queues: tuple[deque[_Task], deque[_Task]] = (deque(), deque())
        self._running = 0
        self._closed = False
        self._outstanding: set[Future[Any]] = set()
        self._lock = threading.Lock()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Queue ``fn(*args, **kwargs)`` ahead of every background task."""
        return self._enqueue(0, fn, args, kwargs)

    def submit_background(
        self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any
    ) -> Future[Any]:
        """Queue ``fn(*args, **kwargs)`` behind every urgent task."""
        return self._enqueue(1, fn, args, kwargs)

    def _enqueue(
        self, level: int, fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any]
    ) -> Future[Any]:
        outer: Future[Any] = Future()
        with self._lock:
            if self._closed:
                raise RuntimeError("cannot schedule new tasks after shutdown")
            self._queues[level].append((outer, fn, args, kwargs))
            self._outstanding.add(outer)
        outer.add_done_callback(self._forget)
        self._dispatch()
        return outer

    def _next(self) -> _Task | None:
        """The next task to start (call under the lock), skipping cancelled ones."""
        for queue in self._queues:
            while queue:
                task = queue.popleft()
                if task[0].set_running_or_notify_cancel():
                    return task
        return None

    def _dispatch(self) -> None:
        started: list[tuple[Future[Any], Future[Any]]] = []
        with self._lock:
            while self._running < self._slots:
                task = self._next()
                if task is None:
                    break
                outer, fn, args, kwargs = task
                try:
                    inner = self._pool.submit(fn, *args, **kwargs)
                except BaseException as error:  # the pool is broken or shut down
                    outer.set_exception(error)
                    continue
                self._running += 1
                started.append((outer, inner))
        for outer, inner in started:
            inner.add_done_callback(functools.partial(self._finished, outer))

    def _finished(self, outer: Future[Any], inner: Future[Any]) -> None:
        with self._lock:
            self._running -= 1
        if inner.cancelled():
            outer.set_exception(CancelledError())
        elif inner.exception() is not None:
            outer.set_exception(inner.exception())
        else:
            outer.set_result(inner.result())
        # a new task goes to the pool from a thread of its own: this callback runs on the
        # pool's management thread, which must not wait on the pool
        threading.Thread(target=self._dispatch, daemon=True).start()

    def _forget(self, outer: Future[Any]) -> None:
        with self._lock:
            self._outstanding.discard(outer)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._closed = True
            if cancel_futures:
                for queue in self._queues:
                    while queue:
                        queue.popleft()[0].cancel()
            outstanding = list(self._outstanding)
        if wait:
            # every queued task is started as slots free up: wait for all of them
            futures.wait(outstanding)
        self._pool.shutdown(wait=wait, cancel_futures=cancel_futures)
