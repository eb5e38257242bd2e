"""sensor_msgs/Joy helpers shared by the Joy sources (player, script, joystick)."""

from __future__ import annotations

from collections.abc import Sequence

from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Joy

# Like the joy driver (depth 10, reliable): a Joy stream carries button presses, and a
# mode switch must not miss a press because a newer message overwrote it in the queue.
JOY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def make_joy(stamp: Time, axes: Sequence[float], buttons: Sequence[int], frame_id: str = "joy") -> Joy:
    msg = Joy()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.axes = [float(a) for a in axes]
    msg.buttons = [int(b) for b in buttons]
    return msg


def zero_joy(stamp: Time, n_axes: int, n_buttons: int, frame_id: str = "joy") -> Joy:
    """All axes centred, all buttons released: what a source sends last so nothing keeps moving."""
    return make_joy(stamp, [0.0] * n_axes, [0] * n_buttons, frame_id)
