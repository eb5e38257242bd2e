"""NaN/Inf and wrong-length commands never reach the joint state."""

import math

import numpy as np
from ros_graph import RosGraph
from sim_probe import SimProbe, stamp_s

from actionmap_teleop.robot.panda import READY_POSE

BAD = [
    [math.nan, 0, 0, 0, 0, 0, 0],
    [0, 0, 0, math.inf, 0, 0, 0],
    [0, 0, 0, 0, 0, 0, -math.inf],
    [0.5] * 6,
    [0.5] * 8,
    [],
]


def test_invalid_commands_leave_the_arm_where_it_is():
    with RosGraph() as graph:
        probe = SimProbe(graph)
        start = probe.now()
        for _ in range(5):
            for command in BAD:
                probe.send(command)
                graph.spin_for(0.02)
        graph.spin_for(0.05)
    states = probe.states_after(start)
    assert len(states) > 30
    for msg in states:
        assert np.all(np.isfinite(probe.positions(msg))) and np.all(np.isfinite(probe.velocities(msg)))
        np.testing.assert_array_equal(probe.positions(msg)[:7], READY_POSE)
        np.testing.assert_array_equal(probe.velocities(msg), np.zeros(9))
    rejected = [line for line in probe.logs if line.startswith("rejected")]
    assert rejected and len(rejected) < len(BAD) * 5  # throttled


def test_an_invalid_command_halts_at_once_rather_than_keep_the_last_valid_one():
    with RosGraph() as graph:
        probe = SimProbe(graph, command_timeout=5.0)  # staleness cannot be what stops it
        probe.stream([0.3, 0, 0, 0, 0, 0, 0], 0.2)
        bad_at = probe.now()
        probe.send([math.nan] * 7)
        graph.spin_for(0.4)
    moved = [m for m in probe.states if stamp_s(m) < bad_at and m.velocity[0] > 0]
    assert moved, "the arm never moved"
    late = probe.states_after(bad_at + 0.15)
    assert len(late) > 10
    for msg in late:
        np.testing.assert_array_equal(probe.velocities(msg), np.zeros(9))
