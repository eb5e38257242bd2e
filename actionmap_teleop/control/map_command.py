"""From a loaded action map to a safe joint-velocity command (no ROS in here).

The mapper node calls `MapCommand` once per control period; keeping the arithmetic here
lets tests and the simulated user reuse exactly what the robot executes.

Two ways to run the same step. The definition: the map's TorchScript module
(`ActionMap.joint_velocity`) and `safety.limits.safe_velocity`. The default, `lean=True`:
the same weights in NumPy float64 (`maps.lean_step.LeanStep`, checked against the module
when it is built; float32 only for SCN's one large product) and the same limits in plain
Python floats (`safety.limits.VelocityLimiter`, bit-identical to safe_velocity), several
times faster than the TorchScript step (bench/bench_mapper.py prints both with the CPU;
README, Benchmarks). A map the
lean step cannot reproduce falls back to the definition, with a warning.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from actionmap_teleop.maps.lean_step import LeanStep, LeanStepError
from actionmap_teleop.maps.model_file import ActionMap
from actionmap_teleop.robot.limits import JointLimits
from actionmap_teleop.robot.profile import default_profile
from actionmap_teleop.safety.limits import VelocityLimiter, safe_velocity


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
    stick commands exactly zero. `limits` and `dt` are read at construction (the lean
    limiter precomputes them); `limit_margin` (a live parameter) whenever it is set;
    `speed_scale` at every step. `limits` defaults to
    the Panda's; another robot's come with its `joint_names` (they name the limited joints;
    default: the map's).
    """

    def __init__(
        self, action_map: ActionMap, speed_scale: float = 1.0, zero_offset: bool = True,
        limits: JointLimits | None = None, limit_margin: float = 0.1, dt: float = 0.01,
        lean: bool = True, joint_names: Sequence[str] | None = None,
    ) -> None:
        self.map = action_map
        self.speed_scale = speed_scale
        self.subtract_zero = zero_offset and action_map.metadata.kind == "ae"
        self.limits = limits or default_profile().joint_limits()
        self.joint_names = tuple(joint_names or action_map.metadata.joint_names)
        self.dt = dt
        self._zero_action = np.zeros(action_map.metadata.action_dim)
        self.lean: LeanStep | None = None
        if lean:
            try:
                self.lean = LeanStep(action_map, zero_offset=self.subtract_zero)
            except LeanStepError as err:
                warnings.warn(f"lean mapper step unavailable, using TorchScript: {err}", stacklevel=2)
        self._limiter = VelocityLimiter(self.limits, limit_margin, dt, self.joint_names)

    @property
    def limit_margin(self) -> float:
        return self._limiter.margin

    @limit_margin.setter
    def limit_margin(self, margin: float) -> None:  # both steps read the limiter's: they stay equal
        self._limiter.margin = float(margin)

    def __call__(self, q: np.ndarray, a: np.ndarray) -> Command | None:
        """The command for state q and action a, or None if the model output is not finite.

        Raises ValueError for a q or a of the wrong shape or not finite (as ActionMap does).
        """
        lean = self.lean
        if lean is None:
            return self.definition(q, a)
        qdot, ql = lean.step(q, a)  # rad/s, a clipped to the map's largest action norm, zero offset
        s = self.speed_scale
        if s != 1.0:  # 1.0 * v == v: skipping it changes no bit
            qdot = [s * v for v in qdot]
        if not all(map(math.isfinite, qdot)):
            return None
        v, v_scale, p_scale, joints = self._limiter.limit(ql, qdot)
        return Command(velocity=np.array(v), scale=v_scale, limit_scale=p_scale, joint_limit=joints)

    def definition(self, q: np.ndarray, a: np.ndarray) -> Command | None:
        """The step through the TorchScript module and the NumPy limits: what the lean step equals."""
        qdot = self.map.joint_velocity(q, a)  # the map clips a to its largest action norm
        if self.subtract_zero:
            qdot = qdot - self.map.joint_velocity(q, self._zero_action)
        qdot = self.speed_scale * qdot
        if not np.all(np.isfinite(qdot)):
            return None
        safe = safe_velocity(q, qdot, self.limits, self.limit_margin, self.dt, self.joint_names)
        return Command(velocity=safe.velocity, scale=safe.velocity_scale, limit_scale=safe.limit_scale,
                       joint_limit=safe.limited_joints)
