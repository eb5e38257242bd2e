"""Cartesian mode switching without ROS: the six modes of the user study and the
resolved-rate step from a hand twist to joint velocities."""

from actionmap_teleop.cartesian.modes import (
    MODES,
    Mode,
    Scales,
    next_mode,
    twist_from_axes,
)
from actionmap_teleop.cartesian.velocity import (
    ResolveInfo,
    adaptive_damping,
    joint_velocity_from_twist,
)

__all__ = [
    "MODES",
    "Mode",
    "ResolveInfo",
    "Scales",
    "adaptive_damping",
    "joint_velocity_from_twist",
    "next_mode",
    "twist_from_axes",
]
