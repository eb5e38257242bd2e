"""`HandPathRecorderNode`: records the hand's path from `/hand_pose` and the mode topic (not an executable).

`teleop` adds it to its graph to print the run's summary and plot the path (eval.hand_path).
"""

from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from std_msgs.msg import String

from actionmap_teleop.eval.hand_path import HandPath
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.node import PackageNode

NODE_NAME = "hand_path_recorder"


class HandPathRecorderNode(PackageNode):
    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.path = HandPath()
        self.create_subscription(PoseStamped, topics.HAND_POSE, self._on_pose, 10)
        self.create_subscription(String, topics.MODE, self._on_mode, 10)

    def _on_pose(self, msg: PoseStamped) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        self.path.add_pose(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, (p.x, p.y, p.z),
                           (q.w, q.x, q.y, q.z))

    def _on_mode(self, msg: String) -> None:
        self.path.add_mode(msg.data)
