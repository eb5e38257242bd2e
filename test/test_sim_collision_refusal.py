"""sim_robot refuses a command that drives the hand into the table and says why."""

import numpy as np
from ros_graph import RosGraph
from sim_probe import SimProbe

from actionmap_teleop.robot.panda import PandaKinematics


def test_hand_driven_into_the_table_holds_the_last_safe_pose():
    kin = PandaKinematics()
    with RosGraph() as graph:
        probe = SimProbe(graph)
        # A closed loop, like a Cartesian teleop: move the hand straight down at 0.4 m/s.
        down = np.array([0, 0, -0.4, 0, 0, 0])
        for _ in range(400):
            q = probe.positions()[:7]
            probe.send(np.linalg.pinv(kin.jacobian(q)) @ down)
            graph.spin_for(0.01)
            if any("collision" in line for line in probe.logs) and len(probe.states) > 30:
                break
        probe.stream(np.linalg.pinv(kin.jacobian(probe.positions()[:7])) @ down, 0.3)  # keep pushing
        held = probe.states[-20:]
    refusals = [line for line in probe.logs if line.startswith("collision")]
    assert refusals, "no collision was reported"
    assert "table" in refusals[0]
    for msg in held:  # still commanded down, not moving
        np.testing.assert_array_equal(probe.velocities(msg)[:7], np.zeros(7))
        np.testing.assert_array_equal(probe.positions(msg), probe.positions(held[0]))
    q = probe.positions(held[-1])
    assert probe.robot.sim.contacts(q[:7], q[7:]) == []  # the held pose is collision-free
    hand_z = kin.forward(q[:7])[0][2]
    assert 0.09 < hand_z < 0.2  # the fingertips (~0.11 m below the hand) stopped at the table
