"""Default topic and service names and the QoS profiles every node uses.

Names follow the ROS conventions: `/joy` from the joy driver, `/joint_states`, and
the ros2_control forward-command controller's `commands` topic for joint velocities.
Every name is also a node parameter, so these are only the defaults.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

JOY = "/joy"
ACTION = "/action"  # sensor_msgs/Joy with exactly n axes: the map's input
JOINT_STATES = "/joint_states"
JOINT_VELOCITY_COMMAND = "/forward_velocity_controller/commands"
HAND_POSE = "/hand_pose"
GRIPPER_COMMAND = "/gripper/command"  # std_msgs/Bool: True closes the fingers
RESET_SERVICE = "/reset"
MODE = "/mode_switch/mode"

# Control streams keep only the newest message: a late command is never worth queueing.
CONTROL_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
