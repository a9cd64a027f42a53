"""The timing the benchmark scripts share: the best wall time of a few calls (the machine is
shared, so the least disturbed repetition is the one to compare)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


def best(fn: Callable[[], Any], rounds: int) -> float:
    """Best wall time of ``rounds`` calls, seconds."""
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)
