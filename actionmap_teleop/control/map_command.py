"""From a loaded action map to a safe joint-velocity command (no ROS in here).

The mapper node calls `MapCommand` once per control period; keeping the arithmetic here
lets tests and the simulated user reuse exactly what the robot executes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from actionmap_teleop.maps.model_file import ActionMap
from actionmap_teleop.robot.panda import JointLimits, joint_limits
from actionmap_teleop.safety.limits import safe_velocity


@dataclass(frozen=True)
class Command:
    velocity: np.ndarray  # rad/s, within the joint velocity limits, not towards a near bound
    scale: float  # < 1 when the velocity limits scaled the command down
    limit_scale: float = 1.0  # < 1 when a near position limit scaled it (0: stopped at a bound)
    joint_limit: tuple[str, ...] = ()  # the joints near a bound that set limit_scale


class MapCommand:
    """f(x, a) in rad/s, scaled by `speed_scale`, then scaled uniformly to the limits.

    Velocity limits and position limits both scale the whole command (never one joint),
    so the hand keeps its direction; see `actionmap_teleop.safety.limits`. For maps that
    are not odd by construction (AE), `zero_offset` subtracts f(x, 0) so that a released
    stick commands exactly zero.
    """

    def __init__(
        self, action_map: ActionMap, speed_scale: float = 1.0, zero_offset: bool = True,
        limits: JointLimits | None = None, limit_margin: float = 0.1, dt: float = 0.01,
    ) -> None:
        self.map = action_map
        self.speed_scale = speed_scale
        self.subtract_zero = zero_offset and action_map.metadata.kind == "ae"
        self.limits = limits or joint_limits()
        self.limit_margin = limit_margin
        self.dt = dt
        self._zero_action = np.zeros(action_map.metadata.action_dim)

    def __call__(self, q: np.ndarray, a: np.ndarray) -> Command | None:
        """The command for state q and action a, or None if the model output is not finite."""
        qdot = self.map.joint_velocity(q, a)  # the map clips a to its largest action norm
        if self.subtract_zero:
            qdot = qdot - self.map.joint_velocity(q, self._zero_action)
        qdot = self.speed_scale * qdot
        if not np.all(np.isfinite(qdot)):
            return None
        safe = safe_velocity(q, qdot, self.limits, self.limit_margin, self.dt)
        return Command(velocity=safe.velocity, scale=safe.velocity_scale, limit_scale=safe.limit_scale,
                       joint_limit=safe.limited_joints)
