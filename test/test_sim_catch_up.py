"""A late sim tick takes the steps it missed: with the executor busy 30 ms of every 50 ms
(another node's callback on the same thread, as the simulated user's decisions are in a
study's graph), the arm still moves as far as commanded in real time. rcl skips a timer's
missed periods, so before, the sim lost about half its steps here and the arm moved at
half the commanded speed."""

from __future__ import annotations

import time

from ros_graph import RosGraph
from sim_probe import SimProbe, stamp_s

SPEED = 0.3  # rad/s on the last joint (the hand turns about its own axis: nothing to hit)
BUSY_S, EVERY_S = 0.03, 0.05


def _busy() -> None:
    start = time.perf_counter()
    while time.perf_counter() - start < BUSY_S:
        pass


def test_the_arm_moves_as_commanded_while_the_executor_is_busy() -> None:
    with RosGraph() as graph:
        probe = SimProbe(graph)
        graph.node("busy").create_timer(EVERY_S, _busy)
        command = [0.0] * 6 + [SPEED]
        probe.stream(command, 0.5)  # moving, and the busy timer running
        start = probe.now()
        probe.stream(command, 2.0)
        moved = [m for m in probe.states if stamp_s(m) >= start]
        assert len(moved) > 20, len(moved)
        first, last = moved[0], moved[-1]
        speed = (probe.positions(last)[6] - probe.positions(first)[6]) / (stamp_s(last) - stamp_s(first))
        ticks_per_s = len(moved) / (stamp_s(last) - stamp_s(first))
        assert abs(speed / SPEED - 1.0) < 0.1, (
            f"the arm moved at {speed:.3f} rad/s of {SPEED} commanded ({ticks_per_s:.0f} joint states/s)")
