"""A kinematic arm (the Panda, or any profiled arm) in the MuJoCo scene: integrate joint
velocities, refuse collisions.

`PandaSim(profile=...)` (alias `ArmSim`) simulates the arm a robot profile describes
(robot/profile.py; default: the Panda, exactly as before profiles existed): its joints,
hand and grasp point, home pose, limits and gripper (the Panda's fingers, or the generic
two-finger gripper of scene.py for a `gripper: generic` profile; a gripper of other joints,
the SO-101's, is refused). Below, "Panda" names read as the profile's: the hand is its hand
frame, the grip point its grasp point, the 7 joints its arm joints, the fingers 0-0.04 m.

No dynamics: each step sets the joint positions (Euler: q <- q + dt * qdot) and runs
MuJoCo's forward kinematics and collision detection only. A step that would put the
robot in contact with itself or the scene is refused and the arm keeps its last safe
pose, so the state is collision-free at all times (the home pose is checked too).

Which contacts count: those MuJoCo reports (the model already excludes neighbouring
links, link0 on the table and the fingers touching each other) that involve the robot
or the cup it holds, except a finger touching a `graspable` object (the cup: the
fingers must be able to close on it) and the hand touching the cup it holds. The palm
(the hand frame's body) touching a cup it does not hold counts; so does a held cup pressing more
than HELD_TOLERANCE (2 mm) into the scene or touching the arm's links. Contacts
between objects (the cup standing on the box) do not concern the arm. A step that
only keeps or reduces the penetration of an unheld cup is allowed, so a cup that
landed on a link cannot freeze the arm.

The cup (actionmap_teleop/sim/cup.py): a weld grasp when the fingers close around it,
a straight-down fall when released, contents that pour like a liquid when it tilts
and land where they fall. `task_snapshot(t)` is what the task monitor scores; reset
puts the cup back, full, and counts the reset (`resets`).

The arm and the fingers are checked separately, so a blocked finger never freezes the
arm and vice versa: first the arm moves with the fingers where they are, then the
fingers move (towards open 0.04 m or closed 0.0 m at `finger_speed`) on the new arm pose.

Dynamic mode (`dynamics=True`, `sim_robot -p dynamics:=true`): the arm no longer moves by
dt * qdot but by what the Panda's joint velocity servos achieve over the tick
(actionmap_teleop/sim/arm_dynamics.py: the URDF's inertias, gravity compensated, a velocity
servo per joint within the URDF's effort limits, 1 kHz physics, round(dt / 1 ms) substeps).
The command is validated and scaled to the velocity limits as in kinematic mode and is the
servos' reference; their displacement over the tick then goes through the same position
limits, collision refusal and gripper logic. The achieved joint velocity is sim state
(`velocity`): reset() zeroes it, a refused step zeroes it (the arm stops at its last safe
pose), a joint stopped at a position limit has it zeroed. StepResult.tracking_error is the
largest |command - achieved velocity| over the joints at the end of the tick (the servos'
lag; 0 in kinematic mode, which integrates any command exactly).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from actionmap_teleop.robot.limits import JointLimits
from actionmap_teleop.robot.profile import RobotProfile, default_profile
from actionmap_teleop.safety.limits import scale_text
from actionmap_teleop.sim.arm_dynamics import ArmDynamics
from actionmap_teleop.sim.cup import HELD_TOLERANCE, Cup
from actionmap_teleop.sim.scene import (
    SceneConfig,
    SimRobot,
    body_name,
    build_model,
    geom_name,
    load_scene,
    load_scene_for,
    sim_robot,
)
from actionmap_teleop.status_codes import Problem, StatusCode
from actionmap_teleop.task.snapshot import TaskSnapshot

FINGER_OPEN = 0.04
FINGER_CLOSED = 0.0


def __getattr__(name: str):
    """JOINT_NAMES: the Panda's /joint_states names, arm then fingers (any arm's: PandaSim.joint_names)."""
    if name == "JOINT_NAMES":
        profile = default_profile()
        return profile.arm_joints + profile.gripper.joints
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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


def _why(result_fields: dict) -> tuple[str, ...]:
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


class PandaSim:
    """An arm's joint state in the scene (the profile's; default the Panda's), stepped by joint
    velocities (kinematic, or through the arm's velocity servos with `dynamics`: the module
    docstring). `home` None: the profile's home pose."""

    def __init__(
        self,
        scene: SceneConfig | None = None,
        home: np.ndarray | None = None,
        finger_speed: float = 0.1,
        dynamics: bool = False,
        profile: RobotProfile | str | None = None,
    ) -> None:
        self.robot: SimRobot = sim_robot(profile)
        self.profile: RobotProfile = self.robot.profile
        r = self.robot
        self.n = self.profile.n_joints
        self.arm_joints, self.joint_names = r.arm_joints, r.joint_names
        self.finger_open, self.finger_closed = r.finger_open, r.finger_closed
        if home is None:  # the default: the arm's own home
            home = self.profile.home_pose()
        self.scene = scene or (load_scene() if r.is_panda else load_scene_for(self.profile))
        self.model = build_model(self.scene, self.profile)  # shared and cached: not to be modified
        self.data = mujoco.MjData(self.model)
        self.limits: JointLimits = self.profile.joint_limits()
        if not (np.isfinite(finger_speed) and finger_speed > 0):
            raise ValueError(f"finger_speed must be positive, got {finger_speed}")
        self.finger_speed = float(finger_speed)
        self.arm_dynamics: ArmDynamics | None = ArmDynamics(profile=self.profile) if dynamics else None
        self._v = np.zeros(self.n)  # the arm's achieved joint velocity at the end of the last step
        self._arm_qpos = np.array([self.model.joint(n).qposadr[0] for n in r.arm_joints])
        self._finger_qpos = np.array([self.model.joint(n).qposadr[0] for n in r.finger_joints])
        self._hand = self.model.body(r.hand_body).id
        self._fingers = {self.model.body(n).id for n in r.finger_bodies}
        self._graspable = {self.model.body(o.name).id for o in self.scene.objects if o.graspable}
        self._grip = self.model.body(r.grip_body).id
        self._closing = self.model.body(r.closing_body).id  # its y: the fingers' closing direction
        self._robot = {self.model.body(n).id for n in r.robot_bodies}
        self.cups: dict[str, Cup] = {o.name: Cup(o, self.scene) for o in self.scene.objects if o.graspable}
        self._cup_qpos = {n: int(self.model.joint(f"{n}_free").qposadr[0]) for n in self.cups}
        self._cup_body = {n: self.model.body(n).id for n in self.cups}
        self._mocap = {n: np.array([self.model.body(f"{n}_content{i}").mocapid[0] for i in range(c.count)],
                                   dtype=int) for n, c in self.cups.items()}
        self._held: Cup | None = None
        self._q = self.profile.home_pose()  # until the home pose is checked
        self._f = np.full(self.n_fingers, self.finger_open)
        self._closed = False
        self.home = self.check_home(home)
        self.reset()
        self.resets = 0  # reset() calls after construction

    # --- state -----------------------------------------------------------------------------------
    @property
    def n_fingers(self) -> int:
        return len(self.robot.finger_joints)

    @property
    def q(self) -> np.ndarray:
        return self._q.copy()

    @property
    def fingers(self) -> np.ndarray:
        return self._f.copy()

    @property
    def dynamics(self) -> bool:
        """Whether the arm moves through its velocity servos (dynamic mode) or kinematically."""
        return self.arm_dynamics is not None

    @property
    def velocity(self) -> np.ndarray:
        """The arm's joint velocity at the end of the last step (rad/s): dynamic mode's achieved
        velocity, the sim's state; kinematic mode's the last velocity applied. Zero after reset."""
        return self._v.copy()

    @property
    def gripper_closed(self) -> bool:
        """The gripper's target: True = closing/closed."""
        return self._closed

    def set_gripper(self, closed: bool) -> None:
        """Fingers move towards closed (0.0) or open (0.04) on the following steps; closing
        around a cup stops at its surface and holds it, opening lets go at the next step."""
        self._closed = bool(closed)

    @property
    def held(self) -> str | None:
        """The name of the cup welded to the hand, if any."""
        return self._held.name if self._held is not None else None

    def task_snapshot(self, t: float, cup: str = "cup") -> TaskSnapshot:
        """The cup's state for the task monitor (actionmap_teleop.task), stamped t."""
        c = self.cups[cup]
        return TaskSnapshot(
            t=float(t), cup=cup, position=tuple(c.position.tolist()), quaternion=tuple(c.quaternion.tolist()),
            tilt=c.tilt, held=c.held, location=c.location, clearance=c.clearance(), contents=c.contents(),
            resets=self.resets,
        )

    def check_home(self, home: np.ndarray) -> np.ndarray:
        """A valid home pose (n finite values within the limits, collision-free) or ValueError."""
        home = np.asarray(home, dtype=float).reshape(-1)
        if home.shape != (self.n,) or not np.all(np.isfinite(home)):
            who = "" if self.robot.is_panda else f"{self.profile.name}: "
            raise ValueError(f"{who}home pose must be {self.n} finite joint angles, got {home.tolist()}")
        if np.any(home < self.limits.lower) or np.any(home > self.limits.upper):
            raise ValueError(f"home pose {home.tolist()} is outside the joint limits")
        contact = self.first_contact(home, np.full(self.n_fingers, self.finger_open))
        if contact is not None:
            raise ValueError(f"home pose {home.tolist()} is in collision: {contact.describe()}")
        return home

    def reset(self, home: np.ndarray | None = None) -> StepResult:
        """Back to the home pose (or a new, checked one) with the gripper open; zero velocity."""
        if home is not None:
            self.home = self.check_home(home)
        self._q = self.home.copy()
        self._v = np.zeros(self.n)
        self._f = np.full(self.n_fingers, self.finger_open)
        self._closed = False
        self._held = None
        for cup in self.cups.values():
            cup.reset()
        self.resets = getattr(self, "resets", -1) + 1
        self._set(self._q, self._f)
        mujoco.mj_kinematics(self.model, self.data)
        self._sync_contents()
        return self._result(np.zeros(self.n), np.zeros(self.n_fingers), {})

    def hand_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and quaternion (w, x, y, z) of the hand frame in the base frame, now."""
        return self.data.xpos[self._hand].copy(), self.data.xquat[self._hand].copy()

    def state(self) -> StepResult:
        """The current state with zero velocity (what a reset or an idle tick reports)."""
        return self._result(np.zeros(self.n), np.zeros(self.n_fingers), {})

    # --- collision -------------------------------------------------------------------------------
    def _set(self, q: np.ndarray, f: np.ndarray) -> None:
        self.data.qpos[self._arm_qpos] = q
        self.data.qpos[self._finger_qpos] = f
        for name, cup in self.cups.items():
            self._set_cup(name, cup.position, cup.rotation)

    def _set_cup(self, name: str, position: np.ndarray, rotation: np.ndarray) -> None:
        a = self._cup_qpos[name]
        self.data.qpos[a:a + 3] = position
        mujoco.mju_mat2Quat(self.data.qpos[a + 3:a + 7], np.ascontiguousarray(rotation).reshape(9))

    def _sync_contents(self) -> None:
        """Place the content spheres (mocap bodies: drawn only) where the cups' model has them."""
        for name, cup in self.cups.items():
            if cup.count:
                self.data.mocap_pos[self._mocap[name]] = cup.particle_positions()

    def _hand_pose_now(self) -> tuple[np.ndarray, np.ndarray]:
        """The hand's position and rotation matrix at the configuration in data."""
        return self.data.xpos[self._hand].copy(), self.data.xmat[self._hand].reshape(3, 3).copy()

    def _grip_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Grip point and the rotation whose y the fingers close along (the Panda's: its hand's) at
        the configuration in data (after kinematics)."""
        return self.data.xpos[self._grip].copy(), self.data.xmat[self._closing].reshape(3, 3).copy()

    def _counts(self, b1: int, b2: int, dist: float = -1.0) -> bool:
        """Whether a contact between bodies b1, b2 is a collision (see the module docstring)."""
        if (b1 in self._fingers and b2 in self._graspable) or (b2 in self._fingers and b1 in self._graspable):
            return False
        held = self._cup_body[self._held.name] if self._held is not None else None
        if held in (b1, b2):
            other = b2 if b1 == held else b1
            if other == self._hand:
                return False
            return other in self._robot or dist < -HELD_TOLERANCE
        return b1 in self._robot or b2 in self._robot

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

    def _place_held(self) -> None:
        """Move the held cup (in data only) to where the hand at data's configuration holds it."""
        if self._held is not None:
            hand_p = self.data.xpos[self._hand]
            hand_r = self.data.xmat[self._hand].reshape(3, 3)
            self._set_cup(self._held.name, *self._held.pose_in_hand(hand_p, hand_r))
            mujoco.mj_kinematics(self.model, self.data)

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
        self._place_held()
        mujoco.mj_collision(m, d)
        found = []
        if d.ncon == 0:
            return found
        contacts = d.contact  # struct of arrays: far cheaper than one Python object per contact
        geoms, dists = contacts.geom.copy(), contacts.dist.copy()
        bodies = m.geom_bodyid[geoms]
        for (g1, g2), (b1, b2), dist in zip(geoms.tolist(), bodies.tolist(), dists.tolist(), strict=True):
            if include_ignored or self._counts(b1, b2, dist):
                names = geom_name(m, g1), geom_name(m, g2), body_name(m, b1), body_name(m, b2)
                found.append(Contact(*names, dist))
                if first:
                    break
        return found

    # --- stepping --------------------------------------------------------------------------------
    def validate(self, qdot) -> tuple[np.ndarray, Problem | None]:
        """(qdot as n floats, None) or (zeros, why it is not a valid command: NONFINITE_INPUT
        for a NaN/Inf velocity, INVALID_INPUT for the rest)."""
        zero = np.zeros(self.n)
        try:
            v = np.asarray(qdot, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            return zero, Problem(StatusCode.INVALID_INPUT, "not a numeric array")
        if v.shape != (self.n,):
            why = f"expected {self.n} joint velocities, got {v.size}"
            return zero, Problem(StatusCode.INVALID_INPUT, why)
        bad = [self.arm_joints[i] for i in np.flatnonzero(~np.isfinite(v))]
        if bad:
            return zero, Problem(StatusCode.NONFINITE_INPUT, "non-finite velocity for " + ", ".join(bad))
        return v, None

    def step(self, qdot: np.ndarray, dt: float) -> StepResult:
        """Advance by dt seconds at joint velocity qdot (rad/s, arm_joints order)."""
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive and finite, got {dt}")
        info: dict = {}
        v, invalid = self.validate(qdot)
        if invalid:
            info["invalid_command"] = invalid.reason
        v, scale = self.limits.scale_velocity(v)
        if scale < 1.0:
            info.update(velocity_scaled=True, velocity_scale=scale)
        if self.arm_dynamics is None:
            target = self._q + dt * v
        else:  # the servos track v over the tick, from where the arm is and how fast it moves
            tick = self.arm_dynamics.tick(self._q, self._v, v, dt)
            target, v_end = tick.q, tick.qdot
            info["tracking_error"] = tick.tracking_error
        q_new = self.limits.clamp_position(target)
        at_limit = q_new != target
        limited = tuple(self.arm_joints[i] for i in np.flatnonzero(at_limit))
        if limited:
            info["joint_limit"] = limited

        q_old, f_old = self._q, self._f
        if np.any(q_new != q_old):
            hit = self._blocking(self._detect(q_new, f_old, first=False), q_old, f_old)
            if hit:
                info.update(collision_refused=True, contact=hit[0])
                q_new = q_old
            self._q = q_new
        if self.arm_dynamics is None:
            self._v = (self._q - q_old) / dt
        else:
            refused = info.get("collision_refused")
            self._v = np.zeros(self.n) if refused else np.where(at_limit, 0.0, v_end)

        self._step_gripper(f_old, dt, info)
        self._set(self._q, self._f)
        mujoco.mj_kinematics(self.model, self.data)
        if self._held is not None:
            self._held.follow(*self._hand_pose_now())
        for cup in self.cups.values():
            cup.step(dt)
        self._set(self._q, self._f)
        mujoco.mj_kinematics(self.model, self.data)
        self._sync_contents()
        return self._result((self._q - q_old) / dt, (self._f - f_old) / dt, info)

    def _blocking(self, hits: list[Contact], q_old: np.ndarray, f_old: np.ndarray) -> list[Contact]:
        """The contacts that refuse a step: all of them, unless each is with an unheld cup and
        was at least as deep before the step (moving out of a cup that landed on the arm)."""
        cups = set(self.cups)
        if not hits or any({h.body1, h.body2}.isdisjoint(cups) or self.held in (h.body1, h.body2)
                           for h in hits):
            return hits
        def deepest(contacts: list[Contact]) -> dict[tuple[str, str], float]:
            out: dict[tuple[str, str], float] = {}
            for c in contacts:
                out[(c.geom1, c.geom2)] = min(out.get((c.geom1, c.geom2), np.inf), c.distance)
            return out

        before, after = deepest(self._detect(q_old, f_old, first=False)), deepest(hits)
        deeper = {pair for pair, dist in after.items() if dist < before.get(pair, np.inf) - 1e-9}
        return [h for h in hits if (h.geom1, h.geom2) in deeper]

    def _step_gripper(self, f_old: np.ndarray, dt: float, info: dict) -> None:
        """Move the fingers on the new arm pose; grasp (weld) or release a cup (module docstring)."""
        if not self._closed and self._held is not None:
            info["released"] = self._held.name
            self._held.detach()
            self._held = None
        stop = None  # a cup the closing fingers stop at
        if self._closed:
            if self._held is not None:
                stop = self._held
            else:
                self._set(self._q, f_old)
                mujoco.mj_kinematics(self.model, self.data)
                grip, hand_r = self._grip_pose()
                for cup in self.cups.values():
                    if np.all(f_old >= cup.radius - 1e-9) and cup.between_fingers(grip, hand_r):
                        stop = cup
                        break
        goal = self.finger_closed if self._closed else self.finger_open
        f_new = f_old + np.clip(goal - f_old, -self.finger_speed * dt, self.finger_speed * dt)
        if stop is not None:
            f_new = np.maximum(f_new, stop.radius)
        if np.any(f_new != f_old):
            hit = self._detect(self._q, f_new)
            if hit:
                info["gripper_contact"] = hit[0]
                f_new = f_old
            self._f = f_new
        if stop is not None and self._held is None and np.all(self._f <= stop.radius + 1e-9):
            self._set(self._q, self._f)
            mujoco.mj_kinematics(self.model, self.data)
            stop.attach(*self._hand_pose_now())
            self._held = stop
            info["grasped"] = stop.name

    def _result(self, qdot: np.ndarray, fdot: np.ndarray, info: dict) -> StepResult:
        position, quaternion = self.hand_pose()
        return StepResult(
            q=self._q.copy(), qdot=qdot, fingers=self._f.copy(), finger_velocity=fdot,
            hand_position=position, hand_quaternion=quaternion, reasons=_why(info), **info,
        )


ArmSim = PandaSim  # the sim of any profiled arm: the name says what it is
