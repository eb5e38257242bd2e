"""The sim drops commands by age (their DDS source timestamp), not only by arrival: a
command older than command_timeout is never executed, also after a burst or a pause of
the executor."""

from __future__ import annotations

import time

import numpy as np
from ros_graph import RosGraph
from sim_probe import SimProbe

TIMEOUT = 0.2
MOVE = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5]


def arm_moved(probe: SimProbe, since: float) -> bool:
    return any(np.any(probe.velocities(m)[:7] != 0.0) for m in probe.states_after(since))


def test_command_taken_after_a_pause_is_not_executed() -> None:
    with RosGraph() as g:
        probe = SimProbe(g, command_timeout=TIMEOUT)
        probe.send(MOVE)
        time.sleep(2 * TIMEOUT)  # the executor is paused (a GC pause, a blocked callback)
        t = probe.now()
        g.spin_for(0.5)
        assert not arm_moved(probe, t), "a command older than the timeout was executed"
        assert any("dropped a velocity command" in line for line in probe.logs)

        probe.stream(MOVE, 0.3)  # fresh commands do move it: the test can tell
        assert arm_moved(probe, t)


def test_a_burst_queued_during_a_pause_is_not_executed() -> None:
    with RosGraph() as g:
        probe = SimProbe(g, command_timeout=TIMEOUT)
        for _ in range(200):
            probe.send(MOVE)
        time.sleep(2 * TIMEOUT)
        t = probe.now()
        g.spin_for(0.5)
        assert not arm_moved(probe, t), "a command from the burst was executed late"


def test_a_held_command_expires_by_its_source_stamp() -> None:
    with RosGraph() as g:
        probe = SimProbe(g, command_timeout=TIMEOUT)
        probe.stream(MOVE, 0.2)
        time.sleep(2 * TIMEOUT)  # taken in time, but the executor stalls before the next tick
        t = probe.now()
        g.spin_for(0.3)
        assert not arm_moved(probe, t), "a held command kept running past its age"
