"""The simulated user without ROS: observations in (delayed), Joy axes and buttons out.

`SimUser.observe_*` take what the person sees as it arrives (joint state with the
fingers, the cup's task snapshot, the interface's mode label); the user acts on each
`reaction_delay` s later (a queue of observations). `SimUser.joy(t)` is called at the Joy
publishing rate and returns (axes, buttons); decisions are made at `decision_hz` and held
in between, like a person's hand. A decision: update the plan's progress (PlanTracker),
then either hold the stick centred (waiting at a target, pressing a button, waiting for a
mode switch to show) or ask the strategy for the interface values and turn them into stick
deflections (StickModel: the inverse Joy mapping, plus Gaussian stick noise).

Buttons are pressed one at a time: down for `press_s`, then up for at least `press_s`, so
every press is an edge the interface sees. After `time_limit` s, or when the plan is done,
the user lets go of the stick (`finished`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from actionmap_teleop.cartesian.modes import Mode, next_mode
from actionmap_teleop.robot.profile import RobotProfile
from actionmap_teleop.sim_user.plan import PlanTracker, grip_kinematics
from actionmap_teleop.sim_user.policies import GreedyMapPolicy, ModeSwitchingPolicy, mode_steps
from actionmap_teleop.sim_user.stick import StickModel
from actionmap_teleop.task.snapshot import TaskSnapshot

GREEDY, MODE_SWITCHING = "greedy_map", "mode_switching"
STRATEGIES = (GREEDY, MODE_SWITCHING)
FINGERS_OPEN = 0.038  # m: both fingers at least this open counts as open (gripper_button's 2 mm; the
# Panda's fingers and the sim's generic gripper both open to 0.04 m)


@dataclass(frozen=True)
class UserConfig:
    decision_hz: float = 25.0
    reaction_delay: float = 0.1  # s between seeing and acting (the live graph adds ~0.05)
    stick_noise: float = 0.03  # std of the noise on each raw stick axis (of full deflection)
    press_s: float = 0.08  # a button is held this long, then released this long
    mode_confirm_s: float = 0.6  # no new mode shown this long after a press: press again
    time_limit: float = 90.0  # s from the first decision; then the user lets go
    compensate_delay: bool = False  # greedy: move the seen state on by the actions given since
    gripper_button: int = 0
    next_mode_button: int = 1
    previous_mode_button: int = 2
    n_buttons: int = 12  # buttons in the published Joy
    hold_buttons: tuple[int, ...] = ()  # held all the time (a deadman)
    seed: int = 0


@dataclass
class _Seen:
    q: np.ndarray | None = None
    q_time: float = 0.0  # when that joint state arrived
    fingers: np.ndarray | None = None
    cup: TaskSnapshot | None = None
    mode: str | None = None


@dataclass
class _Press:
    button: int
    down_until: float
    up_until: float


@dataclass
class UserStats:
    decisions: int = 0
    presses: dict[int, int] = field(default_factory=dict)
    mode_switches: int = 0


class SimUser:
    """A simulated joystick user for one strategy (see the module docstring), of the arm of
    `profile` (None: the Panda): it sees that arm's grip point."""

    def __init__(self, tracker: PlanTracker, policy: GreedyMapPolicy | ModeSwitchingPolicy, stick: StickModel,
                 config: UserConfig | None = None, profile: RobotProfile | None = None) -> None:
        self.tracker = tracker
        self.policy = policy
        self.strategy = GREEDY if isinstance(policy, GreedyMapPolicy) else MODE_SWITCHING
        self.stick = stick
        self.config = c = config or UserConfig()
        if c.decision_hz <= 0 or c.reaction_delay < 0 or c.stick_noise < 0 or c.time_limit <= 0:
            raise ValueError(f"bad user settings: {c}")
        self.rng = np.random.default_rng(c.seed)
        self.grip = grip_kinematics(profile)
        self._queue: deque[tuple[float, str, object]] = deque()
        self._track: deque[tuple[float, np.ndarray]] = deque()
        self._given: deque[tuple[float, np.ndarray]] = deque()  # (t, action) of each greedy decision
        self.seen = _Seen()
        self._axes = [0.0] * stick.size
        self._press: _Press | None = None
        self._expect_mode: tuple[str, float] | None = None  # (label, since) after a mode press
        self._next_decision: float | None = None
        self.t_start: float | None = None
        self._now = 0.0
        self.finished = False
        self.why_finished = ""
        self.stats = UserStats()

    # --- what the user sees ----------------------------------------------------------------------
    def observe_joints(self, t: float, q: np.ndarray, fingers: np.ndarray | None = None) -> None:
        self._queue.append((t, "joints", (np.asarray(q, dtype=float), fingers)))

    def observe_cup(self, t: float, snapshot: TaskSnapshot) -> None:
        self._queue.append((t, "cup", snapshot))

    def observe_mode(self, t: float, label: str) -> None:
        self._queue.append((t, "mode", label))

    def _catch_up(self, t: float) -> None:
        """Take in what arrived at least reaction_delay ago."""
        limit = t - self.config.reaction_delay
        while self._queue and self._queue[0][0] <= limit:
            t_arrived, kind, value = self._queue.popleft()
            if kind == "joints":
                self.seen.q, self.seen.fingers = value
                self.seen.q_time = t_arrived
            elif kind == "cup":
                self.seen.cup = value
            else:
                self.seen.mode = value

    # --- what the user does ----------------------------------------------------------------------
    def joy(self, t: float) -> tuple[list[float], list[int]]:
        """(axes, buttons) of the Joy message to publish at time t (s, any monotonic clock)."""
        if self._next_decision is None or t >= self._next_decision:
            self._next_decision = t + 1.0 / self.config.decision_hz if self._next_decision is None else max(
                self._next_decision + 1.0 / self.config.decision_hz, t)
            self._decide(t)
        buttons = [0] * self.config.n_buttons
        for b in self.config.hold_buttons:
            if 0 <= b < len(buttons):
                buttons[b] = 1
        p = self._press
        if p is not None and t < p.down_until and 0 <= p.button < len(buttons):
            buttons[p.button] = 1
        if p is not None and t >= p.up_until:
            self._press = None
        return list(self._axes), buttons

    def _press_button(self, t: float, button: int) -> None:
        c = self.config
        self._press = _Press(button, t + c.press_s, t + 2 * c.press_s)
        self.stats.presses[button] = self.stats.presses.get(button, 0) + 1

    def _centre(self) -> None:
        self._axes = [0.0] * self.stick.size
        if self.strategy == GREEDY:
            self._given.append((self._now, np.zeros(self.stick.mapping.n)))

    def _finish(self, why: str) -> None:
        self.finished, self.why_finished = True, why
        self._centre()

    def _decide(self, t: float) -> None:
        self._now = t
        self._catch_up(t)
        if self.finished:
            self._centre()
            return
        seen = self.seen
        if seen.q is None:
            self._centre()
            return
        if self.t_start is None:
            self.t_start = t
        if t - self.t_start >= self.config.time_limit:
            self._finish("time limit")
            return
        self.stats.decisions += 1
        position, rotation = self.grip.forward(seen.q)
        speed = self._speed(t, position)
        fingers = seen.fingers
        closed = fingers is not None and bool(np.any(np.asarray(fingers) < FINGERS_OPEN))
        busy = self._press is not None
        rel = t - self.t_start  # the plan's clock: s since the user began
        press = self.tracker.update(rel, position, rotation, seen.cup, closed, speed) if not busy else False
        if press:
            self._press_button(t, self.config.gripper_button)
        if self.tracker.done:
            self._finish("plan done")
            return
        if busy or press or self.tracker.holding:
            self._centre()
            return
        target = self.tracker.target
        if self.strategy == GREEDY:
            q = seen.q
            if self.config.compensate_delay:
                q = self.policy.extrapolate(q, self._since(seen.q_time, t))
            wanted = self.policy.choose(q, target, self.rng)
            self._given.append((t, np.asarray(wanted, dtype=float)))
        else:
            wanted = self._mode_switching(t, seen, target)
            if wanted is None:
                self._centre()
                return
        self._axes = self.stick.axes(wanted, self.config.stick_noise, self.rng)

    def _since(self, t0: float, t1: float) -> list[tuple[np.ndarray, float]]:
        """(action, seconds) the user gave between t0 and t1 (zero while it held still)."""
        while len(self._given) > 1 and self._given[1][0] <= t0:
            self._given.popleft()
        out = []
        for k, (tk, a) in enumerate(self._given):
            end = self._given[k + 1][0] if k + 1 < len(self._given) else t1
            dt = min(end, t1) - max(tk, t0)
            if dt > 0:
                out.append((a, dt))
        return out

    def _speed(self, t: float, position: np.ndarray) -> float:
        """The grip point's speed as seen (m/s), over the last decisions (>= 40 ms apart)."""
        self._track.append((t, position))
        while len(self._track) > 2 and t - self._track[1][0] >= 0.04:
            self._track.popleft()
        t0, p0 = self._track[0]
        return float(np.linalg.norm(position - p0) / (t - t0)) if t - t0 > 1e-6 else 0.0

    def _mode_switching(self, t: float, seen: _Seen, target) -> np.ndarray | None:
        """The stick values for the current mode, or None while switching (stick centred)."""
        if seen.mode is None:
            return None  # the mode is not shown yet
        try:
            current = Mode.from_label(seen.mode)
        except ValueError:
            return None
        if self._expect_mode is not None:
            label, since = self._expect_mode
            if seen.mode == label:
                self._expect_mode = None
                self.stats.mode_switches += 1
            elif t - since < self.config.mode_confirm_s:
                return None
            else:
                self._expect_mode = None  # the press was lost: decide again
        error = self.policy.error(seen.q, target)
        # Per DOF half the target's tolerance, so that all of them settled is within it.
        settle = (0.5 * target.position_tolerance, 0.5 * target.rotation_tolerance)
        wanted = self.policy.wanted_mode(error, current, settle, tip_last=target.empty_cup)
        if wanted != current:
            step = 1 if mode_steps(current, wanted) > 0 else -1
            c = self.config
            self._press_button(t, c.next_mode_button if step > 0 else c.previous_mode_button)
            self._expect_mode = (next_mode(current, step).label, t)
            return None
        return self.policy.stick(error, current)
