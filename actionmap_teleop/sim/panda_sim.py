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

The pieces: sim_model.py builds the MuJoCo model and sets and reads configurations in it,
contacts.py holds the collision rules above, gripper.py the fingers and the grasp,
step_result.py what a step returns; this module keeps the arm's state and steps it (the arm,
then the fingers, then the cups).
"""

from __future__ import annotations

import numpy as np

from actionmap_teleop.robot.limits import JointLimits
from actionmap_teleop.robot.profile import RobotProfile, default_profile
from actionmap_teleop.sim.arm_dynamics import ArmDynamics
from actionmap_teleop.sim.contacts import Contact, blocking
from actionmap_teleop.sim.cup import Cup
from actionmap_teleop.sim.gripper import SimGripper
from actionmap_teleop.sim.scene import SceneConfig, SimRobot, load_scene, load_scene_for, sim_robot
from actionmap_teleop.sim.sim_model import SimModel
from actionmap_teleop.sim.step_result import StepResult, why
from actionmap_teleop.status_codes import Problem, StatusCode
from actionmap_teleop.task.snapshot import TaskSnapshot

__all__ = ["FINGER_CLOSED", "FINGER_OPEN", "ArmSim", "PandaSim"]

FINGER_OPEN = 0.04
FINGER_CLOSED = 0.0


def __getattr__(name: str):
    """JOINT_NAMES: the Panda's /joint_states names, arm then fingers (any arm's: PandaSim.joint_names)."""
    if name == "JOINT_NAMES":
        profile = default_profile()
        return profile.arm_joints + profile.gripper.joints
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
        self.cups: dict[str, Cup] = {o.name: Cup(o, self.scene) for o in self.scene.objects if o.graspable}
        self._mj = SimModel(self.scene, self.profile, r, self.cups)
        self.model, self.data = self._mj.model, self._mj.data  # for viewers; the model is shared
        self.limits: JointLimits = self.profile.joint_limits()
        if not (np.isfinite(finger_speed) and finger_speed > 0):
            raise ValueError(f"finger_speed must be positive, got {finger_speed}")
        self.finger_speed = float(finger_speed)
        self.arm_dynamics: ArmDynamics | None = ArmDynamics(profile=self.profile) if dynamics else None
        self._v = np.zeros(self.n)  # the arm's achieved joint velocity at the end of the last step
        self._gripper = SimGripper(self._mj, self.cups, len(r.finger_joints), self.finger_open,
                                   self.finger_closed, self.finger_speed)
        self._q = self.profile.home_pose()  # until the home pose is checked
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
        return self._gripper.f.copy()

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
        return self._gripper.closed

    def set_gripper(self, closed: bool) -> None:
        """Fingers move towards closed (0.0) or open (0.04) on the following steps; closing
        around a cup stops at its surface and holds it, opening lets go at the next step."""
        self._gripper.closed = bool(closed)

    @property
    def held(self) -> str | None:
        """The name of the cup welded to the hand, if any."""
        return self._gripper.held.name if self._gripper.held is not None else None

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
        self._gripper.reset()
        for cup in self.cups.values():
            cup.reset()
        self.resets = getattr(self, "resets", -1) + 1
        self._mj.pose(self._q, self._gripper.f)
        self._mj.sync_contents()
        return self._result(np.zeros(self.n), np.zeros(self.n_fingers), {})

    def hand_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and quaternion (w, x, y, z) of the hand frame in the base frame, now."""
        return self._mj.hand_pose()

    def state(self) -> StepResult:
        """The current state with zero velocity (what a reset or an idle tick reports)."""
        return self._result(np.zeros(self.n), np.zeros(self.n_fingers), {})

    # --- collision -------------------------------------------------------------------------------
    def contacts(
        self, q: np.ndarray, fingers: np.ndarray | None = None, *, include_ignored: bool = False
    ) -> list[Contact]:
        """The contacts that count as collisions at a configuration (all of them with
        include_ignored, e.g. fingers on the cup). The sim's own state is restored."""
        fingers = self._gripper.f if fingers is None else np.asarray(fingers, dtype=float)
        q = np.asarray(q, dtype=float)
        found = self._mj.detect(q, fingers, self._gripper.held, first=False, include_ignored=include_ignored)
        self._mj.pose(self._q, self._gripper.f)
        return found

    def first_contact(self, q: np.ndarray, fingers: np.ndarray | None = None) -> Contact | None:
        found = self.contacts(q, fingers)
        return found[0] if found else None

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
        """Advance by dt seconds at joint velocity qdot (rad/s, arm_joints order): the arm first,
        with the fingers where they are, then the fingers on the new arm pose, then the cups."""
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive and finite, got {dt}")
        info: dict = {}
        v = self._command(qdot, info)
        target, v_end = self._arm_target(v, dt, info)
        q_new = self.limits.clamp_position(target)
        at_limit = q_new != target
        limited = tuple(self.arm_joints[i] for i in np.flatnonzero(at_limit))
        if limited:
            info["joint_limit"] = limited
        q_old, f_old = self._q, self._gripper.f
        self._move_arm(q_new, f_old, info)
        if self.arm_dynamics is None:
            self._v = (self._q - q_old) / dt
        else:  # stopped by a refusal, or at a limit; else what the servos achieved
            refused = info.get("collision_refused")
            self._v = np.zeros(self.n) if refused else np.where(at_limit, 0.0, v_end)
        self._gripper.step(self._q, dt, info)
        self._carry_cups(dt)
        return self._result((self._q - q_old) / dt, (self._gripper.f - f_old) / dt, info)

    def _command(self, qdot: np.ndarray, info: dict) -> np.ndarray:
        """The command validated (zero if it is not valid) and scaled to the velocity limits."""
        v, invalid = self.validate(qdot)
        if invalid:
            info["invalid_command"] = invalid.reason
        v, scale = self.limits.scale_velocity(v)
        if scale < 1.0:
            info.update(velocity_scaled=True, velocity_scale=scale)
        return v

    def _arm_target(self, v: np.ndarray, dt: float, info: dict) -> tuple[np.ndarray, np.ndarray | None]:
        """Where the arm goes this tick before the limits, and (dynamic mode) its velocity at the
        tick's end: the servos track v from where the arm is and how fast it moves."""
        if self.arm_dynamics is None:
            return self._q + dt * v, None
        tick = self.arm_dynamics.tick(self._q, self._v, v, dt)
        info["tracking_error"] = tick.tracking_error
        return tick.q, tick.qdot

    def _move_arm(self, q_new: np.ndarray, f_old: np.ndarray, info: dict) -> None:
        """The arm to q_new unless that collides (contacts.blocking): then it keeps its pose."""
        q_old, held = self._q, self._gripper.held
        if not np.any(q_new != q_old):
            return
        hits = self._mj.detect(q_new, f_old, held, first=False)
        hit = blocking(hits, lambda: self._mj.detect(q_old, f_old, held, first=False), set(self.cups),
                       self.held)
        if hit:
            info.update(collision_refused=True, contact=hit[0])
            q_new = q_old
        self._q = q_new

    def _carry_cups(self, dt: float) -> None:
        """The held cup follows the hand, the others fall and pour; their drawn contents follow."""
        self._mj.pose(self._q, self._gripper.f)
        if self._gripper.held is not None:
            self._gripper.held.follow(*self._mj.hand_frame())
        for cup in self.cups.values():
            cup.step(dt)
        self._mj.pose(self._q, self._gripper.f)
        self._mj.sync_contents()

    def _result(self, qdot: np.ndarray, fdot: np.ndarray, info: dict) -> StepResult:
        position, quaternion = self.hand_pose()
        return StepResult(
            q=self._q.copy(), qdot=qdot, fingers=self._gripper.f.copy(), finger_velocity=fdot,
            hand_position=position, hand_quaternion=quaternion, reasons=why(info), **info,
        )


ArmSim = PandaSim  # the sim of any profiled arm: the name says what it is
