"""Resolved-rate control: a hand twist to joint velocities with damped least squares.

qdot = J^T (J J^T + lambda^2 I)^-1 twist, with J the base-aligned 6xN Jacobian of the
hand from `ArmKinematics` (at the profile's hand frame). With N < 6 joints (the SO-101's
5) J J^T is singular and only the damping keeps the solve defined: the twist is met in the
least-squares sense, the directions the arm cannot move in are given up. Near a
singularity the plain pseudo-inverse asks for huge joint speeds; the damping grows there
(Nakamura's variable damping on the manipulability w = sqrt(det J J^T), ArmKinematics's
measure) so the hand slows down in the ill-conditioned directions instead. The result
is then scaled uniformly to the joint velocity limits, which keeps the hand's direction of motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from actionmap_teleop.robot.kinematics import ArmKinematics
from actionmap_teleop.robot.limits import JointLimits


@dataclass(frozen=True)
class ResolveInfo:
    manipulability: float
    damping: float  # lambda^2 actually used
    limit_scale: float  # 1.0 unless the joint velocity limits scaled qdot down


def adaptive_damping(
    manipulability: float, damping: float, singularity_threshold: float, singularity_damping: float
) -> float:
    """lambda^2: `damping` away from singularities, rising smoothly by up to
    `singularity_damping` as the manipulability falls from the threshold to 0."""
    if singularity_threshold <= 0.0 or manipulability >= singularity_threshold:
        return damping
    ratio = 1.0 - manipulability / singularity_threshold
    return damping + singularity_damping * ratio * ratio


def joint_velocity_from_twist(
    kin: ArmKinematics,
    q: np.ndarray,
    twist: np.ndarray,
    damping: float = 1e-4,
    singularity_threshold: float = 0.02,
    singularity_damping: float = 0.05,
    limits: JointLimits | None = None,
) -> tuple[np.ndarray, ResolveInfo]:
    """Joint velocities (N,) that move the hand with `twist` (6,) at configuration q (N,).

    `limits` defaults to the kinematics' own; a non-finite q or twist gives zero.
    """
    limits = limits if limits is not None else kin.limits
    n = kin.n_joints
    q = np.asarray(q, dtype=float)
    twist = np.asarray(twist, dtype=float)
    if q.shape != (n,) or twist.shape != (6,) or not (np.all(np.isfinite(q)) and np.all(np.isfinite(twist))):
        return np.zeros(n), ResolveInfo(0.0, damping, 1.0)
    jac = kin.jacobian(q)
    w = kin.manipulability(q)
    lam2 = adaptive_damping(w, damping, singularity_threshold, singularity_damping)
    # Solve rather than invert: J J^T + lambda^2 I is symmetric positive definite.
    qdot = jac.T @ np.linalg.solve(jac @ jac.T + lam2 * np.eye(6), twist)
    qdot, scale = limits.scale_velocity(qdot)
    if not np.all(np.isfinite(qdot)):
        return np.zeros(n), ResolveInfo(w, lam2, 0.0)
    return qdot, ResolveInfo(w, lam2, scale)
