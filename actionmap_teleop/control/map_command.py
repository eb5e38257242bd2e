"""From a loaded action map to a safe joint-velocity command (no ROS in here).

The mapper node calls `MapCommand` once per control period; keeping the arithmetic here
lets tests and the simulated user reuse exactly what the robot executes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from actionmap_teleop.maps.model_file import ActionMap
from actionmap_teleop.robot.panda import JointLimits, joint_limits


@dataclass(frozen=True)
class Command:
    velocity: np.ndarray  # rad/s, within the joint velocity limits
    scale: float  # < 1 when the limits scaled the command down


class MapCommand:
    """f(x, a) in rad/s, scaled by `speed_scale` and clamped to the limits by uniform scaling.

    For maps that are not odd by construction (AE), `zero_offset` subtracts f(x, 0) so
    that a released stick commands exactly zero.
    """

    def __init__(
        self, action_map: ActionMap, speed_scale: float = 1.0, zero_offset: bool = True,
        limits: JointLimits | None = None,
    ) -> None:
        self.map = action_map
        self.speed_scale = speed_scale
        self.subtract_zero = zero_offset and action_map.metadata.kind == "ae"
        self.limits = limits or joint_limits()
        self._zero_action = np.zeros(action_map.metadata.action_dim)

    def __call__(self, q: np.ndarray, a: np.ndarray) -> Command | None:
        """The command for state q and action a, or None if the model output is not finite."""
        qdot = self.map.joint_velocity(q, a)  # the map clips a to its largest action norm
        if self.subtract_zero:
            qdot = qdot - self.map.joint_velocity(q, self._zero_action)
        qdot = self.speed_scale * qdot
        if not np.all(np.isfinite(qdot)):
            return None
        velocity, scale = self.limits.scale_velocity(qdot)
        return Command(velocity=velocity, scale=scale)
