"""The Franka Panda: where its URDF lives, its joints and limits, and its kinematics.

The Panda's robot profile is config/robots/panda.yaml (robot/profile.py); this module
keeps the names robot/ and the tests have always used for it (`ARM_JOINTS`, `READY_POSE`,
`PandaKinematics`: ArmKinematics on the Panda profile, ...). No module outside robot/
imports it: those read the profile (`default_profile()`, profile.arm_joints, .hand_frame,
.home; test/test_no_panda_names_outside_robot.py checks). The constants below are checked
against the profile (`panda_profile()`), so the two cannot drift apart.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from .kinematics import ArmKinematics, reduced_model
from .kinematics import quaternion_to_rotation as quaternion_to_rotation  # importable from here, as before
from .limits import JointLimits, MotionLimits
from .profile import RobotProfile, default_profile
from .urdf import find_in_share
from .urdf import mesh_uris as mesh_uris  # importable from here, as before
from .urdf import missing_meshes as missing_meshes
from .urdf import share_dir_of as share_dir_of

ARM_JOINTS: tuple[str, ...] = tuple(f"panda_joint{i}" for i in range(1, 8))
FINGER_JOINTS: tuple[str, ...] = ("panda_finger_joint1", "panda_finger_joint2")
HAND_FRAME = "panda_hand"
# The Panda's "ready" pose (its SRDF default): far from singularities and limits.
READY_POSE = np.array([0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398])
# Franka's documented joint-space limits (rad/s², rad/s³): libfranka aborts a motion that
# breaks them. The URDF carries positions, velocities and efforts only.
ACCELERATION_LIMITS = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
JERK_LIMITS = np.array([7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0])

_URDF_RELATIVE = Path("example-robot-data/robots/panda_description/urdf/panda.urdf")


@lru_cache(maxsize=1)
def find_panda_urdf() -> Path:
    """Path of example-robot-data's panda.urdf; raises naming every place searched."""
    return find_in_share(_URDF_RELATIVE, "Panda URDF of example-robot-data")


def robot_description(urdf: Path | None = None) -> str:
    """The URDF as robot_state_publisher, RViz and Foxglove read it from /robot_description.

    The text of `urdf` (default: example-robot-data's panda.urdf, the one the sim compiles),
    visuals and collisions kept, with every `package://` mesh path made an absolute
    `file://` URI under the share directory it resolves in: with the wheels there is no
    ament package `example-robot-data` for a viewer to look `package://` up in.
    """
    urdf = urdf or find_panda_urdf()
    return urdf.read_text().replace("package://", share_dir_of(urdf).as_uri() + "/")


@lru_cache(maxsize=1)
def panda_profile() -> RobotProfile:
    """config/robots/panda.yaml, checked against this module's constants."""
    profile = default_profile()
    ours = {
        "urdf": find_panda_urdf(), "arm_joints": ARM_JOINTS, "gripper.joints": FINGER_JOINTS,
        "hand_frame": HAND_FRAME, "home": tuple(READY_POSE),
        "acceleration_limits": tuple(ACCELERATION_LIMITS), "jerk_limits": tuple(JERK_LIMITS),
    }
    theirs = {
        "urdf": profile.urdf_path(), "arm_joints": profile.arm_joints,
        "gripper.joints": profile.gripper.joints,
        "hand_frame": profile.hand_frame, "home": profile.home,
        "acceleration_limits": profile.acceleration_limits, "jerk_limits": profile.jerk_limits,
    }
    differ = [key for key in ours if ours[key] != theirs[key]]
    if differ:
        raise RuntimeError(f"{profile.source} disagrees with robot/panda.py on {', '.join(differ)}")
    return profile


@lru_cache(maxsize=1)
def joint_limits() -> JointLimits:
    return panda_profile().joint_limits()


def motion_limits() -> MotionLimits:
    """The Panda's velocity (URDF), acceleration and jerk (Franka's documentation) limits."""
    return panda_profile().motion_limits()


@lru_cache(maxsize=1)
def _arm_model():
    """Pinocchio model of the arm alone: the finger joints are locked at neutral (closed, 0 m)."""
    return reduced_model(str(find_panda_urdf()), ARM_JOINTS)


class PandaKinematics(ArmKinematics):
    """Forward kinematics, Jacobian and damped least-squares IK of a Panda frame (default:
    the hand): ArmKinematics on the Panda profile, whose home is READY_POSE (ik's q_rest)."""

    def __init__(self, frame: str = HAND_FRAME) -> None:
        super().__init__(panda_profile(), frame)
