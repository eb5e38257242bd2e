"""The status of a node that is commanding motion: one chain for mapper and mode_switch.

The first that applies, in this order:

1. COLLISION_REFUSED: the robot refused the motion (its last status said so, recently);
2. JOINT_LIMIT: a near position limit scaled the command (safety.limits);
3. SINGULARITY_SLOWDOWN: near a singularity, damping raised (only mode_switch says so);
4. VELOCITY_SCALED: the joint velocity limits scaled the command;
5. OK.

No ROS here: the node works out whether the robot's refusal is recent
(ros.status.fresh_refusal), publishes the result and logs its warning.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from actionmap_teleop.safety.limits import scale_text
from actionmap_teleop.status_codes import StatusCode


@dataclass(frozen=True)
class MotionStatus:
    code: StatusCode
    reason: str
    values: dict[str, str] = field(default_factory=dict)  # extras of the status message (scale)
    warning: tuple[str, str] | None = None  # (throttle key, text) for the node's throttled warning


def motion_status(
    limit_scale: float,
    limited_joints: Sequence[str],
    velocity_scale: float,
    *,
    refused: str | None = None,
    manipulability: float | None = None,
    ok_reason: str = "commanding motion",
) -> MotionStatus:
    """The status of a moving command (see the module docstring for the order).

    `refused`: the robot's reason when its last status is a recent COLLISION_REFUSED, else
    None. `manipulability`: set only when the node is near a singularity (mode_switch).
    """
    if refused is not None:
        return MotionStatus(StatusCode.COLLISION_REFUSED, f"the robot refused the motion: {refused}")
    if limit_scale < 1.0:
        joints = ", ".join(limited_joints)
        warning = f"near a position limit at {joints}: command scaled by {scale_text(limit_scale)}"
        return MotionStatus(StatusCode.JOINT_LIMIT, f"near the position limit of {joints}",
                            {"scale": f"{limit_scale:.4f}"}, ("joint-limit", warning))
    if manipulability is not None:
        warning = f"near a singularity (manipulability {manipulability:.3f}): slowing down"
        reason = f"manipulability {manipulability:.4f}: damping raised"
        return MotionStatus(StatusCode.SINGULARITY_SLOWDOWN, reason, warning=("singularity", warning))
    if velocity_scale < 1.0:
        return MotionStatus(StatusCode.VELOCITY_SCALED, "command scaled to the joint velocity limits",
                            {"scale": f"{velocity_scale:.4f}"})
    return MotionStatus(StatusCode.OK, ok_reason)
