"""A kinematic Panda in the MuJoCo scene: integrate joint velocities, refuse collisions.

No dynamics: each step sets the joint positions (Euler: q <- q + dt * qdot) and runs
MuJoCo's forward kinematics and collision detection only. A step that would put the
robot in contact with itself or the scene is refused and the arm keeps its last safe
pose, so the state is collision-free at all times (the home pose is checked too).

Which contacts count: every contact MuJoCo reports (the model already excludes
neighbouring links, link0 on the table and the fingers touching each other), except
a finger touching a `graspable` object (the cup): the objects are static, and the
fingers must be able to close on them. The palm (panda_hand) touching the cup counts.

The arm and the fingers are checked separately, so a blocked finger never freezes the
arm and vice versa: first the arm moves with the fingers where they are, then the
fingers move (towards open 0.04 m or closed 0.0 m at `finger_speed`) on the new arm pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from actionmap_teleop.robot.panda import ARM_JOINTS, FINGER_JOINTS, READY_POSE, JointLimits, joint_limits
from actionmap_teleop.sim.scene import (
    FINGER_BODIES,
    HAND_BODY,
    SceneConfig,
    body_name,
    build_model,
    geom_name,
    load_scene,
)

FINGER_OPEN = 0.04
FINGER_CLOSED = 0.0
JOINT_NAMES: tuple[str, ...] = ARM_JOINTS + FINGER_JOINTS


@dataclass(frozen=True)
class Contact:
    """A contact between two geoms (and their bodies); distance < 0 is penetration (m)."""

    geom1: str
    geom2: str
    body1: str
    body2: str
    distance: float

    def describe(self) -> str:
        depth = -self.distance
        return f"{self.body1} ({self.geom1}) touches {self.body2} ({self.geom2}), depth {depth:.4f} m"


@dataclass(frozen=True)
class StepResult:
    """The state after a step, and what was done to the command on the way.

    `qdot` is the velocity actually applied ((q_new - q_old) / dt: zero when refused,
    smaller when scaled or at a limit). Poses are in the base frame (= world); the
    quaternion is (w, x, y, z), MuJoCo's order.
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
    invalid_command: str | None = None  # why the command was replaced by zero
    reasons: tuple[str, ...] = field(default=())

    @property
    def positions(self) -> np.ndarray:
        """All nine joint positions in JOINT_NAMES order."""
        return np.concatenate([self.q, self.fingers])

    @property
    def velocities(self) -> np.ndarray:
        return np.concatenate([self.qdot, self.finger_velocity])


def _why(result_fields: dict) -> tuple[str, ...]:
    reasons = []
    if result_fields.get("invalid_command"):
        reasons.append(f"invalid command: {result_fields['invalid_command']}")
    if result_fields.get("velocity_scaled"):
        reasons.append(f"velocity scaled by {result_fields['velocity_scale']:.3f} to the joint limits")
    if result_fields.get("joint_limit"):
        reasons.append("position limit at " + ", ".join(result_fields["joint_limit"]))
    if result_fields.get("contact") is not None:
        reasons.append("step refused: " + result_fields["contact"].describe())
    if result_fields.get("gripper_contact") is not None:
        reasons.append("fingers held: " + result_fields["gripper_contact"].describe())
    return tuple(reasons)


class PandaSim:
    """The Panda's joint state in the scene, stepped by joint velocities."""

    def __init__(
        self,
        scene: SceneConfig | None = None,
        home: np.ndarray = READY_POSE,
        finger_speed: float = 0.1,
    ) -> None:
        self.scene = scene or load_scene()
        self.model = build_model(self.scene)  # shared and cached: not to be modified
        self.data = mujoco.MjData(self.model)
        self.limits: JointLimits = joint_limits()
        if not (np.isfinite(finger_speed) and finger_speed > 0):
            raise ValueError(f"finger_speed must be positive, got {finger_speed}")
        self.finger_speed = float(finger_speed)
        self._arm_qpos = np.array([self.model.joint(n).qposadr[0] for n in ARM_JOINTS])
        self._finger_qpos = np.array([self.model.joint(n).qposadr[0] for n in FINGER_JOINTS])
        self._hand = self.model.body(HAND_BODY).id
        self._fingers = {self.model.body(n).id for n in FINGER_BODIES}
        self._graspable = {self.model.body(o.name).id for o in self.scene.objects if o.graspable}
        self._q = READY_POSE.copy()  # until the home pose is checked
        self._f = np.full(2, FINGER_OPEN)
        self._closed = False
        self.home = self.check_home(home)
        self.reset()

    # --- state -----------------------------------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        return self._q.copy()

    @property
    def fingers(self) -> np.ndarray:
        return self._f.copy()

    @property
    def gripper_closed(self) -> bool:
        """The gripper's target: True = closing/closed."""
        return self._closed

    def set_gripper(self, closed: bool) -> None:
        """Fingers move towards closed (0.0) or open (0.04) on the following steps."""
        self._closed = bool(closed)

    def check_home(self, home: np.ndarray) -> np.ndarray:
        """A valid home pose (7 finite values within the limits, collision-free) or ValueError."""
        home = np.asarray(home, dtype=float).reshape(-1)
        if home.shape != (7,) or not np.all(np.isfinite(home)):
            raise ValueError(f"home pose must be 7 finite joint angles, got {home.tolist()}")
        if np.any(home < self.limits.lower) or np.any(home > self.limits.upper):
            raise ValueError(f"home pose {home.tolist()} is outside the joint limits")
        contact = self.first_contact(home, np.full(2, FINGER_OPEN))
        if contact is not None:
            raise ValueError(f"home pose {home.tolist()} is in collision: {contact.describe()}")
        return home

    def reset(self, home: np.ndarray | None = None) -> StepResult:
        """Back to the home pose (or a new, checked one) with the gripper open; zero velocity."""
        if home is not None:
            self.home = self.check_home(home)
        self._q = self.home.copy()
        self._f = np.full(2, FINGER_OPEN)
        self._closed = False
        self._set(self._q, self._f)
        mujoco.mj_kinematics(self.model, self.data)
        return self._result(np.zeros(7), np.zeros(2), {})

    def hand_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and quaternion (w, x, y, z) of panda_hand in the base frame, now."""
        return self.data.xpos[self._hand].copy(), self.data.xquat[self._hand].copy()

    def state(self) -> StepResult:
        """The current state with zero velocity (what a reset or an idle tick reports)."""
        return self._result(np.zeros(7), np.zeros(2), {})

    # --- collision -------------------------------------------------------------------------------
    def _set(self, q: np.ndarray, f: np.ndarray) -> None:
        self.data.qpos[self._arm_qpos] = q
        self.data.qpos[self._finger_qpos] = f

    def _counts(self, b1: int, b2: int) -> bool:
        """Whether a contact between bodies b1, b2 is a collision (see the module docstring)."""
        finger_on_graspable = (b1 in self._fingers and b2 in self._graspable) or (
            b2 in self._fingers and b1 in self._graspable
        )
        return not finger_on_graspable

    def contacts(
        self, q: np.ndarray, fingers: np.ndarray | None = None, *, include_ignored: bool = False
    ) -> list[Contact]:
        """The contacts that count as collisions at a configuration (all of them with
        include_ignored, e.g. fingers on the cup). The sim's own state is restored."""
        fingers = self._f if fingers is None else np.asarray(fingers, dtype=float)
        q = np.asarray(q, dtype=float)
        found = self._detect(q, fingers, first=False, include_ignored=include_ignored)
        self._set(self._q, self._f)
        mujoco.mj_kinematics(self.model, self.data)
        return found

    def first_contact(self, q: np.ndarray, fingers: np.ndarray | None = None) -> Contact | None:
        found = self.contacts(q, fingers)
        return found[0] if found else None

    def _detect(
        self, q: np.ndarray, f: np.ndarray, first: bool = True, include_ignored: bool = False
    ) -> list[Contact]:
        """Contacts at (q, f); leaves data at that configuration."""
        m, d = self.model, self.data
        self._set(q, f)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        found = []
        for c in d.contact[: d.ncon]:
            b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
            if include_ignored or self._counts(b1, b2):
                found.append(
                    Contact(geom_name(m, c.geom1), geom_name(m, c.geom2), body_name(m, b1), body_name(m, b2),
                            float(c.dist))
                )
                if first:
                    break
        return found

    # --- stepping --------------------------------------------------------------------------------
    def validate(self, qdot) -> tuple[np.ndarray, str | None]:
        """(qdot as 7 floats, None) or (zeros, the reason it is not a valid command)."""
        try:
            v = np.asarray(qdot, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            return np.zeros(7), "not a numeric array"
        if v.shape != (7,):
            return np.zeros(7), f"expected 7 joint velocities, got {v.size}"
        bad = [ARM_JOINTS[i] for i in np.flatnonzero(~np.isfinite(v))]
        if bad:
            return np.zeros(7), "non-finite velocity for " + ", ".join(bad)
        return v, None

    def step(self, qdot: np.ndarray, dt: float) -> StepResult:
        """Advance by dt seconds at joint velocity qdot (rad/s, ARM_JOINTS order)."""
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive and finite, got {dt}")
        info: dict = {}
        v, invalid = self.validate(qdot)
        if invalid:
            info["invalid_command"] = invalid
        v, scale = self.limits.scale_velocity(v)
        if scale < 1.0:
            info.update(velocity_scaled=True, velocity_scale=scale)
        target = self._q + dt * v
        q_new = self.limits.clamp_position(target)
        limited = tuple(ARM_JOINTS[i] for i in np.flatnonzero(q_new != target))
        if limited:
            info["joint_limit"] = limited

        q_old, f_old = self._q, self._f
        if np.any(q_new != q_old):
            hit = self._detect(q_new, f_old)
            if hit:
                info.update(collision_refused=True, contact=hit[0])
                q_new = q_old
            self._q = q_new

        goal = FINGER_CLOSED if self._closed else FINGER_OPEN
        f_new = f_old + np.clip(goal - f_old, -self.finger_speed * dt, self.finger_speed * dt)
        if np.any(f_new != f_old):
            hit = self._detect(self._q, f_new)
            if hit:
                info["gripper_contact"] = hit[0]
                f_new = f_old
            self._f = f_new

        self._set(self._q, self._f)
        mujoco.mj_kinematics(self.model, self.data)
        return self._result((self._q - q_old) / dt, (self._f - f_old) / dt, info)

    def _result(self, qdot: np.ndarray, fdot: np.ndarray, info: dict) -> StepResult:
        position, quaternion = self.hand_pose()
        return StepResult(
            q=self._q.copy(), qdot=qdot, fingers=self._f.copy(), finger_velocity=fdot,
            hand_position=position, hand_quaternion=quaternion, reasons=_why(info), **info,
        )
