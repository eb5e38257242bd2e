"""A bare rclpy relay, the transport floor for bench_live_loop: Joy in, Float64MultiArray out, on receipt.

    python bench/relay.py [--ros-args -r ...]   (bench_live_loop starts it in place of `mapper`)

It subscribes the action (sensor_msgs/Joy on /action, as the mapper does) and publishes
its axes, padded with zeros to the 7 joints, on the joint-velocity command topic as soon
as a message arrives: the same topics, the same QoS (topics.CONTROL_QOS), the same
executor (ros.runner.spin: a SingleThreadedExecutor, gc.freeze after start-up). No
model, no checks, no timer: what is left of the Joy -> command latency is DDS, the
executor and one Python callback.
"""

from __future__ import annotations

from rclpy.node import Node
from sensor_msgs.msg import Joy
from std_msgs.msg import Float64MultiArray

from actionmap_teleop.robot.panda import ARM_JOINTS
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.runner import run_node

PAD = [0.0] * len(ARM_JOINTS)


class RelayNode(Node):
    def __init__(self) -> None:
        super().__init__("relay")
        self.pub = topics.advertise(self, Float64MultiArray, topics.JOINT_VELOCITY_COMMAND,
                                    topics.CONTROL_QOS)
        topics.subscribe(self, Joy, topics.ACTION, self._on_action, topics.CONTROL_QOS)

    def _on_action(self, msg: Joy) -> None:
        axes = list(msg.axes)
        self.pub.publish(Float64MultiArray(data=axes + PAD[len(axes):]))


if __name__ == "__main__":
    raise SystemExit(run_node(RelayNode))
