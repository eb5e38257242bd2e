"""Message helpers shared by the nodes: stamps and ages, joint picking, command arrays, JSON strings."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.time import Time as RclTime
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from actionmap_teleop.status_codes import Problem, StatusCode


def stamp_age(now: RclTime, stamp: Time) -> float:
    """Seconds from a header stamp to `now` (negative for a stamp in the future)."""
    return (now.nanoseconds - (stamp.sec * 1_000_000_000 + stamp.nanosec)) * 1e-9


def is_fresh(now: RclTime, stamp: Time, timeout: float) -> bool:
    """A stamp counts as fresh only within `timeout` of now, on either side.

    A stamp far in the future (another clock: sim time vs wall time) is as untrustworthy
    as an old one, so it is stale too rather than fresh forever.
    """
    return abs(stamp_age(now, stamp)) <= timeout


# A stamp this far from now is not late, it is from another clock (sim time vs wall time,
# a machine with an unsynchronised clock): say so, and treat it as stale like any other.
OTHER_CLOCK_S = 600.0


def stamp_problem(
    now: RclTime, stamp: Time, timeout: float, what: str = "input", code: StatusCode = StatusCode.STALE_INPUT
) -> Problem | None:
    """None when the stamp is fresh (see is_fresh), else why not, for the log and status.

    Any stale stamp is `code` (STALE_INPUT; STALE_STATE for a joint state): the caller
    says what the stamp belongs to.
    """
    age = stamp_age(now, stamp)
    if abs(age) <= timeout:
        return None
    when = stamp.sec + stamp.nanosec * 1e-9
    if stamp.sec == 0 and stamp.nanosec == 0:
        return Problem(code, f"{what} is not stamped (stamp 0): its age is unknown")
    if abs(age) > OTHER_CLOCK_S:
        return Problem(code, (
            f"{what} stamp {when:.3f} s is {age:+.0f} s off this node's clock "
            f"({now.nanoseconds * 1e-9:.3f} s): another clock (sim time vs wall time?)"
        ))
    if age < 0:
        return Problem(code, f"{what} stamp is {-age:.3f} s in the future (limit {timeout:g} s)")
    return Problem(code, f"{what} is {age:.3f} s old (timeout {timeout:g} s)")


def is_unstamped(stamp: Time) -> bool:
    return stamp.sec == 0 and stamp.nanosec == 0


class ReceiptStamp:
    """Stamps an unstamped message (stamp 0) with the time it was received, warning once.

    `ros2 topic pub /joy sensor_msgs/msg/Joy "{axes: [0.0, 0.5]}"` sends stamp 0: its age is
    unknown, so it gets the receipt time (the most it can be trusted) and one WARN saying
    so, instead of being ignored as stale without a word.
    """

    def __init__(self, logger, what: str, topic: str) -> None:
        self.logger, self.what, self.topic = logger, what, topic
        self.warned = False

    def apply(self, header, now: RclTime) -> None:
        if not is_unstamped(header.stamp):
            return
        header.stamp = now.to_msg()
        if not self.warned:
            self.warned = True
            self.logger.warn(
                f"{self.what} on {self.topic} is not stamped (stamp 0): using the time it was received. "
                'Stamp it to have its age checked (ros2 topic pub: "{header: {stamp: now}, ...}")')


def pick_joints(msg: JointState, names: Sequence[str]) -> np.ndarray | None:
    """Positions of `names` in that order, or None if one is missing or non-finite."""
    q, _ = joint_problem(msg, names)
    return q


def joint_problem(msg: JointState, names: Sequence[str]) -> tuple[np.ndarray | None, Problem | None]:
    """(positions of `names` in that order, None) or (None, what is wrong with the message).

    Extra and reordered joints are fine (picked by name); a missing, duplicated or
    non-finite one is not, nor a position array that does not match the names. The
    problem's code is NONFINITE_INPUT for a NaN/Inf position, INVALID_INPUT for the rest.
    """
    if len(msg.position) != len(msg.name):
        return None, Problem(StatusCode.INVALID_INPUT,
                             f"joint state has {len(msg.name)} names but {len(msg.position)} positions")
    index = {n: i for i, n in enumerate(msg.name)}
    missing = [n for n in names if n not in index]
    if missing:
        return None, Problem(StatusCode.INVALID_INPUT, "joint state lacks " + ", ".join(missing))
    if len(index) != len(msg.name) and any(list(msg.name).count(n) > 1 for n in names):
        return None, Problem(StatusCode.INVALID_INPUT, "joint state names a joint twice")
    q = np.array([msg.position[index[n]] for n in names], dtype=float)
    if not np.all(np.isfinite(q)):
        bad = [n for n, v in zip(names, q, strict=True) if not np.isfinite(v)]
        return None, Problem(StatusCode.NONFINITE_INPUT, "non-finite joint position for " + ", ".join(bad))
    return q, None


def velocity_command(qdot: np.ndarray, msg: Float64MultiArray | None = None) -> Float64MultiArray:
    """A ros2_control forward-command message; refuses to carry a non-finite value.

    With `msg`, that message is filled and returned (a control loop reuses one: publish
    serialises it at once), which saves building a message per period.
    """
    values = np.asarray(qdot, dtype=float).tolist()
    if not all(map(math.isfinite, values)):
        raise ValueError("refusing to publish a non-finite joint velocity")
    if msg is None:
        return Float64MultiArray(data=values)
    msg.data = values
    return msg


def parse_json_message(text: str) -> dict[str, Any] | None:
    """The JSON object in a std_msgs/String, or None (not JSON, or not an object)."""
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, TypeError):
        return None
    return doc if isinstance(doc, dict) else None
