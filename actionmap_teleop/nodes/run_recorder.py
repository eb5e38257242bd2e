"""`RunRecorderNode`: records a live run to memory for its bag (not an executable).

`teleop --video` adds it to its graph: the joint states, the cup's state, the stick (/joy
and the map's /action), the gripper command, the mode, the sim's status and the task
monitor's events and outcome, each message with its receive time on the node clock.
`write(bag)` writes them to a rosbag2 bag with a /run_info record first (the interface and
what recorded it), which the `render` tool (actionmap_teleop.sim.run_log) reads back.
Overrides (plain values, not ROS parameters): `interface`, `source`, `robot` (the arm, so
`render` draws it), `tick_s` (a lockstep run).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Bool, String

from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.bag import write_messages
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.sim import run_log

NODE_NAME = "run_recorder"

# Every message counts (the bag is the record): deep, reliable, volatile queues; the latched
# mode is read with its own profile so the mode at start-up is in the bag too.
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)

RECORDED: tuple[tuple[type, str, str, QoSProfile], ...] = (
    (JointState, topics.JOINT_STATES, "sensor_msgs/msg/JointState", RECORD_QOS),
    (String, topics.CUP_STATE, "std_msgs/msg/String", RECORD_QOS),
    (Joy, topics.JOY, "sensor_msgs/msg/Joy", JOY_QOS),
    (Joy, topics.ACTION, "sensor_msgs/msg/Joy", RECORD_QOS),
    (Bool, topics.GRIPPER_COMMAND, "std_msgs/msg/Bool", RECORD_QOS),
    (String, topics.MODE, "std_msgs/msg/String", topics.MODE_QOS),
    (DiagnosticStatus, topics.ROBOT_STATUS, "diagnostic_msgs/msg/DiagnosticStatus", RECORD_QOS),
    (String, topics.TASK_EVENTS, "std_msgs/msg/String", RECORD_QOS),
    (String, topics.TASK_OUTCOME, "std_msgs/msg/String", RECORD_QOS),
)


class RunRecorderNode(PackageNode):
    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.info: dict[str, Any] = {"source": "teleop", **(overrides or {})}
        if self.get_namespace() != "/":  # the bag's topics are the root names (topics.root_name)
            self.info.setdefault("namespace", self.get_namespace())
        self.messages: list[tuple[str, str, int, Any]] = []
        for msg_type, topic, type_name, qos in RECORDED:
            self.create_subscription(msg_type, topic, self._recorder(topic, type_name), qos)

    def _recorder(self, topic: str, type_name: str):
        name = topics.root_name(topic)  # the bag's name in any namespace (render reads /joint_states)

        def on_message(msg) -> None:
            self.messages.append((name, type_name, self.get_clock().now().nanoseconds, msg))

        return on_message

    def write(self, bag: str | Path) -> int:
        """Write the run so far to a new bag folder (an old bag there is replaced); the message count."""
        if not self.messages:
            raise ValueError("nothing was recorded")
        t0 = min(m[2] for m in self.messages)
        topic, msgtype, text = run_log.run_info_message(self.info)
        bag = Path(bag)
        bag.parent.mkdir(parents=True, exist_ok=True)
        return write_messages(bag, [(topic, msgtype, t0, String(data=text)), *self.messages], overwrite=True)
