"""The reset service returns to home, safely while commands stream in."""

import numpy as np
from ros_graph import RosGraph
from sim_probe import SimProbe, stamp_s
from std_msgs.msg import Bool, Float64MultiArray

from actionmap_teleop.robot.panda import READY_POSE

HOME = np.concatenate([READY_POSE, [0.04, 0.04]])


def test_reset_while_commands_stream_in():
    with RosGraph() as graph:
        probe = SimProbe(graph)
        streamer = probe.node.create_timer(
            0.01, lambda: probe.command_pub.publish(Float64MultiArray(data=[0.5, 0.3, 0, 0, 0, 0, 0]))
        )
        probe.gripper_pub.publish(Bool(data=True))
        graph.spin_for(0.3)
        away = probe.positions()
        asked = probe.now()
        response = probe.reset()
        graph.spin_for(0.1)
        streamer.cancel()
    assert response.success
    assert not np.allclose(away[:7], READY_POSE) and away[7] < 0.04  # it had moved and was closing
    after = probe.states_after(asked)
    homes = [m for m in after if np.array_equal(probe.positions(m), HOME)]
    assert homes, "no joint state at the home pose after the reset"
    np.testing.assert_array_equal(probe.velocities(homes[0]), np.zeros(9))
    # The stream goes on after the reset, and moves the arm again from home.
    assert np.any(probe.velocities(after[-1]) != 0)


def test_a_command_held_before_the_reset_is_not_executed_after_it():
    with RosGraph() as graph:
        probe = SimProbe(graph, command_timeout=3.0)  # the held command would stay fresh
        probe.stream([0.5, 0, 0, 0, 0, 0, 0], 0.2)
        response = probe.reset()
        done = probe.now()
        graph.spin_for(0.5)
    assert response.success
    late = probe.states_after(done)
    assert len(late) > 20
    for msg in late:
        np.testing.assert_array_equal(probe.positions(msg), HOME)
        np.testing.assert_array_equal(probe.velocities(msg), np.zeros(9))
    assert stamp_s(late[-1]) > done + 0.3
