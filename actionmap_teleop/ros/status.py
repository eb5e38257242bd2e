"""Status codes of the nodes that command motion, and their message on `~/status`.

In the spirit of moveit_servo's status codes: every control period the mapper and the
mode_switch node say what they are doing and why, so a halt is never silent; the sim
robot says it whenever its code changes and at `status_rate_hz` (20 Hz) in between.
No custom message types can be built here (no rosidl toolchain from PyPI), so the carrier
is the standard **diagnostic_msgs/DiagnosticStatus**:

    level        OK (0) / WARN (1) / ERROR (2) / STALE (3), from the code (LEVELS below)
    name         the node's fully qualified name, e.g. /mapper
    message      "CODE: reason", e.g. "STALE_INPUT: action is 0.35 s old (timeout 0.2 s)"
    hardware_id  "actionmap_teleop"
    values       KeyValue pairs: code (the name), halted ("true"/"false"), the control
                 loop's cycles and late_cycles (ros/realtime.py) and extras (e.g. scale)

`read_status(msg)` turns one back into (code, reason). The topic is the node's private
`~/status` (/mapper/status, /mode_switch/status, /sim_robot/status), QoS STATUS_QOS.
"""

from __future__ import annotations

import time
from enum import IntEnum

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.node import Node

from actionmap_teleop.ros import topics
from actionmap_teleop.ros.realtime import CycleMonitor

HARDWARE_ID = "actionmap_teleop"


class StatusCode(IntEnum):
    OK = 0
    # moving, but changed on the way
    VELOCITY_SCALED = 1  # the command was scaled down to the joint velocity limits
    JOINT_LIMIT = 2  # the command was scaled down (to zero at the bound) near a position limit
    SINGULARITY_SLOWDOWN = 3  # damping raised near a singularity (mode_switch)
    COLLISION_REFUSED = 4  # the sim refused a step that would collide
    # halted: zero sent, then nothing
    STALE_INPUT = 10  # action / Joy too old, from the future, or from another clock
    STALE_STATE = 11  # joint state too old (or from another clock)
    DEADMAN_RELEASED = 12
    NONFINITE_INPUT = 13  # NaN/Inf in the action, Joy axes or joint positions
    INVALID_INPUT = 14  # wrong length, missing joint: well-formed numbers, wrong shape
    NONFINITE_MODEL_OUTPUT = 15  # the map (or the DLS solve) returned NaN/Inf
    RESETTING = 16  # a reset is pending, or the node holds until the stick is centred
    COMMAND_TIMEOUT = 17  # the sim: no command younger than command_timeout


LEVELS: dict[StatusCode, bytes] = {
    StatusCode.OK: DiagnosticStatus.OK,
    StatusCode.VELOCITY_SCALED: DiagnosticStatus.WARN,
    StatusCode.JOINT_LIMIT: DiagnosticStatus.WARN,
    StatusCode.SINGULARITY_SLOWDOWN: DiagnosticStatus.WARN,
    StatusCode.COLLISION_REFUSED: DiagnosticStatus.WARN,
    StatusCode.STALE_INPUT: DiagnosticStatus.STALE,
    StatusCode.STALE_STATE: DiagnosticStatus.STALE,
    StatusCode.DEADMAN_RELEASED: DiagnosticStatus.OK,  # the operator let go: normal
    StatusCode.NONFINITE_INPUT: DiagnosticStatus.ERROR,
    StatusCode.INVALID_INPUT: DiagnosticStatus.ERROR,
    StatusCode.NONFINITE_MODEL_OUTPUT: DiagnosticStatus.ERROR,
    StatusCode.RESETTING: DiagnosticStatus.OK,
    StatusCode.COMMAND_TIMEOUT: DiagnosticStatus.STALE,
}

# Codes under which a node commands no motion (its output is zero or nothing).
HALTING = frozenset(c for c in StatusCode if c >= 10)


def status_message(
    name: str, code: StatusCode, reason: str, halted: bool, **values: object
) -> DiagnosticStatus:
    msg = DiagnosticStatus()
    msg.level = LEVELS[code]
    msg.name = name
    msg.message = f"{code.name}: {reason}"
    msg.hardware_id = HARDWARE_ID
    pairs = {"code": code.name, "halted": "true" if halted else "false"}
    pairs.update({k: str(v) for k, v in values.items()})
    msg.values = [KeyValue(key=k, value=v) for k, v in pairs.items()]
    return msg


def read_status(msg: DiagnosticStatus) -> tuple[StatusCode | None, str]:
    """(code, reason) of a status message; code None when it names no known code."""
    code = next((kv.value for kv in msg.values if kv.key == "code"), None)
    head, _, reason = msg.message.partition(": ")
    try:
        return StatusCode[code or head], reason
    except KeyError:
        return None, msg.message


class StatusPublisher:
    """`~/status` of one node; `publish(code, reason)` once per control period.

    With a CycleMonitor, every message also carries its counts (`cycles`, `late_cycles`).
    With min_period_s > 0 a call only publishes when the code changes or that long has
    passed (the sim robot's status: its subscribers want changes at once, not 500
    messages a second to take and parse).
    """

    def __init__(self, node: Node, topic: str = topics.STATUS, cycles: CycleMonitor | None = None,
                 min_period_s: float = 0.0) -> None:
        self.node = node
        self.cycles = cycles
        self.min_period_ns = int(min_period_s * 1e9)
        self._last_ns = -(1 << 62)
        self.name = node.get_fully_qualified_name()
        self.pub = topics.advertise(node, DiagnosticStatus, topic, topics.STATUS_QOS)
        self.code = StatusCode.OK
        self.reason = ""

    def publish(self, code: StatusCode, reason: str, halted: bool | None = None, **values: object) -> None:
        now = time.monotonic_ns()
        if code == self.code and now - self._last_ns < self.min_period_ns:
            return
        self._last_ns = now
        self.code, self.reason = code, reason
        halted = code in HALTING if halted is None else halted
        if self.cycles is not None:
            values.update(self.cycles.values())
        self.pub.publish(status_message(self.name, code, reason, halted, **values))
