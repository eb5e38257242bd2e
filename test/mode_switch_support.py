"""Test side of the mode_switch tests: a joystick that repeats like joy's autorepeat, and
recorders of what the nodes publish. Real messages over real DDS; nothing is mocked."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pinocchio as pin
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_graph import RosGraph
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Float64MultiArray, String

from actionmap_teleop.robot.panda import ARM_JOINTS, PandaKinematics
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.messages import pick_joints

N_BUTTONS = 12  # the Extreme 3D Pro has 12, enough for every preset


class Joystick:
    """Publishes the current stick/buttons on /joy at `rate_hz` while `active`."""

    def __init__(self, node: Node, rate_hz: float = 50.0, n_axes: int = 6) -> None:
        self.node = node
        self.pub = node.create_publisher(Joy, topics.JOY, 10)
        self.axes = [0.0] * n_axes
        self.buttons = [0] * N_BUTTONS
        self.active = True
        node.create_timer(1.0 / rate_hz, self._tick)

    def _tick(self) -> None:
        if self.active:
            self.publish()

    def publish(self) -> None:
        msg = Joy(axes=[float(a) for a in self.axes], buttons=list(self.buttons))
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)

    def stick(self, h: float, v: float) -> None:
        self.axes[0], self.axes[1] = h, v
        self.publish()


def press(graph, joy: Joystick, button: int, hold_s: float = 0.1) -> None:
    """A real press: down for a while (several repeated messages), then up."""
    joy.buttons[button] = 1
    joy.publish()
    graph.spin_for(hold_s)
    joy.buttons[button] = 0
    joy.publish()
    graph.spin_for(hold_s)


class Recorder:
    """Keeps every joint velocity command (with arrival time), mode and joint state."""

    def __init__(self, node: Node) -> None:
        self.commands: list[tuple[float, list[float]]] = []
        self.modes: list[str] = []
        self.joint_states: list[JointState] = []
        self.hand_poses: list[PoseStamped] = []
        node.create_subscription(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND, self._on_cmd, 100)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(String, topics.MODE, lambda m: self.modes.append(m.data), latched)
        # Best effort matches the sim's publishers whatever their reliability.
        node.create_subscription(JointState, topics.JOINT_STATES, self.joint_states.append,
                                 qos_profile_sensor_data)
        node.create_subscription(PoseStamped, topics.HAND_POSE, self.hand_poses.append,
                                 qos_profile_sensor_data)

    def _on_cmd(self, msg: Float64MultiArray) -> None:
        self.commands.append((time.monotonic(), list(msg.data)))

    def commands_since(self, t: float) -> list[list[float]]:
        return [c for (tc, c) in self.commands if tc >= t]

    def hand(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Latest hand position (3,) and rotation matrix (3, 3) from /hand_pose."""
        if not self.hand_poses:
            return None
        pose = self.hand_poses[-1].pose
        p = np.array([pose.position.x, pose.position.y, pose.position.z])
        o = pose.orientation
        quat = pin.Quaternion(o.w, o.x, o.y, o.z)  # Pinocchio takes (w, x, y, z)
        return p, quat.toRotationMatrix()

    def arm_q(self) -> np.ndarray | None:
        if not self.joint_states:
            return None
        return pick_joints(self.joint_states[-1], ARM_JOINTS)


@contextmanager
def sim_teleop(mode_overrides: dict | None = None) -> Iterator[tuple]:
    """The real sim robot and mode_switch on one executor, plus the test's joystick and
    recorder; yields (graph, mode_switch node, joystick, recorder) once the sim is heard."""
    from actionmap_teleop.graph import Interface, JoySource, live_loop, with_overrides

    loop = live_loop(Interface("mode_switching"), JoySource("none"))
    with RosGraph(with_overrides(loop, {"mode_switch": mode_overrides or {}})) as g:
        node = g["mode_switch"]
        test = g.node("mode_switch_test")
        joy, rec = Joystick(test), Recorder(test)
        heard = g.spin_until(lambda: rec.arm_q() is not None and rec.hand() is not None and rec.modes, 10.0)
        assert heard, "no joint state, hand pose or mode from the nodes"
        yield g, node, joy, rec


class Hand:
    """The hand pose by PandaKinematics FK of the latest /joint_states: the frame
    mode_switch controls, whatever frame /hand_pose reports."""

    def __init__(self, rec: Recorder) -> None:
        self.rec = rec
        self.kin = PandaKinematics()

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.kin.forward(self.rec.arm_q())

    def motion_from(self, start: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """(dx, dy, dz, rx, ry, rz): displacement and base-frame rotation vector since `start`."""
        p, r = self.pose()
        return np.concatenate([p - start[0], pin.log3(r @ start[1].T)])


def settle(graph, rec: Recorder, quiet_s: float = 0.3, timeout: float = 5.0) -> bool:
    """Wait until the joint state has not changed for `quiet_s`."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        q0 = rec.arm_q()
        graph.spin_for(quiet_s)
        q1 = rec.arm_q()
        if q0 is not None and q1 is not None and np.allclose(q0, q1, atol=1e-6):
            return True
    return False
