"""What a control loop needs to keep its rate: a real-time scheduling class, and a count of late cycles.

Both follow ros2_control's controller_manager. It asks the kernel for SCHED_FIFO (its
`thread_priority`, 50 by default) and says plainly when it may not; and it warns about
"overruns", cycles that start late. Here a node with `realtime_priority` > 0 asks for
SCHED_FIFO at that priority for its whole process (the DDS threads it starts later
inherit it), and `CycleMonitor` counts cycles that start more than 1.5 periods after the
previous one; the nodes put the counts on their status topic and warn when it grows.

On a machine where Python nodes share few cores with other work, the default scheduler
is what makes a 500 Hz loop late (bench/bench_live_loop.py measures it); SCHED_FIFO needs
root or CAP_SYS_NICE (or an rtprio limit in /etc/security/limits.conf, as for ros2_control).
"""

from __future__ import annotations

import os
import time

from rclpy.impl.rcutils_logger import RcutilsLogger

from actionmap_teleop.ros.params import Param
from actionmap_teleop.ros.throttled_log import ThrottledLogger

SUMMARY_S = 60.0  # late cycles are summed up in one log line per this many seconds
LATE_FACTOR = 1.5  # a cycle is late when it starts more than this many periods after the last one


# The parameter of every node on the control path (joy_input, mapper, mode_switch, sim_robot).
REALTIME_PRIORITY = Param("realtime_priority", int, "SCHED_FIFO priority of the process, 0: normal "
                          "scheduling (ros2_control's thread_priority)", (0, 99), True)


def request_realtime(priority: int, logger: RcutilsLogger) -> bool:
    """SCHED_FIFO at `priority` (1..99) for this process; 0 asks for nothing. True when granted."""
    if priority <= 0:
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as err:
        logger.warn(f"realtime_priority {priority}: SCHED_FIFO refused ({err}); running with normal "
                    "scheduling. Grant CAP_SYS_NICE or an rtprio limit, or set realtime_priority: 0.")
        return False
    logger.info(f"running with SCHED_FIFO priority {priority}")
    return True


class CycleMonitor:
    """Counts a control loop's cycles and the late ones (`tick()` at the start of each cycle).

    With a ThrottledLogger, late cycles are summed up in one WARN per SUMMARY_S in which
    any were late (a line per late cycle flooded the logs of every node under load).
    """

    def __init__(self, period_s: float, log: ThrottledLogger | None = None,
                 late_factor: float = LATE_FACTOR, summary_s: float = SUMMARY_S) -> None:
        self.late_after_ns = int(late_factor * period_s * 1e9)
        self.log = log
        self.summary_ns = int(summary_s * 1e9)
        self.cycles = 0
        self.late = 0
        self._last_ns: int | None = None
        self._window = (0, 0, 0, None)  # cycles, late cycles, worst gap (ns), start (ns)

    def tick(self, now_ns: int | None = None) -> bool:
        """Count one cycle; True when it started late."""
        now = time.monotonic_ns() if now_ns is None else now_ns
        gap = now - self._last_ns if self._last_ns is not None else 0
        late = gap > self.late_after_ns
        self._last_ns = now
        self.cycles += 1
        self.late += late
        cycles, late_cycles, worst, start = self._window
        self._window = (cycles + 1, late_cycles + late, max(worst, gap), now if start is None else start)
        if self.log is not None and now - self._window[3] >= self.summary_ns:
            self._summarise(now)
        return late

    def _summarise(self, now: int) -> None:
        cycles, late, worst, start = self._window
        if late:
            self.log.warn("late-cycle", (
                f"control cycles: {late} of {cycles} late in the last {(now - start) * 1e-9:.0f} s "
                f"(started over {self.late_after_ns * 1e-6:.1f} ms after the previous one; worst gap "
                f"{worst * 1e-6:.1f} ms); {self.late} of {self.cycles} since start"), period_s=0.0)
        self._window = (0, 0, 0, now)

    def describe(self) -> str:
        return (f"control cycle late: {self.late} of {self.cycles} cycles so far started more than "
                f"{self.late_after_ns * 1e-6:.1f} ms after the previous one")

    def values(self) -> dict[str, int]:
        """The counts as they go on the status topic."""
        return {"cycles": self.cycles, "late_cycles": self.late}
