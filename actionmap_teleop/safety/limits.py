"""Joint-velocity commands that respect the position limits without bending the motion.

Near a position limit a joint may move away from its bound but not towards it. Rather
than clip the offending joint (which changes the direction of the whole motion, so the
hand drifts sideways), the whole command is scaled by one factor, like the velocity
limits are: the hand slows down along its path and stops at the bound.

Within `margin` (rad) of a bound, a joint moving towards it may go at most
v_max * d / margin (d: distance to the bound; <= 0 at or beyond it, so 0 there), and
never more than d / dt, so one control period cannot cross the bound.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from actionmap_teleop.robot.limits import JointLimits
from actionmap_teleop.robot.profile import default_profile


@dataclass(frozen=True)
class SafeVelocity:
    velocity: np.ndarray  # rad/s: within the velocity limits, not towards a near bound
    velocity_scale: float  # < 1 when the velocity limits scaled the command
    limit_scale: float  # < 1 when a near position limit scaled the command (0: stopped at a bound)
    limited_joints: tuple[str, ...]  # the joints that set limit_scale


def scale_text(scale: float) -> str:
    """A scale factor for a log line: three decimals, more when that would print a scale < 1 as 1.000."""
    digits = 3
    if 0.0 < 1.0 - scale < 5e-4:
        digits = math.ceil(-math.log10(1.0 - scale)) + 1
        if digits > 9:  # "1.000000000" would hide it: say how far below 1
            return f"1 - {1.0 - scale:.1e}"
    return f"{scale:.{digits}f}"


def joint_limit_scale(
    q: np.ndarray, qdot: np.ndarray, limits: JointLimits, margin: float, dt: float
) -> tuple[float, np.ndarray]:
    """(factor in [0, 1] for the whole command, indices of the joints that set it)."""
    q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
    d = np.where(qdot > 0, limits.upper - q, np.where(qdot < 0, q - limits.lower, np.inf))
    d = np.maximum(d, 0.0)
    ramp = np.clip(d / margin, 0.0, 1.0) if margin > 0 else np.where(d > 0, 1.0, 0.0)
    allowed = np.minimum(limits.velocity * ramp, d / dt)
    speed = np.abs(qdot)
    over = speed > allowed
    ratio = np.ones_like(speed)
    ratio[over] = allowed[over] / speed[over]
    scale = float(np.min(ratio)) if ratio.size else 1.0
    return scale, np.flatnonzero(over)


def _joint_name(names: Sequence[str], i: int) -> str:
    return names[i] if i < len(names) else str(i)


def _names(joint_names: Sequence[str] | None) -> Sequence[str]:
    """The limited robot's joint names; None: the default arm's (the Panda's)."""
    return default_profile().arm_joints if joint_names is None else joint_names


def safe_velocity(
    q: np.ndarray, qdot: np.ndarray, limits: JointLimits, margin: float, dt: float,
    joint_names: Sequence[str] | None = None,
) -> SafeVelocity:
    """qdot scaled uniformly to the velocity limits, then uniformly away from near bounds;
    `joint_names` (the robot's, in order) name the limited joints."""
    v, v_scale = limits.scale_velocity(np.asarray(qdot, dtype=float))
    p_scale, joints = joint_limit_scale(q, v, limits, margin, dt)
    if p_scale < 1.0:
        v = v * p_scale
    names = tuple(_joint_name(_names(joint_names), i) for i in joints)
    return SafeVelocity(velocity=v, velocity_scale=v_scale, limit_scale=p_scale, limited_joints=names)


class VelocityLimiter:
    """`safe_velocity` for one command at a time, in plain Python floats: the same values, bit for bit.

    For the d joints of one control step (7 for the Panda) a loop over floats costs far less than
    the NumPy version's ~20 small-array calls, each paying NumPy's per-call overhead (README,
    Benchmarks); every operation (the divisions,
    the ramp, min/max) is the same IEEE double operation in the same order. q and qdot
    are sequences of floats; qdot must be finite (MapCommand checks it first).
    """

    def __init__(self, limits: JointLimits, margin: float, dt: float,
                 joint_names: Sequence[str] | None = None) -> None:
        self.lower = limits.lower.tolist()
        self.upper = limits.upper.tolist()
        self.vmax = limits.velocity.tolist()
        self.margin = float(margin)
        self.dt = float(dt)
        self.names = tuple(_joint_name(_names(joint_names), i) for i in range(len(self.vmax)))

    def __call__(self, q, qdot) -> SafeVelocity:
        v, v_scale, p_scale, over = self.limit(q, qdot)
        return SafeVelocity(velocity=np.array(v), velocity_scale=v_scale, limit_scale=p_scale,
                            limited_joints=over)

    def limit(self, q, qdot) -> tuple[list[float], float, float, tuple[str, ...]]:
        """(velocity, velocity_scale, limit_scale, limited_joints) as lists and floats."""
        ratio = 0.0
        for v, m in zip(qdot, self.vmax, strict=True):
            r = (v if v >= 0.0 else -v) / m
            if r > ratio:
                ratio = r
        v_scale = 1.0
        if ratio > 1.0:
            qdot = [v / ratio for v in qdot]
            v_scale = 1.0 / ratio
        margin, dt = self.margin, self.dt
        p_scale = 1.0
        over = ()
        rows = zip(q, qdot, self.lower, self.upper, self.vmax, strict=True)
        for i, (qi, vi, lo, hi, vm) in enumerate(rows):
            if vi > 0.0:
                d = hi - qi
                speed = vi
            elif vi < 0.0:
                d = qi - lo
                speed = -vi
            else:
                continue  # d = inf: allowed = vm >= 0 = speed, never over
            if d < 0.0:
                d = 0.0
            if margin > 0:
                ramp = d / margin
                if ramp > 1.0:
                    ramp = 1.0
            else:
                ramp = 1.0 if d > 0 else 0.0
            allowed = vm * ramp
            step = d / dt
            if step < allowed:
                allowed = step
            if speed > allowed:
                over += (self.names[i],)
                r = allowed / speed
                if r < p_scale:
                    p_scale = r
        if p_scale < 1.0:
            qdot = [v * p_scale for v in qdot]
        return qdot, v_scale, p_scale, over
