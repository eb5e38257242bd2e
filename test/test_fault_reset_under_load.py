"""100 reset calls while commands stream in: each returns success and leaves the robot at
home with zero velocity (the state the reset publishes), and the stream keeps moving it
in between (so the load is real)."""

from __future__ import annotations

import numpy as np
from ros_graph import RosGraph
from sim_probe import SimProbe, stamp_s

MOVE = [0.3, -0.2, 0.2, 0.3, 0.0, 0.0, 0.5]
RESETS = 100


def test_hundred_resets_while_commands_stream(record_property) -> None:
    with RosGraph() as g:
        probe = SimProbe(g)
        home = probe.robot.sim.home
        probe.node.create_timer(0.004, lambda: probe.send(MOVE))  # 250 Hz, faster than the sim
        assert g.spin_until(lambda: np.any(probe.velocities()[:7]), 5.0), "the stream does not move the arm"
        moved_between, asked = 0, probe.now()
        for i in range(RESETS):
            g.spin_for(0.02 + 0.01 * (i % 3))
            moved_between += any(np.any(probe.velocities(m)[:7]) for m in probe.states_after(asked))
            asked = probe.now()
            response = probe.reset()
            assert response.success, response.message

            def at_home(asked: float = asked) -> bool:
                return any(np.array_equal(probe.positions(m)[:7], home) and not np.any(probe.velocities(m))
                           for m in probe.states_after(asked))

            # The state the reset publishes may be taken just after the response.
            assert g.spin_until(at_home, 1.0), f"reset {i}: no zero-velocity state at home after the call"
        record_property("observed", f"{RESETS} resets at 250 Hz commands: all succeeded, each at home with "
                                    f"zero velocity; the arm moved between {moved_between} of them")
        assert moved_between > RESETS // 4, "the commands did not keep streaming during the resets"
        assert all(np.all(np.isfinite(probe.positions(m))) for m in probe.states)
        assert stamp_s(probe.states[-1]) > asked  # the sim kept publishing throughout
