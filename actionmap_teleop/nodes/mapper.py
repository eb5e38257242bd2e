"""`mapper`: a learned action map turning a 2-D action into joint velocities.

Subscribes to the action (sensor_msgs/Joy with exactly n axes, from `joy_input`; a
button 0 of 0 means the deadman is released) and to sensor_msgs/JointState, and at
`rate_hz` publishes std_msgs/Float64MultiArray joint velocities (rad/s, the model's
joint order) on the sim's command topic. It halts — publishes zero once, then
nothing — when the action or the joint state is older than `input_timeout` by header
stamp, when the deadman is released, or when the model returns a non-finite value.
"""

from __future__ import annotations

import numpy as np
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Float64MultiArray

from actionmap_teleop.control.map_command import MapCommand
from actionmap_teleop.maps.model_file import load_map
from actionmap_teleop.resources import model_file
from actionmap_teleop.robot.panda import ARM_JOINTS
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.messages import is_fresh, pick_joints, velocity_command
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.runner import run_node

PARAMS = [
    Param("model", str, "TorchScript action-map file; empty = the bundled default_model"),
    Param("default_model", str, "bundled map (in models/) used when `model` is empty"),
    Param("rate_hz", float, "control rate of the published joint velocities", (1.0, 1000.0)),
    Param("input_timeout", float, "halt when the action or joint state is older than this (s)", (0.01, 5.0)),
    Param("speed_scale", float, "multiplies the map's velocity before the limits", (0.0, 2.0)),
    Param("zero_offset", bool, "subtract f(x, 0) for maps not odd by construction (AE)"),
    Param("action_topic", str, "input action (sensor_msgs/Joy with n axes)"),
    Param("joint_state_topic", str, "robot joint states (sensor_msgs/JointState)"),
    Param("command_topic", str, "joint velocity commands (std_msgs/Float64MultiArray)"),
]


class MapperNode(Node):
    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__("mapper", context=context)
        self.params = p = declare_parameters(self, PARAMS, "mapper.yaml", overrides)
        path = p["model"] or str(model_file(p["default_model"]))
        self.map = load_map(path, joint_names=ARM_JOINTS)
        self.command = MapCommand(self.map, p["speed_scale"], p["zero_offset"])
        self.joints = list(self.map.metadata.joint_names)
        self.timeout = p["input_timeout"]
        self.action: Joy | None = None
        self.state: JointState | None = None
        self.halted = True  # nothing moves before fresh input arrives
        self.halt_reason = "waiting for input"
        self.pub = self.create_publisher(Float64MultiArray, p["command_topic"], topics.CONTROL_QOS)
        self.create_subscription(Joy, p["action_topic"], self._on_action, topics.CONTROL_QOS)
        self.create_subscription(JointState, p["joint_state_topic"], self._on_state, topics.CONTROL_QOS)
        self.timer = self.create_timer(1.0 / p["rate_hz"], self._tick)
        meta = self.map.metadata
        self.get_logger().info(
            f"loaded {meta.kind.upper()} map {path} ({self.map.parameter_count} parameters, "
            f"Lipschitz bound {meta.lipschitz_bound:.3g}); {p['action_topic']} + "
            f"{p['joint_state_topic']} -> {p['command_topic']} at {p['rate_hz']:g} Hz"
        )

    def _on_action(self, msg: Joy) -> None:
        self.action = msg

    def _on_state(self, msg: JointState) -> None:
        self.state = msg

    def _inputs(self, now: Time) -> tuple[np.ndarray, np.ndarray] | str:
        """(q, a) when both inputs are fresh and valid, else the reason to halt."""
        if self.action is None or not is_fresh(now, self.action.header.stamp, self.timeout):
            return "stale action input"
        if self.state is None or not is_fresh(now, self.state.header.stamp, self.timeout):
            return "stale joint state"
        if len(self.action.buttons) > 0 and self.action.buttons[0] == 0:
            return "deadman released"
        a = np.asarray(self.action.axes, dtype=float)
        if a.shape != (self.map.metadata.action_dim,) or not np.all(np.isfinite(a)):
            return f"invalid action {list(self.action.axes)}"
        q = pick_joints(self.state, self.joints)
        if q is None:
            return "joint state misses a model joint or is not finite"
        return q, a

    def _tick(self) -> None:
        inputs = self._inputs(self.get_clock().now())
        if isinstance(inputs, str):
            self._halt(inputs)
            return
        command = self.command(*inputs)
        if command is None:
            self._halt("the model returned a non-finite velocity")
            return
        if self.halted:
            self.get_logger().info("input fresh: commanding motion")
        self.halted = False
        self.pub.publish(velocity_command(command.velocity))

    def _halt(self, reason: str) -> None:
        """Publish zero once on the transition to halted, then nothing."""
        if not self.halted:
            self.pub.publish(velocity_command(np.zeros(len(self.joints))))
            self.get_logger().warn(f"halted: {reason}")
        elif reason != self.halt_reason:
            self.get_logger().info(f"halted: {reason}", throttle_duration_sec=2.0)
        self.halted, self.halt_reason = True, reason


def main(args: list[str] | None = None) -> int:
    return run_node(MapperNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
