"""sim_robot halts when the command stream stops: a stale command is never executed."""

import numpy as np
from ros_graph import RosGraph
from sim_probe import SimProbe, stamp_s

TIMEOUT = 0.2
SLACK = 0.15  # executor latency on a loaded machine; far below "keeps moving"


def test_stale_stream_halts_within_the_timeout():
    with RosGraph() as graph:
        probe = SimProbe(graph, command_timeout=TIMEOUT)
        probe.stream([0.4, 0, 0, 0, 0, 0, 0], 0.4)
        stopped = probe.now()
        graph.spin_for(TIMEOUT + SLACK + 0.4)
    moving = [m for m in probe.states if stamp_s(m) < stopped and m.velocity[0] > 0]
    assert len(moving) > 10, "the arm never moved"
    late = probe.states_after(stopped + TIMEOUT + SLACK)
    assert len(late) > 20
    q = probe.positions(late[0])
    for msg in late:
        np.testing.assert_array_equal(probe.velocities(msg), np.zeros(9))
        np.testing.assert_array_equal(probe.positions(msg), q)
    assert any("halting" in line for line in probe.logs)
