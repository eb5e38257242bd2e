"""Mode switching without ROS: what nodes/mode_switch decides from the Joy and the joint state.

`ModeSwitcher` keeps the mode, the stick (dead zone applied), the deadman and the button
edges, the hold after a reset until the stick is centred, and the arrival times of both
inputs (node-clock nanoseconds); `inactive` says why nothing may be commanded now and `step`
turns the mode's stick twist into joint velocities through the closed loop of the held DOFs
(cartesian.hold). The node reads the parameters, the messages and the clock, calls these,
and publishes, logs and resets what they return.

Buttons act on press edges as joy_teleop counts them: a press is the first message with the
button down, and before the first message every button counts as up, so one already held
in the first Joy is a press.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from actionmap_teleop.cartesian.hold import (
    CartesianHold,
    HoldSettings,
    HoldStep,
    unholdable_modes,
    unreachable_twist,
)
from actionmap_teleop.cartesian.modes import Mode, Scales, next_mode, twist_from_axes
from actionmap_teleop.joy.mapping import apply_deadzone, button_held, pick_axes
from actionmap_teleop.robot.kinematics import ArmKinematics
from actionmap_teleop.robot.profile import RobotProfile
from actionmap_teleop.safety.motion_status import MotionStatus, motion_status
from actionmap_teleop.status_codes import Problem, StatusCode

BUTTON_PARAMS = ("next_mode_button", "previous_mode_button", "reset_button", "enable_button")
# The HoldSettings fields that are parameters of the same name (max_correction: the scales).
HOLD_TUNING = ("hold_gain", "lower_singularity_threshold", "hard_stop_singularity_threshold", "damping",
               "singularity_threshold", "singularity_damping", "joint_limit_margin")


@dataclass(frozen=True)
class Buttons:
    """Button indices; -1: none."""

    next_mode: int = -1
    previous_mode: int = -1
    reset: int = -1
    enable: int = -1  # the deadman

    @classmethod
    def from_params(cls, p: Mapping[str, int]) -> Buttons:
        """From the parameters named in BUTTON_PARAMS; refuses two roles on one button."""
        values = [int(p[k]) for k in BUTTON_PARAMS]
        used = [b for b in values if b >= 0]
        if len(used) != len(set(used)):
            raise ValueError(f"next/previous/reset/enable buttons must differ, got {values}")
        return cls(*values)


@dataclass(frozen=True)
class JoySettings:
    axes: tuple[int, int]  # (horizontal, vertical) axis indices; -1 disables one
    deadzone: float
    buttons: Buttons


@dataclass(frozen=True)
class JoyUpdate:
    """What one Joy message did."""

    pressed: frozenset[int]  # buttons that went down with it
    reset: bool  # the reset button is among them
    mode_step: int  # +1 next, -1 previous, 0 no switch
    before: Mode  # the mode before this message


@dataclass(frozen=True)
class Motion:
    """One moving period: the hold's step and the stick's twist it came from."""

    hold: HoldStep
    twist: np.ndarray  # (6,) the stick's twist in the current mode
    singular: bool  # moving near a singularity: damping raised or slowed towards it


def arm_warning(robot: RobotProfile, kin: ArmKinematics) -> str | None:
    """The start-up warning for an arm of fewer than 6 joints, which cannot hold every DOF."""
    short = unholdable_modes(robot.n_joints)
    if not short:
        return None
    twist = unreachable_twist(kin, robot.home_pose())
    return (f"{robot.name} has {robot.n_joints} joints: modes {', '.join(m.label for m in short)} "
            f"command 2 DOFs and hold 4, more than it can control at once; the damped least squares "
            f"holds what it can and the hand drifts in the rest (at home it cannot move along the twist "
            f"{np.round(twist, 2).tolist()}, (vx, vy, vz, wx, wy, wz))")


class ModeSwitcher:
    """The mode-switching state between messages; `lockstep`: ages on the clock do not count
    (the sim waits for each answer)."""

    def __init__(self, kin: ArmKinematics, mode: Mode, dt: float, lockstep: bool = False) -> None:
        self.mode = mode
        self.dt = dt
        self.lockstep = lockstep
        self.h = self.v = 0.0  # the stick after the dead zone
        self.enabled = False
        self.holding_after_reset = False  # set by a reset, cleared by a centred stick
        self._hold = CartesianHold(kin)  # the closed loop of the held DOFs
        self._prev_buttons: list[int] | None = None
        self._q: np.ndarray | None = None
        self._joy_ns: int | None = None  # arrival times (node clock)
        self._q_ns: int | None = None
        self._joy_problem = Problem(StatusCode.STALE_INPUT, "no joystick input yet")
        self._q_problem = Problem(StatusCode.STALE_STATE, "no joint state yet")

    # --- input -------------------------------------------------------------------------------

    def take_joy(self, axes: Sequence[float], buttons: Sequence[int], now_ns: int, settings: JoySettings,
                 reset_pending: Callable[[], bool]) -> JoyUpdate:
        """A Joy that arrived at `now_ns`; raises JoyInputError (nothing changed: call `lose_joy`)
        for too few or non-finite axes. `reset_pending` is asked only when the stick is centred
        during the hold after a reset."""
        stick = apply_deadzone(np.clip(pick_axes(axes, settings.axes), -1.0, 1.0), settings.deadzone)
        self.h, self.v = float(stick[0]), float(stick[1])
        self._joy_ns = now_ns
        buttons = list(buttons)
        pressed = self._pressed_edges(buttons)
        self._prev_buttons = buttons
        b = settings.buttons
        self.enabled = b.enable < 0 or button_held(buttons, b.enable)
        if self.holding_after_reset and self.h == 0.0 and self.v == 0.0 and not reset_pending():
            self.holding_after_reset = False
        step = int(b.next_mode in pressed) - int(b.previous_mode in pressed)
        before = self.mode
        if step:
            self.mode = next_mode(self.mode, step)
        return JoyUpdate(frozenset(pressed), b.reset in pressed, step, before)

    def _pressed_edges(self, buttons: list[int]) -> set[int]:
        """Buttons that went down since the last message (all up before the first)."""
        prev = self._prev_buttons or []
        return {i for i, b in enumerate(buttons) if b and not (i < len(prev) and prev[i])}

    def lose_joy(self, problem: Problem) -> None:
        """A Joy that cannot be used (stale stamp, bad axes): no input until the next good one."""
        self._joy_ns, self._joy_problem = None, problem

    def take_joint_state(self, q: np.ndarray, now_ns: int) -> None:
        self._q, self._q_ns = q, now_ns

    def lose_joint_state(self, problem: Problem) -> None:
        self._q_ns, self._q_problem = None, problem

    def begin_reset(self) -> None:
        """A reset was requested: command nothing until it is done and the stick centred."""
        self.holding_after_reset = True

    # --- output ------------------------------------------------------------------------------

    def inactive(self, now_ns: int, input_timeout: float, joint_state_timeout: float) -> Problem | None:
        """Why nothing is commanded at `now_ns`, if so."""
        if self._joy_ns is None:
            return self._joy_problem
        age = (now_ns - self._joy_ns) * 1e-9
        if not self.lockstep and age > input_timeout:
            return Problem(StatusCode.STALE_INPUT, f"no Joy for {age:.3f} s (limit {input_timeout:g})")
        if self._q_ns is None or self._q is None:
            return self._q_problem
        age = (now_ns - self._q_ns) * 1e-9
        if not self.lockstep and age > joint_state_timeout:
            return Problem(StatusCode.STALE_STATE,
                           f"no joint state for {age:.3f} s (limit {joint_state_timeout:g})")
        if not self.enabled:
            return Problem(StatusCode.DEADMAN_RELEASED, "enable button released")
        if self.holding_after_reset:
            return Problem(StatusCode.RESETTING, "reset pending, or holding until the stick is centred")
        return None

    def step(self, scales: Scales, settings: HoldSettings) -> Motion | Problem:
        """One moving period (call when `inactive` is None), or why it must halt instead."""
        twist = twist_from_axes(self.mode, self.h, self.v, scales)
        step = self._hold.step(self._q, self.mode, twist, settings, self.dt)
        if not np.all(np.isfinite(step.velocity)):
            return Problem(StatusCode.NONFINITE_MODEL_OUTPUT, "the DLS solve returned a non-finite velocity")
        singular = bool(np.any(twist)) and (step.resolve.manipulability < settings.singularity_threshold
                                            or step.singularity_scale < 1.0)
        return Motion(step, twist, singular)

    def status(self, motion: Motion, accel_scale: float, refused: str | None) -> MotionStatus:
        """The status of a moving period, after the shaper (`accel_scale`) and the sim's refusal."""
        step, safe = motion.hold, motion.hold.safe
        return motion_status(safe.limit_scale, safe.limited_joints, safe.velocity_scale, refused=refused,
                             manipulability=step.resolve.manipulability if motion.singular else None,
                             condition=step.condition, singularity_scale=step.singularity_scale,
                             accel_scale=accel_scale,
                             ok_reason=f"commanding motion in mode {self.mode.label}")

    def halt(self) -> None:
        """Halting: moving again latches a fresh reference for the held DOFs."""
        self._hold.reset()
