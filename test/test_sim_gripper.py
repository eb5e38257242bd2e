"""The gripper command (std_msgs/Bool, True = close) moves the fingers."""

import numpy as np
from ros_graph import RosGraph
from sim_probe import SimProbe
from std_msgs.msg import Bool


def test_gripper_closes_and_opens():
    with RosGraph() as graph:
        probe = SimProbe(graph, finger_speed=0.2)
        probe.gripper_pub.publish(Bool(data=True))
        assert graph.spin_until(lambda: probe.positions()[7] == 0.0, timeout=3.0), "did not close"
        closing = [m for m in probe.states if 0.0 < m.position[7] < 0.04]
        assert len(closing) > 5
        np.testing.assert_allclose([m.velocity[7:] for m in closing[1:-1]], -0.2, rtol=1e-9)
        probe.gripper_pub.publish(Bool(data=False))
        assert graph.spin_until(lambda: probe.positions()[7] == 0.04, timeout=3.0), "did not open"
    np.testing.assert_array_equal(probe.positions()[7:], [0.04, 0.04])
