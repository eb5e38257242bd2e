"""Default topic and service names and the QoS profiles every node uses.

Names follow the ROS conventions: `joy` from the joy driver, `joint_states`, and
the ros2_control forward-command controller's `commands` topic for joint velocities.
They are relative, so `-r __ns:=/left` moves a whole graph (`/left/joy`, `/left/joint_states`,
...) and `-r joy:=/my_joy` remaps one; in the root namespace each resolves to the absolute
name of before (`/joy`). Only /diagnostics stays absolute: diagnostic_updater publishes there
and diagnostic_aggregator reads it, one topic for the whole system (each status is named by
its node's fully qualified name, so /left/mapper and /right/mapper stay apart).
Bags are files about one arm: their topics keep the root-namespace names (`root_name`).
"""

from __future__ import annotations

import ctypes
import functools
import weakref
from collections.abc import Callable
from dataclasses import dataclass

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_policy_name_from_kind,
    qos_profile_sensor_data,
)
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rclpy.type_support import check_is_valid_msg_type

from actionmap_teleop.joy.msgs import JOY_QOS  # depth 10 like the joy driver: presses are not overwritten

JOY = "joy"
ACTION = "action"  # sensor_msgs/Joy with exactly n axes: the map's input
JOINT_STATES = "joint_states"
JOINT_VELOCITY_COMMAND = "forward_velocity_controller/commands"
HAND_POSE = "hand_pose"
GRIPPER_COMMAND = "gripper/command"  # std_msgs/Bool: True closes the fingers
RESET_SERVICE = "reset"
MODE = "mode_switch/mode"  # mode_switch's ~/mode, seen from its namespace
STATUS = "~/status"  # diagnostic_msgs/DiagnosticStatus of every node that commands motion
ROBOT_STATUS = "sim_robot/status"  # the sim's ~/status, read by mapper and mode_switch
DIAGNOSTICS = "/diagnostics"  # diagnostic_msgs/DiagnosticArray: the same statuses, for diagnostic_aggregator
ROBOT_DESCRIPTION = "robot_description"  # std_msgs/String: the URDF the sim simulates (latched)
SCENE_MARKERS = "scene_markers"  # visualization_msgs/MarkerArray: the study scene (latched)
CUP_STATE = "cup_state"  # std_msgs/String JSON: the sim's task state, for task_monitor
TASK_EVENTS = "task/events"  # std_msgs/String JSON: task_monitor's events
TASK_OUTCOME = "task/outcome"  # std_msgs/String JSON: task_monitor's outcome of a trial (latched)


def root_name(topic: str) -> str:
    """`topic` as a node in the root namespace resolves it (`joint_states` -> `/joint_states`).

    Bags record each topic under this name whatever namespace recorded it: a bag is one arm's
    run, and render, analyze and the demo loaders read it (and every older bag) by these names."""
    return topic if topic.startswith("/") else "/" + topic


# Control streams keep only the newest message: a late command is never worth queueing.
CONTROL_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# Latched so a late subscriber (a GUI, a logger) learns the current mode at once.
MODE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# What viewers (robot_state_publisher, RViz, Foxglove) read once, whenever they join:
# /robot_description (robot_state_publisher's own profile) and /scene_markers.
LATCHED_QOS = MODE_QOS

# Status at the control rate and the sim's task state (/cup_state): every change matters,
# so a short reliable queue lets a monitor see every transition (a code, a grasp, a release).
STATUS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# Best effort (depth 5) matches a publisher of any reliability; mode_switch reads joint states so.
SENSOR_QOS = qos_profile_sensor_data


@dataclass(frozen=True)
class TopicQoS:
    """One row of the documented QoS table (README, Topics)."""

    topic: str
    type: str
    publisher_qos: QoSProfile
    subscriber_qos: dict[str, QoSProfile]  # node name -> the profile it subscribes with
    publishers: tuple[str, ...]


# Every topic of the live loop with the profile of each side. test/test_qos_profiles.py
# checks the running nodes against this table, so it cannot go out of date silently.
QOS_TABLE: tuple[TopicQoS, ...] = (
    TopicQoS(JOY, "sensor_msgs/Joy", JOY_QOS, {"joy_input": JOY_QOS, "mode_switch": JOY_QOS},
             ("joy_player", "joy_script", "joystick", "sim_user")),
    TopicQoS(ACTION, "sensor_msgs/Joy", CONTROL_QOS, {"mapper": CONTROL_QOS}, ("joy_input",)),
    TopicQoS(JOINT_STATES, "sensor_msgs/JointState", CONTROL_QOS,
             {"mapper": CONTROL_QOS, "mode_switch": SENSOR_QOS}, ("sim_robot",)),
    TopicQoS(JOINT_VELOCITY_COMMAND, "std_msgs/Float64MultiArray", CONTROL_QOS,
             {"sim_robot": CONTROL_QOS}, ("mapper", "mode_switch", "cmd_guard")),
    TopicQoS("cmd_guard/commands", "std_msgs/Float64MultiArray", CONTROL_QOS, {"cmd_guard": CONTROL_QOS},
             ("mapper", "mode_switch")),
    TopicQoS("cmd_guard/status", "diagnostic_msgs/DiagnosticStatus", STATUS_QOS, {}, ("cmd_guard",)),
    TopicQoS(HAND_POSE, "geometry_msgs/PoseStamped", CONTROL_QOS, {}, ("sim_robot",)),
    TopicQoS(GRIPPER_COMMAND, "std_msgs/Bool", CONTROL_QOS, {"sim_robot": CONTROL_QOS}, ()),
    TopicQoS(MODE, "std_msgs/String", MODE_QOS, {}, ("mode_switch",)),
    TopicQoS(CUP_STATE, "std_msgs/String (JSON)", STATUS_QOS, {}, ("sim_robot",)),
    TopicQoS("cup_pose", "geometry_msgs/PoseStamped", CONTROL_QOS, {}, ("sim_robot",)),
    TopicQoS("mapper/status", "diagnostic_msgs/DiagnosticStatus", STATUS_QOS, {}, ("mapper",)),
    TopicQoS("mode_switch/status", "diagnostic_msgs/DiagnosticStatus", STATUS_QOS, {}, ("mode_switch",)),
    TopicQoS(ROBOT_STATUS, "diagnostic_msgs/DiagnosticStatus", STATUS_QOS,
             {"mapper": STATUS_QOS, "mode_switch": STATUS_QOS}, ("sim_robot",)),
    TopicQoS(DIAGNOSTICS, "diagnostic_msgs/DiagnosticArray", STATUS_QOS, {},
             ("mapper", "mode_switch", "sim_robot", "cmd_guard")),
    TopicQoS(ROBOT_DESCRIPTION, "std_msgs/String (URDF)", LATCHED_QOS, {}, ("sim_robot",)),
    TopicQoS(SCENE_MARKERS, "visualization_msgs/MarkerArray", LATCHED_QOS, {}, ("sim_robot",)),
)


def describe_qos(qos: QoSProfile) -> str:
    """'reliable, volatile, keep last 1' — the policies that decide compatibility."""
    history = f"keep last {qos.depth}" if qos.history == HistoryPolicy.KEEP_LAST else "keep all"
    return f"{qos.reliability.name.lower()}, {qos.durability.name.lower()}, {history}"


def _incompatible_warning(node: Node, topic: str, qos: QoSProfile, other: str) -> Callable:
    """A callback for rclpy's incompatible-QoS event that says plainly what is lost."""

    def warn(event) -> None:
        policy = qos_policy_name_from_kind(event.last_policy_kind)
        node.get_logger().warn(
            f"incompatible QoS on {node.resolve_topic_name(topic)}: "
            f"a {other} with a different {policy} policy was found; "
            f"this node uses ({describe_qos(qos)}); NO messages will flow between them "
            f"(total incompatible {other}s: {event.total_count})"
        )

    return warn


def subscribe(node: Node, msg_type, topic: str, callback: Callable, qos: QoSProfile):
    """create_subscription with a clear warning when a publisher's QoS cannot match ours."""
    events = SubscriptionEventCallbacks(incompatible_qos=_incompatible_warning(node, topic, qos, "publisher"))
    return node.create_subscription(msg_type, topic, callback, qos, event_callbacks=events)


def advertise(node: Node, msg_type, topic: str, qos: QoSProfile):
    """create_publisher with a clear warning when a subscriber's QoS cannot match ours."""
    events = PublisherEventCallbacks(incompatible_qos=_incompatible_warning(node, topic, qos, "subscriber"))
    return node.create_publisher(msg_type, topic, qos, event_callbacks=events)


# --- who sent it: the publisher GID of each received message ---------------------------------
# rclpy before 9.1 (Jazzy's 7.1) leaves rmw_message_info_t.publisher_gid out of the message
# info it hands a callback (rclpy#1466 added it later). `subscribe_with_publisher_gid` gives
# it in any rclpy: its subscription handle takes the message through
# rcl_take_serialized_message (ctypes, the same librcl rclpy runs on), which fills the whole
# rmw message info, and deserializes it (its cost per message: README, Benchmarks).
# The GID is that of the endpoint in get_publishers_info_by_topic (`endpoint_gid`).
PUBLISHER_GID = "publisher_gid"  # key in the message info: bytes, or absent where unknown
_GID_BYTES = 16  # RMW_GID_STORAGE_SIZE in Jazzy's rmw/types.h


class _Allocator(ctypes.Structure):
    _fields_ = [(name, ctypes.c_void_p) for name in ("allocate", "deallocate", "reallocate", "zero_allocate",
                                                     "state")]


class _Uint8Array(ctypes.Structure):  # rcl_serialized_message_t
    _fields_ = [("buffer", ctypes.POINTER(ctypes.c_uint8)), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", _Allocator)]


class _Gid(ctypes.Structure):
    _fields_ = [("implementation_identifier", ctypes.c_char_p), ("data", ctypes.c_uint8 * _GID_BYTES)]


class _MessageInfo(ctypes.Structure):  # rmw_message_info_t
    _fields_ = [("source_timestamp", ctypes.c_int64), ("received_timestamp", ctypes.c_int64),
                ("publication_sequence_number", ctypes.c_uint64),
                ("reception_sequence_number", ctypes.c_uint64),
                ("publisher_gid", _Gid), ("from_intra_process", ctypes.c_bool)]


@functools.cache
def _rcl() -> tuple[ctypes.CDLL, ctypes.CDLL]:
    """librcl and librcutils as rclpy loaded them (already in the process: found by name)."""
    rcl, rcutils = ctypes.CDLL("librcl.so"), ctypes.CDLL("librcutils.so")
    rcutils.rcutils_get_default_allocator.restype = _Allocator
    rcutils.rcutils_uint8_array_init.argtypes = [ctypes.POINTER(_Uint8Array), ctypes.c_size_t,
                                                 ctypes.POINTER(_Allocator)]
    rcutils.rcutils_uint8_array_fini.argtypes = [ctypes.POINTER(_Uint8Array)]
    rcl.rcl_take_serialized_message.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Uint8Array),
                                                ctypes.POINTER(_MessageInfo), ctypes.c_void_p]
    return rcl, rcutils


class _GidTakingSubscription(_rclpy.Subscription):
    """rclpy's subscription handle, taking each message with its full rmw message info.

    Executors (rclpy's and ros.lean_executor) call `handle.take_message(type, raw)`: this
    one returns what rclpy's does, plus `publisher_gid`."""

    def __init__(self, node_handle, msg_type, topic: str, qos) -> None:
        super().__init__(node_handle, msg_type, topic, qos)
        rcl, rcutils = _rcl()
        self._take = rcl.rcl_take_serialized_message
        self._buffer = _Uint8Array()
        allocator = rcutils.rcutils_get_default_allocator()
        if rcutils.rcutils_uint8_array_init(ctypes.byref(self._buffer), 256, ctypes.byref(allocator)) != 0:
            raise RuntimeError("cannot allocate a serialized-message buffer")
        weakref.finalize(self, rcutils.rcutils_uint8_array_fini, ctypes.byref(self._buffer))

    def take_message(self, msg_type, raw: bool):
        info = _MessageInfo()
        if self._take(self.pointer, ctypes.byref(self._buffer), ctypes.byref(info), None) != 0:
            return None  # nothing to take (RCL_RET_SUBSCRIPTION_TAKE_FAILED) or an error
        data = ctypes.string_at(self._buffer.buffer, self._buffer.buffer_length)
        msg = data if raw else deserialize_message(data, msg_type)
        return msg, {"source_timestamp": info.source_timestamp, "received_timestamp": info.received_timestamp,
                     "publication_sequence_number": info.publication_sequence_number,
                     "reception_sequence_number": info.reception_sequence_number,
                     PUBLISHER_GID: bytes(info.publisher_gid.data)}


def subscribe_with_publisher_gid(node: Node, msg_type, topic: str, callback: Callable, qos: QoSProfile):
    """`subscribe`, the callback called as callback(msg, info) with info[PUBLISHER_GID] the bytes of
    the sender's GID. Built as Node.create_subscription builds one, with the GID-taking handle.
    Where librcl cannot be reached through ctypes, a plain subscription (info without the GID: every
    sender admitted), with a warning: the sim must run even where arbitration cannot."""
    check_is_valid_msg_type(msg_type)  # imports the type support the handle needs
    try:
        _rcl()
    except (OSError, AttributeError) as err:
        node.get_logger().warn(f"{topic}: the sender of each message is unknown here ({err}): "
                               "commands from every publisher are accepted")
        return subscribe(node, msg_type, topic, callback, qos)
    with node.handle:
        handle = _GidTakingSubscription(node.handle, msg_type, topic, qos.get_c_qos_profile())
    events = SubscriptionEventCallbacks(incompatible_qos=_incompatible_warning(node, topic, qos, "publisher"))
    try:
        sub = Subscription(handle, msg_type, topic, callback, node.default_callback_group, qos, False,
                           event_callbacks=events)
    except Exception:
        handle.destroy_when_not_in_use()
        raise
    node.default_callback_group.add_entity(sub)
    node._subscriptions.append(sub)  # noqa: SLF001 - what create_subscription does
    node._wake_executor()  # noqa: SLF001
    for handler in sub.event_handlers:
        node.add_waitable(handler)
    return sub
