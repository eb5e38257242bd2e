"""Message helpers shared by the nodes: stamps and ages, joint picking, command arrays."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.time import Time as RclTime
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray


def stamp_age(now: RclTime, stamp: Time) -> float:
    """Seconds from a header stamp to `now` (negative for a stamp in the future)."""
    return (now.nanoseconds - (stamp.sec * 1_000_000_000 + stamp.nanosec)) * 1e-9


def is_fresh(now: RclTime, stamp: Time, timeout: float) -> bool:
    """A stamp counts as fresh only within `timeout` of now, on either side.

    A stamp far in the future (another clock: sim time vs wall time) is as untrustworthy
    as an old one, so it is stale too rather than fresh forever.
    """
    return abs(stamp_age(now, stamp)) <= timeout


def pick_joints(msg: JointState, names: Sequence[str]) -> np.ndarray | None:
    """Positions of `names` in that order, or None if one is missing or non-finite."""
    if len(msg.position) != len(msg.name):
        return None
    index = {n: i for i, n in enumerate(msg.name)}
    if any(n not in index for n in names):
        return None
    q = np.array([msg.position[index[n]] for n in names], dtype=float)
    return q if np.all(np.isfinite(q)) else None


def velocity_command(qdot: np.ndarray) -> Float64MultiArray:
    """A ros2_control forward-command message; refuses to carry a non-finite value."""
    values = np.asarray(qdot, dtype=float)
    if not np.all(np.isfinite(values)):
        raise ValueError("refusing to publish a non-finite joint velocity")
    return Float64MultiArray(data=values.tolist())
