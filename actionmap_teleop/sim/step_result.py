"""What one step of the arm's sim did (sim/panda_sim.py): the state after it and what happened to
the command on the way, with the reasons in words."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from actionmap_teleop.safety.limits import scale_text
from actionmap_teleop.sim.contacts import Contact


@dataclass(frozen=True)
class StepResult:
    """The state after a step, and what was done to the command on the way.

    `qdot` is the velocity actually applied ((q_new - q_old) / dt: zero when refused,
    smaller when scaled or at a limit; in dynamic mode the mean velocity over the tick).
    Poses are in the base frame (= world); the quaternion is (w, x, y, z), MuJoCo's order.
    `tracking_error` (rad/s): dynamic mode's largest |command - achieved velocity| over the
    joints at the end of the tick, the command after validation and velocity scaling; 0 in
    kinematic mode.
    """

    q: np.ndarray
    qdot: np.ndarray
    fingers: np.ndarray
    finger_velocity: np.ndarray
    hand_position: np.ndarray
    hand_quaternion: np.ndarray
    velocity_scaled: bool = False
    velocity_scale: float = 1.0
    joint_limit: tuple[str, ...] = ()  # joints stopped at a position limit
    collision_refused: bool = False
    contact: Contact | None = None  # why the arm step was refused
    gripper_contact: Contact | None = None  # why the finger step was refused (fingers held)
    grasped: str | None = None  # the cup the gripper welded to the hand this step
    released: str | None = None  # the cup it let go of this step
    invalid_command: str | None = None  # why the command was replaced by zero
    tracking_error: float = 0.0  # dynamic mode: max |command - achieved velocity| at the tick's end
    reasons: tuple[str, ...] = field(default=())

    @property
    def positions(self) -> np.ndarray:
        """All joint positions (arm, then fingers) in PandaSim.joint_names order (the Panda's nine:
        JOINT_NAMES)."""
        return np.concatenate([self.q, self.fingers])

    @property
    def velocities(self) -> np.ndarray:
        return np.concatenate([self.qdot, self.finger_velocity])


def why(result_fields: dict) -> tuple[str, ...]:
    """The reasons of a step's result, from its StepResult fields."""
    reasons = []
    if result_fields.get("invalid_command"):
        reasons.append(f"invalid command: {result_fields['invalid_command']}")
    if result_fields.get("velocity_scaled"):
        scale = scale_text(result_fields["velocity_scale"])
        reasons.append(f"velocity scaled by {scale} to the joint limits")
    if result_fields.get("joint_limit"):
        reasons.append("position limit at " + ", ".join(result_fields["joint_limit"]))
    if result_fields.get("contact") is not None:
        reasons.append("step refused: " + result_fields["contact"].describe())
    if result_fields.get("gripper_contact") is not None:
        reasons.append("fingers held: " + result_fields["gripper_contact"].describe())
    return tuple(reasons)
