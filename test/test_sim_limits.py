"""sim_robot keeps commands within the URDF velocity and position limits."""

import numpy as np
import pytest
from ros_graph import RosGraph
from sim_probe import SimProbe

from actionmap_teleop.robot.panda import READY_POSE, joint_limits


def test_velocity_is_scaled_keeping_its_direction_and_stops_at_a_position_limit():
    limits = joint_limits()
    home = READY_POSE.copy()
    home[6] = limits.upper[6] - 0.3
    fast = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 10.0])
    with RosGraph() as graph:
        probe = SimProbe(graph, home_pose=home.tolist())
        probe.send(fast)
        assert graph.spin_until(lambda: probe.velocities()[6] > 0, timeout=3.0)
        first = probe.velocities()[:7]
        probe.stream(fast, 0.4)
        skew = np.array([1.0, -4.0, 0.5, 0.0, 0.0, 0.0, 0.0])
        probe.stream(skew, 0.05)
        scaled = probe.velocities()[:7]
        graph.spin_for(0.3)
    assert first[6] == pytest.approx(limits.velocity[6])  # 10 rad/s -> the joint 7 limit
    np.testing.assert_array_equal(probe.positions(probe.states[-1])[6], limits.upper[6])
    assert any(line.startswith("position limit reached at panda_joint7") for line in probe.logs)
    assert np.max(np.abs(scaled) / limits.velocity) == pytest.approx(1.0)
    np.testing.assert_allclose(scaled / np.linalg.norm(scaled), skew / np.linalg.norm(skew), atol=1e-12)
