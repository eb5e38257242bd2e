"""Cartesian mode switching without ROS: the six modes of the user study, the
resolved-rate step from a hand twist to joint velocities, and the closed-loop step that
holds the DOFs the stick does not drive and slows down near singularities (hold)."""

from actionmap_teleop.cartesian.hold import (
    CartesianHold,
    HoldSettings,
    HoldStep,
    condition_number,
    singularity_scale,
)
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
    "CartesianHold",
    "HoldSettings",
    "HoldStep",
    "Mode",
    "ResolveInfo",
    "Scales",
    "adaptive_damping",
    "condition_number",
    "joint_velocity_from_twist",
    "next_mode",
    "singularity_scale",
    "twist_from_axes",
]
