"""ros/realtime.py: the late-cycle count, and SCHED_FIFO asked for (granted, or a clear warning)."""

import os
import re
import subprocess
import sys

import rclpy.logging

from actionmap_teleop.ros.realtime import CycleMonitor, request_realtime
from actionmap_teleop.ros.throttled_log import ThrottledLogger

MS = 1_000_000


def test_a_cycle_is_late_when_it_starts_over_one_and_a_half_periods_after_the_last():
    m = CycleMonitor(period_s=0.002)
    starts_ms = [0, 2, 4, 7.1, 7.2, 10.3, 12]  # gaps 2, 2, 3.1 (late), 0.1, 3.1 (late), 1.7; 3 ms is the line
    late = [m.tick(int(t * MS)) for t in starts_ms]
    assert late == [False, False, False, True, False, True, False]
    assert m.values() == {"cycles": 7, "late_cycles": 2}
    assert "2 of 7 cycles" in m.describe()


class Recorder:
    """A ThrottledLogger stand-in's logger: keeps what was warned."""

    def __init__(self) -> None:
        self.warnings: list[str] = []

    def warn(self, message: str) -> None:
        self.warnings.append(message)


def test_late_cycles_are_summed_up_once_per_window_not_logged_one_by_one():
    logger = Recorder()
    m = CycleMonitor(period_s=0.002, log=ThrottledLogger(logger), summary_s=1.0)
    t = 0.0
    for _ in range(200):  # 0.4 s, every 10th cycle late (gap 4 ms)
        t += 4.0 if m.cycles % 10 == 9 else 2.0
        m.tick(int(t * MS))
    assert logger.warnings == []  # within the first window: nothing yet, however many were late
    for _ in range(400):  # past the 1 s window: one summary
        t += 2.0
        m.tick(int(t * MS))
    assert len(logger.warnings) == 1
    assert re.search(r"20 of \d+ late in the last 1 s .*worst gap 4\.0 ms", logger.warnings[0])
    for _ in range(1000):  # a window with no late cycle: no line
        t += 2.0
        m.tick(int(t * MS))
    assert len(logger.warnings) == 1


def test_priority_zero_asks_for_nothing():
    assert request_realtime(0, rclpy.logging.get_logger("test_realtime")) is False
    assert os.sched_getscheduler(0) == os.SCHED_OTHER


def test_a_priority_is_granted_or_refused_with_a_warning():
    # In a child process: SCHED_FIFO must not leak into the test run.
    code = ("import os, rclpy.logging; from actionmap_teleop.ros.realtime import request_realtime; "
            "ok = request_realtime(10, rclpy.logging.get_logger('rt')); "
            "print(ok, os.sched_getscheduler(0) == os.SCHED_FIFO)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    granted, fifo = out.stdout.split()
    assert granted == fifo  # granted exactly when the process now runs SCHED_FIFO
    if granted == "True":
        assert "SCHED_FIFO priority 10" in out.stderr
    else:
        assert "refused" in out.stderr and "realtime_priority: 0" in out.stderr
