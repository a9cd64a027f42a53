"""The stages' clock of ``selfcal audit --timings``."""

from __future__ import annotations

import threading
import time

from selfcal.audit._timings import StageClock, timed_call


def _busy(seconds: float) -> int:
    """Spin on the CPU for about ``seconds``."""
    end, n = time.process_time() + seconds, 0
    while time.process_time() < end:
        n += 1
    return n


def test_a_measured_stage_counts_its_wall_and_cpu_seconds() -> None:
    clock = StageClock()
    with clock.measure("spin"):
        _busy(0.05)
    with clock.measure("sleep"):
        time.sleep(0.05)
    stages = clock.stages()
    assert list(stages) == ["spin", "sleep"]
    assert stages["spin"][1] >= 0.05 and stages["spin"][0] >= stages["spin"][1] * 0.5
    # control: sleeping costs wall time, not CPU time
    assert stages["sleep"][0] >= 0.05 and stages["sleep"][1] < 0.04


def test_seconds_from_elsewhere_go_to_the_innermost_open_stage() -> None:
    clock = StageClock()
    clock.add_cpu(5.0)  # no stage open: dropped
    with clock.measure("outer"):
        with clock.measure("inner"):
            clock.add_cpu(2.0)
        clock.add_cpu(1.0)
    clock.record("inner", 3.0, 4.0)
    stages = clock.stages()
    assert set(stages) == {"outer", "inner"}
    assert 2.0 + 4.0 <= stages["inner"][1] < 2.0 + 4.0 + 0.1
    assert 3.0 <= stages["inner"][0] < 3.1
    assert 1.0 <= stages["outer"][1] < 1.1


def test_threads_measure_their_own_stages_side_by_side() -> None:
    clock = StageClock()
    started, spun = threading.Barrier(2), threading.Barrier(2)

    def stage(name: str, seconds: float, elsewhere: float) -> None:
        with clock.measure(name, thread=True):
            started.wait()  # both stages open at once
            _busy_thread(seconds)
            clock.add_cpu(elsewhere)  # to this thread's open stage, not the other's
            spun.wait()  # the short stage stays open while the long one spins

    threads = [
        threading.Thread(target=stage, args=("short", 0.02, 1.0)),
        threading.Thread(target=stage, args=("long", 0.2, 2.0)),
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    stages = clock.stages()
    # its own thread's seconds (0.02), not the process's (0.22: the long stage's spin too)
    assert 1.02 <= stages["short"][1] < 1.15
    assert 2.2 <= stages["long"][1] < 2.4


def _busy_thread(seconds: float) -> None:
    """Spin this thread on the CPU for about ``seconds`` of its own time."""
    end = time.thread_time() + seconds
    while time.thread_time() < end:
        pass


def test_timed_call_returns_the_result_with_its_seconds() -> None:
    result, wall, cpu = timed_call(_busy, 0.02)
    assert result > 0 and cpu >= 0.02 and wall >= 0.0


def test_the_table_has_every_stage_and_the_total() -> None:
    clock = StageClock()
    clock.record("claim C1 (100 trials)", 1.25, 2.5)
    lines = clock.markdown().splitlines()
    assert lines[2] == "| claim C1 (100 trials) | 1.2 | 2.5 |"
    assert lines[-1].startswith("| the audit (its processes) | ")
    assert len(lines) == 4
