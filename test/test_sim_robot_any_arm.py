"""`sim_robot -p robot:=ur5` as a real process: /joint_states has the UR5's joints (then its
generic gripper's), /robot_description loads in Pinocchio with those joints, a 6-value command
moves it, a 7-value one is refused in the status; an unknown robot exits with one line."""

from __future__ import annotations

import sys

import numpy as np
import pinocchio as pin
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from ros2_cli import NodeProcess
from ros_graph import RosGraph
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from visualization_msgs.msg import Marker, MarkerArray

from actionmap_teleop.nodes.sim_robot import SimRobotNode
from actionmap_teleop.robot.profile import load_profile
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.status import StatusCode, read_status
from actionmap_teleop.sim.scene import load_scene_for

STARTUP_S = 90.0  # imports and DDS discovery on a busy 2-core machine
UR5_FINGERS = ("ur5_finger_joint1", "ur5_finger_joint2")


class Listener:
    """The test's view of the sim: joint states, its description, its statuses."""

    def __init__(self, g: RosGraph) -> None:
        node = g.node("any_arm_test")
        self.states: list[JointState] = []
        self.descriptions: list[String] = []
        self.statuses: list[tuple[StatusCode | None, str]] = []
        node.create_subscription(JointState, topics.JOINT_STATES, self.states.append, topics.CONTROL_QOS)
        node.create_subscription(String, topics.ROBOT_DESCRIPTION, self.descriptions.append,
                                 topics.LATCHED_QOS)
        node.create_subscription(DiagnosticStatus, topics.ROBOT_STATUS,
                                 lambda m: self.statuses.append(read_status(m)), topics.STATUS_QOS)
        self.command = node.create_publisher(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND,
                                             topics.CONTROL_QOS)

    def stream(self, g: RosGraph, values: list[float], seconds: float) -> None:
        """Send `values` every 10 ms for `seconds`."""
        for _ in range(round(seconds / 0.01)):
            self.command.publish(Float64MultiArray(data=values))
            g.spin_for(0.01)


def test_sim_robot_runs_a_ur5():
    ur5 = load_profile("ur5")
    with RosGraph() as g:
        listen = Listener(g)
        sim = NodeProcess("sim_robot", g.domain_id, "-p", "robot:=ur5")
        try:
            assert g.spin_until(lambda: listen.states and listen.descriptions, STARTUP_S), sim.output
            # The start-up line is read from the process's stderr by a thread: it may trail the first state.
            assert sim.wait_for("ur5 (ur5.yaml) sim at 100 Hz", 10.0), sim.output
            state = listen.states[-1]
            assert tuple(state.name) == ur5.arm_joints + UR5_FINGERS
            np.testing.assert_allclose(state.position[:6], ur5.home_pose())
            model = pin.buildModelFromXML(listen.descriptions[-1].data)
            assert tuple(model.names[1:]) == tuple(state.name)

            listen.stream(g, [0.1] * 6, 0.5)
            moved = np.array(listen.states[-1].position[:6]) - ur5.home_pose()
            assert np.all(moved > 0.01), moved

            listen.stream(g, [0.1] * 7, 0.3)
            codes = [c for c, _ in listen.statuses[-5:]]
            assert StatusCode.INVALID_INPUT in codes, listen.statuses[-5:]
            reasons = [r for c, r in listen.statuses if c == StatusCode.INVALID_INPUT]
            assert "expected 6 joint velocities, got 7" in reasons[-1]
            held = np.array(listen.states[-1].position[:6])
            g.spin_for(0.2)
            np.testing.assert_array_equal(listen.states[-1].position[:6], held)
        finally:
            sim.stop()


@pytest.mark.parametrize("robot", ["ur10", "xarm7"])
def test_robot_description_loads_in_pinocchio_with_the_joint_states_joints(robot):
    """The other shipped arms (the UR5 above, the Panda in test_sim_robot_description.py)."""
    profile = load_profile(robot)
    with RosGraph() as g:
        listen = Listener(g)
        sim = NodeProcess("sim_robot", g.domain_id, "-p", f"robot:={robot}")
        try:
            assert g.spin_until(lambda: listen.states and listen.descriptions, STARTUP_S), sim.output
            state = listen.states[-1]
            assert tuple(state.name[:len(profile.arm_joints)]) == profile.arm_joints
            model = pin.buildModelFromXML(listen.descriptions[-1].data)
            assert tuple(model.names[1:]) == tuple(state.name)
        finally:
            sim.stop()


@pytest.mark.parametrize("robot, says", [
    ("ur3", "unknown robot 'ur3': the bundled robots are panda, so101, ur10, ur5, xarm7"),
    ("so101", "robot so101: the sim cannot simulate its gripper"),
])
def test_a_robot_the_sim_cannot_run_exits_with_one_line(robot, says):
    with RosGraph() as g:
        sim = NodeProcess("sim_robot", g.domain_id, "-p", f"robot:={robot}")
        rc = sim.finish(timeout=STARTUP_S)
    lines = [line for line in sim.lines if line.strip()]
    assert rc != 0
    assert len(lines) == 1 and says in lines[0], sim.output
    assert "Traceback" not in sim.output


def test_hand_pose_and_scene_markers_follow_the_xarm7_and_its_scene():
    xarm7 = load_profile("xarm7")
    scene = load_scene_for(xarm7)  # the Panda's, moved in to 0.9
    poses: list[PoseStamped] = []
    markers: list[MarkerArray] = []
    with RosGraph() as g:
        g.add(SimRobotNode(context=g.context, overrides={"robot": "xarm7"}))
        node = g.node("xarm7_viewer")
        node.create_subscription(PoseStamped, topics.HAND_POSE, poses.append, topics.CONTROL_QOS)
        node.create_subscription(MarkerArray, topics.SCENE_MARKERS, markers.append, topics.LATCHED_QOS)
        assert g.spin_until(lambda: poses and markers, 10.0)
    hand, _ = xarm7.kinematics().forward(xarm7.home_pose())  # link_eef
    p = poses[-1].pose.position
    np.testing.assert_allclose([p.x, p.y, p.z], hand, atol=1e-6)
    assert poses[-1].header.frame_id == "link_base"
    cup = next(m for m in markers[-1].markers if m.action == Marker.ADD and m.ns == "cup")
    assert cup.header.frame_id == "link_base"
    c = cup.pose.position
    np.testing.assert_allclose([c.x, c.y, c.z], scene.object("cup").position, atol=1e-9)
    assert scene.object("cup").position[:2] == pytest.approx((0.45, -0.225))


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
