"""Playing a joint trajectory of the cup task in PandaSim, with the gripper, for scoring.

The scripted demos (actionmap_teleop.data.scripted_demos) keep the fingers open: when to
close and open is found from the trajectory's grip-point path (`gripper_schedule`): close
where the hand first comes to rest at the grasp height around the cup, open where it
comes to rest for the release at the end. `play` tracks the trajectory in the sim
(each step commands the velocity that reaches the next sample) and returns the task
snapshots a monitor scores (actionmap_teleop.task.monitor.score_snapshots).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from actionmap_teleop.robot.profile import default_profile
from actionmap_teleop.task.snapshot import TaskSnapshot

AT_REST = 0.002  # m: within this of a via-point's height counts as arrived


@dataclass(frozen=True)
class GripperSchedule:
    close_at: int | None  # sample index at which the gripper is commanded closed (None: never)
    open_at: int | None  # ... and open again


def grip_path(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Grip-point positions (T, 3) and the hand's tilt from pointing down (T,), by FK (the Panda's
    grasp frame)."""
    profile = default_profile()
    kin = profile.kinematics(profile.grasp.frame)
    poses = [kin.forward(q) for q in np.asarray(joints)]
    positions = np.array([p for p, _ in poses])
    tilt = np.arccos(np.clip([-r[2, 2] for _, r in poses], -1.0, 1.0))
    return positions, tilt


def gripper_schedule(joints: np.ndarray, cup_xy: np.ndarray, near: float = 0.02) -> GripperSchedule:
    """Close at the first sample at the lowest grip height around the cup (within `near` of
    its axis), open at the first sample of the final stop (the release above the bin)."""
    p, _ = grip_path(joints)
    around = np.flatnonzero(np.linalg.norm(p[:, :2] - np.asarray(cup_xy), axis=1) < near)
    if len(around) == 0:
        return GripperSchedule(None, None)
    lowest = p[around, 2].min()
    close_at = int(around[np.argmax(p[around, 2] < lowest + AT_REST)])
    end = p[-1]
    still = np.linalg.norm(p - end, axis=1) < AT_REST
    open_at = len(p) - 1
    while open_at > close_at and still[open_at - 1]:
        open_at -= 1
    return GripperSchedule(close_at, open_at)


def without_pour(joints: np.ndarray, max_tilt: float = np.radians(2.0)) -> np.ndarray:
    """The trajectory with the samples where the hand is tilted (the pour) cut out."""
    _, tilt = grip_path(joints)
    return np.asarray(joints)[tilt <= max_tilt]


def play(
    sim,
    joints: np.ndarray,
    period: float,
    schedule: GripperSchedule,
    settle: float = 1.0,
    cup: str = "cup",
    t0: float = 0.0,
) -> list[TaskSnapshot]:
    """Track `joints` (T, 7) in `sim` from its current state, the gripper closed from
    `schedule.close_at` to `schedule.open_at`, then hold still `settle` s (the cup falls).
    Returns a snapshot after every step, stamped t0 + step * period."""
    joints = np.asarray(joints, dtype=float)
    snaps = [sim.task_snapshot(t0, cup)]
    steps = len(joints) - 1 + int(round(settle / period))
    for k in range(steps):
        if k == schedule.close_at:
            sim.set_gripper(True)
        if k == schedule.open_at:
            sim.set_gripper(False)
        target = joints[min(k + 1, len(joints) - 1)]
        sim.step((target - sim.q) / period, period)
        snaps.append(sim.task_snapshot(t0 + (k + 1) * period, cup))
    return snaps
