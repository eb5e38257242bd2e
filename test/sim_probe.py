"""Test helper: a real `sim_robot` node and the test's side of its topics, on one RosGraph."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Log
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import Trigger

from actionmap_teleop.nodes.sim_robot import SimRobotNode
from actionmap_teleop.ros import topics

RECORD_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


class SimProbe:
    """Publishes commands to sim_robot and records its joint states, hand poses and logs."""

    def __init__(self, graph, **overrides) -> None:
        self.graph = graph
        self.robot: SimRobotNode = graph.add(SimRobotNode(context=graph.context, overrides=overrides))
        self.node = node = graph.node("sim_probe")
        self.states: list[JointState] = []
        self.poses: list[PoseStamped] = []
        self.logs: list[str] = []
        node.create_subscription(JointState, topics.JOINT_STATES, self.states.append, RECORD_QOS)
        node.create_subscription(PoseStamped, topics.HAND_POSE, self.poses.append, RECORD_QOS)
        node.create_subscription(
            Log, "/rosout", lambda m: self.logs.append(m.msg) if m.name == "sim_robot" else None, RECORD_QOS
        )
        self.command_pub = node.create_publisher(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND,
                                                 topics.CONTROL_QOS)
        self.gripper_pub = node.create_publisher(Bool, topics.GRIPPER_COMMAND, topics.CONTROL_QOS)
        self.reset_client = node.create_client(Trigger, topics.RESET_SERVICE)
        assert graph.spin_until(
            lambda: self.command_pub.get_subscription_count() > 0
            and self.gripper_pub.get_subscription_count() > 0
            and self.reset_client.service_is_ready()
            and len(self.states) > 2,
            timeout=10.0,
        ), "sim_robot did not connect"

    def now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def send(self, values) -> None:
        """Publish raw command values (may be invalid on purpose)."""
        self.command_pub.publish(Float64MultiArray(data=[float(v) for v in values]))

    def stream(self, values, seconds: float, period: float = 0.01) -> None:
        """Publish the same command every `period` for `seconds` while spinning."""
        end = self.now() + seconds
        while self.now() < end:
            self.send(values)
            self.graph.spin_for(period)

    def reset(self, timeout: float = 5.0) -> Trigger.Response:
        return self.graph.call(self.reset_client, timeout=timeout)

    def positions(self, msg: JointState | None = None) -> np.ndarray:
        return np.array((msg or self.states[-1]).position)

    def velocities(self, msg: JointState | None = None) -> np.ndarray:
        return np.array((msg or self.states[-1]).velocity)

    def states_after(self, t: float) -> list[JointState]:
        return [m for m in self.states if stamp_s(m) > t]
