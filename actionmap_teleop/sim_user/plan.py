"""The simulated user's plan for the cup task: grip-point targets and when to press the gripper.

The targets are the scripted demos' via-points (`cup_task_via_points`: pre-grasp, grasp,
lift, over the red container, tilt to pour, untilt, over the green bin, lower), so the
user aims where the demonstrations went. Each is a pose of the grip point (the robot
profile's grasp point: the Panda's is between its fingertips) with its own tolerances. The
via-points' positions come from the scene alone; the orientation is the grip point's at
the arm's home (pointing down). The gripper button is pressed once the grasp
pose is reached (close) and once the release pose is reached (open); the pour target is
held until the user sees the cup (nearly) empty.

`PlanTracker` is the user's progress through the plan, driven by what the user sees
(the grip point's pose, the task snapshot of the cup): it advances when a target is
within tolerance, gives up on a target after its timeout (and goes on as if reached),
retries the grasp when the fingers closed on nothing, re-plans the grasp where the cup
stands when it was dropped on the way, and starts over after a robot reset.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from actionmap_teleop.data.scripted_demos import (
    GRASP_DEPTH,
    PRE_GRASP_CLEARANCE,
    cup_task_via_points,
    pour_axis,
)
from actionmap_teleop.robot.kinematics import ArmKinematics
from actionmap_teleop.robot.profile import GRASP_FRAME, RobotProfile, default_profile
from actionmap_teleop.sim.scene import SceneConfig, load_scene
from actionmap_teleop.task.snapshot import FALLING, IN_CUP, TaskSnapshot

CLOSE, OPEN = "close", "open"


def __getattr__(name: str):
    """GRIP_FRAME: the Panda's grip frame (its profile's grasp frame), as before profiles."""
    if name == "GRIP_FRAME":
        return default_profile().grasp.frame
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def grip_kinematics(profile: RobotProfile | None = None) -> ArmKinematics:
    """Kinematics of the arm's grip point (None: the Panda's). A grasp point without an offset
    is the grasp frame itself (the Panda's: bit-identical to before profiles)."""
    profile = profile or default_profile()
    grasp = profile.grasp
    return profile.kinematics(grasp.frame if not any(grasp.offset) else GRASP_FRAME)


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: the rotation by `angle` (rad) about the unit vector `axis`."""
    x, y, z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def rotation_errors(rotations: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(N, 3) rotation vectors (base frame, rad) that turn each of `rotations` (N, 3, 3) into
    `target` (3, 3), at once: the greedy user scores ~200 look-ahead poses per decision."""
    d = np.asarray(target) @ np.swapaxes(np.asarray(rotations, dtype=float), -1, -2)  # target = d @ R
    angle = np.arccos(np.clip((np.trace(d, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
    axis = np.stack([d[:, 2, 1] - d[:, 1, 2], d[:, 0, 2] - d[:, 2, 0], d[:, 1, 0] - d[:, 0, 1]], axis=1)
    s = np.sin(angle)
    out = 0.5 * axis  # angle ~ 0: sin(angle) / angle ~ 1
    regular = s > 1e-6
    out[regular] = axis[regular] * (angle[regular] / (2.0 * s[regular]))[:, None]
    for k in np.flatnonzero(~regular & (angle >= 1e-6)):  # near pi: the axis from the symmetric part
        w, v = np.linalg.eigh((d[k] + d[k].T) / 2.0)
        out[k] = v[:, -1] * angle[k]
    return out


def rotation_error(rotation: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Rotation vector (base frame, rad) that turns `rotation` into `target`."""
    return rotation_errors(np.asarray(rotation)[None], target)[0]


@dataclass(frozen=True)
class Target:
    """A grip-point pose to reach, and what to do there."""

    name: str
    position: np.ndarray  # (3,) base frame, m
    rotation: np.ndarray  # (3, 3)
    position_tolerance: float  # m
    rotation_tolerance: float  # rad
    timeout: float  # s: after this long, go on as if it were reached
    gripper: str | None = None  # CLOSE / OPEN: press the gripper button once there
    empty_cup: bool = False  # hold the pose until the cup is (nearly) empty (the pour)
    rotation_weight: float = 1.0  # multiplies the user's rotation weight for this target
    slack: float = 0.0  # m: a position error up to this costs nothing (anywhere over the container)
    position_weight: float = 1.0  # multiplies the position error beyond the slack in the cost
    back_to: str | None = None  # stuck far from this target: go back to that one and come again

    def errors(self, position: np.ndarray, rotation: np.ndarray) -> tuple[float, float]:
        """(position error m, rotation error rad) of a grip-point pose to this target."""
        return (float(np.linalg.norm(self.position - position)),
                float(np.linalg.norm(rotation_error(rotation, self.rotation))))

    def reached(self, position: np.ndarray, rotation: np.ndarray) -> bool:
        dp, dr = self.errors(position, rotation)
        return dp <= self.position_tolerance and dr <= self.rotation_tolerance


@dataclass(frozen=True)
class PlanConfig:
    """Tolerances say what each target is for, not how exactly a demo went there."""

    pour_angle: float = math.radians(85.0)  # the scripted 75 deg keeps 27 % in: tip further
    position_tolerance: float = 0.03  # m, on the way (lift)
    rotation_tolerance: float = 0.3  # rad, on the way
    pre_grasp_position_tolerance: float = 0.012  # m: above the cup, so the descent clears it
    grasp_position_tolerance: float = 0.008  # m: the grasp needs the grip point within 2 cm of the axis
    grasp_rotation_tolerance: float = 0.3  # rad
    over_position_tolerance: float = 0.05  # m: over a container (the red one is 18 cm inside)
    over_rotation_tolerance: float = 0.45  # rad: the cup must not spill yet (it pours from 50 deg)
    pour_position_tolerance: float = 0.05  # m
    pour_rotation_tolerance: float = 0.15  # rad from pour_angle
    pour_rotation_weight: float = 1.0  # multiplies the greedy user's rotation weight at the pour
    pour_slack: float = 0.04  # m: at the pour, tipping may move the cup this far for free ...
    pour_position_weight: float = 4.0  # ... but not further: keep the cup over the container
    release_position_tolerance: float = 0.03  # m over the bin
    timeout: float = 15.0  # s per target, then go on
    stall_s: float = 3.0  # no progress for this long ...
    stall_factor: float = 2.0  # ... within this many tolerances: close enough, go on; else back off
    max_back_offs: int = 2  # to a target's back_to, per target and attempt
    empty_fraction: float = 0.05  # at the pour, wait until at most this much is left in the cup (one of
    # the 20 spheres: at 0.1 the container got exactly the 75 % the monitor asks for, and a CI run 70 %)
    pour_wait: float = 4.0  # s at the pour with nothing more leaving the cup, then go on (a person
    # waits while it still pours: a fixed 4 s left 25 % in when the loaded sim ran behind real time).
    # Idle, the contents leave in bursts as the tilt grows, up to 2 s apart: 1.5 s would stop early
    gripper_wait: float = 1.5  # s for the cup to be held / let go after a press
    still_speed: float = 0.01  # m/s: the hand counts as still (before pressing the gripper button)
    settle_wait: float = 1.0  # s to wait for it at most


def cup_task_plan(
    scene: SceneConfig | None = None, home: np.ndarray | None = None, config: PlanConfig | None = None,
    profile: RobotProfile | None = None,
) -> list[Target]:
    """The targets of the cup task in `scene` from the scripted demos' nominal via-points, for
    the arm of `profile` (None: the Panda) starting at `home` (None: the profile's home)."""
    scene = scene or load_scene()
    c = config or PlanConfig()
    profile = profile or default_profile()
    home = profile.home_pose() if home is None else np.asarray(home, dtype=float)
    down = grip_kinematics(profile).forward(home)[1]  # the hand points down at home
    tilted = rotation_about(pour_axis(scene), c.pour_angle) @ down
    over = (c.over_position_tolerance, c.over_rotation_tolerance)
    tol = {
        "pre_grasp": (c.pre_grasp_position_tolerance, c.rotation_tolerance),
        "grasp": (c.grasp_position_tolerance, c.grasp_rotation_tolerance),
        "over_red": over,
        "pour": (c.pour_position_tolerance, c.pour_rotation_tolerance),
        "untilt": over,
        "over_green": over,
        "release": (c.release_position_tolerance, c.rotation_tolerance),
    }
    out = []
    # Past [0] (home, the Panda's grip point there) the via-points depend on the scene only.
    for vp in cup_task_via_points(scene, default_profile().home_pose(), pour_angle=c.pour_angle)[1:]:
        ptol, rtol = tol.get(vp.name, (c.position_tolerance, c.rotation_tolerance))
        out.append(Target(
            name=vp.name, position=np.array(vp.position, dtype=float),
            rotation=tilted if vp.tilt else down, position_tolerance=ptol, rotation_tolerance=rtol,
            timeout=c.timeout, gripper={"grasp": CLOSE, "release": OPEN}.get(vp.name),
            empty_cup=vp.name == "pour", rotation_weight=c.pour_rotation_weight if vp.tilt else 1.0,
            slack=c.pour_slack if vp.tilt else 0.0,
            position_weight=c.pour_position_weight if vp.tilt else 1.0,
            back_to="over_red" if vp.tilt else None,
        ))
    return out


def regrasp_targets(plan: list[Target], cup_position: np.ndarray, cup_height: float) -> list[Target]:
    """The plan with pre-grasp, grasp and lift moved over a cup standing at `cup_position`."""
    top = float(cup_position[2]) + cup_height / 2
    x, y = float(cup_position[0]), float(cup_position[1])
    z = {"pre_grasp": top + PRE_GRASP_CLEARANCE, "grasp": top - GRASP_DEPTH}
    out = []
    for t in plan:
        if t.name in ("pre_grasp", "grasp"):
            t = dataclasses.replace(t, position=np.array([x, y, z[t.name]]))
        elif t.name == "lift":
            t = dataclasses.replace(t, position=np.array([x, y, t.position[2]]))
        out.append(t)
    return out


class PlanTracker:
    """Progress through the plan. `update` each decision; read `target`, `holding`, `done`.

    `update(t, position, rotation, snapshot, fingers_closed)` returns True when the user
    should press the gripper button now (once per press). The caller keeps the stick
    centred while `holding` (at a gripper target: for the hand to be still, for the grasp or
    release); while pouring it keeps steering to the tipped pose until the cup is empty. Times are s on
    the caller's clock, from 0 at the start.
    """

    def __init__(self, plan: list[Target], config: PlanConfig | None = None, cup_height: float = 0.1) -> None:
        if not plan:
            raise ValueError("the plan has no targets")
        self.nominal = list(plan)
        self.config = config or PlanConfig()
        self.cup_height = cup_height
        self.restart(0.0)
        self._resets: int | None = None
        self.log: list[tuple[float, str]] = []  # (t, what happened), for reports and tests

    def restart(self, t: float) -> None:
        self.plan = list(self.nominal)
        self._goto(0, t)  # phase: move | settle | gripper | pour | done
        self._cup_left: float | None = None  # in the cup when it last went down, while pouring
        self.retries = 0
        self._backed: dict[str, int] = {}

    @property
    def target(self) -> Target | None:
        return None if self.done else self.plan[self.index]

    @property
    def done(self) -> bool:
        return self.index >= len(self.plan)

    @property
    def holding(self) -> bool:
        return self.phase in ("settle", "gripper")  # while pouring it keeps tipping towards the target

    def _note(self, t: float, what: str) -> None:
        self.log.append((round(t, 3), what))

    def _advance(self, t: float, how: str) -> None:
        self._note(t, f"{self.plan[self.index].name} {how}")
        self._goto(self.index + 1, t)
        if self.done:
            self.phase = "done"

    def _goto(self, index: int, t: float) -> None:
        self.index, self.phase, self.since = index, "move", t
        self._best, self._best_t = math.inf, t

    def _stalled(self, t: float, target: Target, position: np.ndarray, rotation: np.ndarray) -> str | None:
        """No progress for stall_s: "close" within stall_factor tolerances (a person takes
        that), else "stuck"; None while the error still shrinks."""
        dp, dr = target.errors(position, rotation)
        progress = dp / target.position_tolerance + dr / target.rotation_tolerance
        if progress < self._best - 0.05:
            self._best, self._best_t = progress, t
        c = self.config
        if t - self._best_t < c.stall_s:
            return None
        f = c.stall_factor
        close = dp <= f * target.position_tolerance and dr <= f * target.rotation_tolerance
        return "close" if close else "stuck"

    def _back_off(self, t: float, target: Target) -> bool:
        """Stuck far from a target: go back to its `back_to` and come again from there, at most
        max_back_offs times per target and attempt."""
        if target.back_to is None or self._backed.get(target.name, 0) >= self.config.max_back_offs:
            return False
        k = self._index_of(target.back_to)
        self._backed[target.name] = self._backed.get(target.name, 0) + 1
        self._note(t, f"{target.name} stuck: back to {self.plan[k].name}")
        self._goto(k, t)
        return True

    def _index_of(self, name: str) -> int:
        return next(i for i, tg in enumerate(self.plan) if tg.name == name)

    def update(
        self, t: float, position: np.ndarray, rotation: np.ndarray, snapshot: TaskSnapshot | None,
        fingers_closed: bool, speed: float = 0.0,
    ) -> bool:
        """Advance on what the user sees (`speed`: the grip point's, m/s); True: press the
        gripper button now. At a gripper target the user first waits for the hand to be still
        (it may only look there because it sees the past), then checks again."""
        if snapshot is not None:
            if self._resets is None:
                self._resets = snapshot.resets
            elif snapshot.resets > self._resets:  # the robot was reset: the cup is back, start over
                self._resets = snapshot.resets
                self._note(t, "robot reset: starting over")
                self.restart(t)
                return False
        if self.done:
            return False
        target = self.plan[self.index]
        held = bool(snapshot is not None and snapshot.held)
        c = self.config
        if self.phase == "move":
            carrying = self.index > self._index_of("grasp")  # lift .. release: the cup should be held
            if carrying and snapshot is not None and not held and snapshot.location != FALLING:
                return self._dropped(t, snapshot, fingers_closed)
            reached = target.reached(position, rotation)
            stall = None if reached else self._stalled(t, target, position, rotation)
            if stall == "stuck" and self._back_off(t, target):
                return False
            close = stall == "close"
            timed_out = t - self.since >= target.timeout
            if reached or close or timed_out:
                how = "reached" if reached else "close enough" if close else "timed out"
                if target.gripper is not None and speed > c.still_speed and not timed_out:
                    self.phase, self._settle_since = "settle", t
                    return False
                if target.gripper is not None:
                    self._note(t, f"{target.name} {how}: {target.gripper} the gripper")
                    self.phase, self.since = "gripper", t
                    want_closed = target.gripper == CLOSE
                    return fingers_closed != want_closed  # press unless it already is so
                if target.empty_cup:
                    self._note(t, f"{target.name} {how}: pouring")
                    self.phase, self.since, self._cup_left = "pour", t, None
                    return False
                self._advance(t, how)
            return False
        if self.phase == "settle":
            if speed <= c.still_speed or t - self._settle_since >= c.settle_wait:
                self.phase = "move"  # and look again (the target's clock keeps running)
            return False
        if self.phase == "pour":
            left = snapshot.fraction(IN_CUP) if snapshot is not None else 1.0
            if self._cup_left is None or left < self._cup_left:  # still pouring: keep waiting
                self._cup_left, self.since = left, t
            if left <= c.empty_fraction or t - self.since >= c.pour_wait:
                self._advance(t, f"poured ({left:.0%} left)")
            return False
        # gripper: wait for the cup to be held (close) or let go (open)
        if target.gripper == CLOSE:
            if held:
                self._advance(t, "grasped")
            elif t - self.since >= c.gripper_wait:  # closed on nothing: open, go back above the cup
                self.retries += 1
                self._note(t, "grasp missed: opening, back to the pre-grasp")
                self._goto(self._index_of("pre_grasp"), t)
                return fingers_closed
        else:
            if not held or t - self.since >= c.gripper_wait:
                self._advance(t, "released" if not held else "release timed out")
        return False

    def _dropped(self, t: float, snapshot: TaskSnapshot, fingers_closed: bool) -> bool:
        """The cup fell out of the hand on the way: grasp it again where it stands."""
        self._note(t, f"cup dropped ({snapshot.location}): grasping it again")
        self.plan = regrasp_targets(self.nominal, np.asarray(snapshot.position), self.cup_height)
        self._goto(self._index_of("pre_grasp"), t)
        return fingers_closed  # open the fingers first
