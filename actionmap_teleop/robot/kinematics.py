"""Kinematics of any profiled arm (Pinocchio): forward kinematics, Jacobian, IK.

The model is the URDF reduced to the profile's arm joints: every other joint (the
gripper's fingers, a mimic joint, ...) is locked at Pinocchio's neutral configuration
(0 for a revolute or prismatic joint). No arm frame depends on a locked joint (the
profile checks that its hand and grasp frames do not), so where the fingers are locked
changes nothing this module computes for the hand.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from .limits import JointLimits

if TYPE_CHECKING:
    from .profile import RobotProfile


@lru_cache(maxsize=16)
def full_model(urdf: str):
    """Pinocchio model of the whole URDF, cached per path (shared: do not modify it)."""
    import pinocchio as pin

    return pin.buildModelFromUrdf(urdf)


@lru_cache(maxsize=16)
def reduced_model(urdf: str, arm_joints: tuple[str, ...]):
    """Pinocchio model of the arm alone: every joint not in `arm_joints` locked at neutral."""
    import pinocchio as pin

    full = full_model(urdf)
    lock = [j for j in range(1, full.njoints) if full.names[j] not in arm_joints]
    return pin.buildReducedModel(full, lock, pin.neutral(full))


@lru_cache(maxsize=16)
def arm_model(urdf: str, arm_joints: tuple[str, ...], grasp_frame: str, grasp_offset: tuple[float, ...],
              grasp_name: str):
    """The reduced model plus a frame `grasp_name` at `grasp_offset` (m) in `grasp_frame`."""
    import pinocchio as pin

    model = pin.Model(reduced_model(urdf, arm_joints))
    parent = model.frames[model.getFrameId(grasp_frame)]
    offset = pin.SE3(np.eye(3), np.array(grasp_offset, dtype=float))
    model.addFrame(pin.Frame(grasp_name, parent.parentJoint, model.getFrameId(grasp_frame),
                             parent.placement * offset, pin.FrameType.OP_FRAME))
    return model


def limits_of(model, joints: tuple[str, ...]) -> JointLimits:
    """Position and velocity limits of `joints` (1-DoF joints of `model`), in that order."""
    idx = [model.getJointId(name) for name in joints]
    q_idx = [model.joints[i].idx_q for i in idx]
    v_idx = [model.joints[i].idx_v for i in idx]
    return JointLimits(
        lower=np.array(model.lowerPositionLimit[q_idx]),
        upper=np.array(model.upperPositionLimit[q_idx]),
        velocity=np.array(model.velocityLimit[v_idx]),
    )


class ArmKinematics:
    """Forward kinematics, Jacobian and damped least-squares IK of one frame of an arm.

    Jacobians are expressed in the base frame at the frame's origin
    (LOCAL_WORLD_ALIGNED): rows are (vx, vy, vz, wx, wy, wz), one column per arm joint.
    `frame` defaults to the profile's hand frame; profile.GRASP_FRAME is the grasp point.
    """

    def __init__(self, profile: RobotProfile, frame: str | None = None) -> None:
        import pinocchio as pin

        self._pin = pin
        self.profile = profile
        from .profile import GRASP_FRAME

        grasp = profile.grasp
        urdf = str(profile.urdf_path())
        self.model = arm_model(urdf, profile.arm_joints, grasp.frame, grasp.offset, GRASP_FRAME)
        self.data = self.model.createData()
        frame = frame or profile.hand_frame
        if not self.model.existFrame(frame):
            raise ValueError(f"frame {frame!r} is not in the {profile.name} model")
        self.frame_id = self.model.getFrameId(frame)
        self.limits = limits_of(self.model, profile.arm_joints)

    @property
    def n_joints(self) -> int:
        return self.model.nq

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and rotation matrix (3, 3) of the frame in the base frame."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        pose = self.data.oMf[self.frame_id]
        return pose.translation.copy(), pose.rotation.copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """6xN frame Jacobian, base-aligned axes."""
        pin = self._pin
        return pin.computeFrameJacobian(
            self.model, self.data, np.asarray(q, dtype=float), self.frame_id,
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        )

    def pose_error(self, q: np.ndarray, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """6-D error (position, rotation as a log-map vector) from the frame to a target."""
        pin = self._pin
        p, r = self.forward(q)
        return np.concatenate([position - p, r @ pin.log3(r.T @ rotation)])

    def ik(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        q_seed: np.ndarray,
        q_rest: np.ndarray | None = None,
        damping: float = 1e-4,
        null_gain: float = 0.05,
        tolerance: float = 1e-6,
        max_iterations: int = 200,
        null_decay: float = 0.5,
    ) -> tuple[np.ndarray, float]:
        """Damped least-squares IK from a seed, pulled towards q_rest (default: the
        profile's home) in the null space.

        Stops as soon as the norm of the 6-D pose error is below `tolerance`. The pull
        towards q_rest uses the exact null-space projector of J (so it does not fight the
        task to first order) and its gain shrinks by `null_decay` every iteration: a
        constant pull leaves a second-order task error that the damped step can never
        remove. An arm of 6 joints or fewer has no null space: the pull does nothing, and
        one of fewer than 6 reaches only the targets its joints can (the least-squares
        step then minimises the error). Returns the joint solution and the norm of the
        final 6-D pose error.
        """
        q = np.array(q_seed, dtype=float)
        q_rest = self.profile.home_pose() if q_rest is None else np.asarray(q_rest, dtype=float)
        err = self.pose_error(q, position, rotation)
        gain = null_gain
        for _ in range(max_iterations):
            if np.linalg.norm(err) < tolerance:
                break
            u, s, vt = np.linalg.svd(self.jacobian(q))  # s: min(6, N) singular values
            rank = s.size
            step = vt[:rank].T @ ((s / (s * s + damping)) * (u[:, :rank].T @ err))
            if gain > 0.0:
                kernel = vt[rank:]  # rows spanning the null space of J (none for N <= 6)
                step += kernel.T @ (kernel @ (gain * (q_rest - q)))
                gain *= null_decay
            q = self.limits.clamp_position(q + step)
            err = self.pose_error(q, position, rotation)
        return q, float(np.linalg.norm(err))

    def manipulability(self, q: np.ndarray) -> float:
        """Yoshikawa's measure sqrt(det(J J^T)) (sqrt(det(J^T J)) for fewer than 6 joints,
        where J J^T is always singular); near 0 at a singularity."""
        jac = self.jacobian(q)
        gram = jac @ jac.T if jac.shape[1] >= 6 else jac.T @ jac
        return float(np.sqrt(max(np.linalg.det(gram), 0.0)))

    def singular_values(self, q: np.ndarray) -> np.ndarray:
        """The min(6, N) singular values of the Jacobian, largest first."""
        return np.linalg.svd(self.jacobian(q), compute_uv=False)


def quaternion_to_rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4), scalar first; normalised here."""
    q = np.asarray(quat_wxyz, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=-2,
    )
