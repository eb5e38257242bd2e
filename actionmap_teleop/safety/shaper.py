"""Shaping a joint-velocity command stream into one a real arm's controller accepts.

A real arm refuses a command stream whose velocity jumps: libfranka aborts a motion that
breaks the Panda's acceleration or jerk limits, and a forward velocity controller applies
each new command at once. The shaper sits at the output of every commander and bounds,
per joint i, between two consecutive commands (period dt):

    |v_k|                         <= V_i              (velocity)
    |v_k - v_{k-1}| / dt          <= A_i              (acceleration)
    |(v_k - v_{k-1}) - (v_{k-1} - v_{k-2})| / dt² <= J_i   (jerk)

It moves the last command towards the requested one along the straight line between
them, by one factor s in [0, 1] for all joints (the largest that keeps every joint's
change within a_i·dt), so the hand keeps the direction the user asked for instead of
bending while one joint is clipped, as the velocity clamp does. From rest, the command is
s times the request: the same direction, growing. A halt is a request of zero: the arm
decelerates along the same direction and reaches exactly zero.

Jerk is bounded through the acceleration: with a_i = min(A_i, J_i·dt/2) two consecutive
accelerations differ by at most 2·a_i <= J_i·dt. For the Panda that loses nothing at
rates up to 2·A/J = 250 Hz (every joint's A/J is 1/500 s); at 1 kHz the usable
acceleration is J·dt/2, a quarter of A. The reward is a shaper without a second-order
state: it never overshoots the request (no stop that reverses) and every bound holds by
construction, which test/test_shaper_limits.py checks on 10 000 random streams.

`OutputStage` is a commander's whole output without ROS: shaping while it moves, the
deceleration and the zeros of a halt, the stop on exit; ros/command_output.py publishes what
it returns, and the property test drives the same object.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from actionmap_teleop.robot.limits import MotionLimits
from actionmap_teleop.safety.halt import ZeroLatch


class Shaped(NamedTuple):  # a tuple: built every period, a frozen dataclass costs more
    velocity: list[float]  # rad/s, the command to send
    scale: float  # < 1 when the acceleration (and jerk) bound shortened the change
    velocity_scale: float = 1.0  # < 1 when the request was above the velocity limits


def step_bounds(limits: MotionLimits, dt: float) -> np.ndarray:
    """The largest change of each joint's command in one period (rad/s): a_i·dt, where
    a_i = min(A_i, J_i·dt/2) (module docstring)."""
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be positive and finite, got {dt}")
    accel = np.minimum(limits.acceleration, limits.jerk * dt / 2.0)
    if not np.all(accel > 0) or not np.all(limits.velocity > 0):
        raise ValueError("velocity, acceleration and jerk limits must be positive")
    return accel * dt


class CommandShaper:
    """The last command sent, moved towards each request within the limits (module docstring)."""

    def __init__(self, limits: MotionLimits, dt: float) -> None:
        self.dt = float(dt)
        self.set_limits(limits)
        self.last: list[float] = [0.0] * len(self._vmax)

    def set_limits(self, limits: MotionLimits) -> None:
        """New limits (a live parameter); the last command is kept."""
        self.limits = limits
        self._vmax = [float(v) for v in limits.velocity]
        self._step = [float(s) for s in step_bounds(limits, self.dt)]

    @property
    def stopped(self) -> bool:
        return not any(self.last)

    def stop_time(self) -> float:
        """Seconds until a halt from the last command reaches zero (whole periods)."""
        periods = max((abs(v) / s for v, s in zip(self.last, self._step, strict=True)), default=0.0)
        return math.ceil(periods - 1e-12) * self.dt

    def reset(self) -> None:
        """The robot is known to be at rest (nothing commanded it, or it was reset)."""
        self.last = [0.0] * len(self._vmax)

    def shape(self, request: Sequence[float]) -> Shaped:
        """The next command towards `request` (finite, one value per joint)."""
        vmax, step, last = self._vmax, self._step, self.last
        if isinstance(request, np.ndarray):  # NumPy scalars cost ~5x a float in this arithmetic
            request = request.tolist()
        if len(request) != len(last):
            raise ValueError(f"expected {len(last)} joint velocities, got {len(request)}")
        # Plain floats, one pass per bound: a few µs a step (safety.limits does the same).
        over = max([abs(r) / m for r, m in zip(request, vmax, strict=True)])
        v_scale = 1.0
        if over > 1.0:  # uniformly, as the velocity clamp does: the direction is kept
            v_scale = 1.0 / over
            request = [r * v_scale for r in request]
        delta = [r - v for r, v in zip(request, last, strict=True)]
        ratio = max([abs(d) / s for d, s in zip(delta, step, strict=True)])
        if ratio <= 1.0:
            self.last = [float(r) for r in request]
            return Shaped(self.last, 1.0, v_scale)
        s = 1.0 / ratio
        self.last = [v + s * d for v, d in zip(last, delta, strict=True)]
        return Shaped(self.last, s, v_scale)

class OutputStage:
    """What a commander sends each period: a shaped move, a halt's deceleration and zeros,
    the stop on exit. `shaping` False: requests as they are and a halt is a step to zero."""

    def __init__(self, limits: MotionLimits, dt: float, zero_repeats: int = 3, shaping: bool = True,
                 limit_scale: float = 1.0) -> None:
        self.robot_limits = limits
        self.latch = ZeroLatch(zero_repeats)
        self.shaper = CommandShaper(limits.scaled(limit_scale), dt)
        self.shaping = shaping
        self._zero = [0.0] * len(limits.velocity)

    @property
    def halted(self) -> bool:
        return self.latch.halted

    def set_limit_scale(self, scale: float) -> None:
        self.shaper.set_limits(self.robot_limits.scaled(scale))

    def move(self, request: Sequence[float]) -> tuple[Shaped, bool]:
        """The command towards `request`, and whether it ends a halt."""
        if self.shaping:
            shaped = self.shaper.shape(request)
        else:
            shaped = Shaped([float(v) for v in request], 1.0)
            self.shaper.last = shaped.velocity
        return shaped, self.latch.move()

    def halt(self, answer: bool = False) -> tuple[list[float] | None, bool]:
        """One period of a halt: (the command to send or None, still decelerating).

        While the last command is not zero the next step of the deceleration; then zero
        `zero_repeats` times; then None (`answer`: zero every time, lockstep's one reply)."""
        if self.shaping and not self.shaper.stopped:
            self.latch.decelerate()
            velocity = self.shaper.shape(self._zero).velocity
            if self.shaper.stopped:
                self.latch.halt()  # the deceleration's last step was the first of the zeros
            return velocity, not self.shaper.stopped
        self.shaper.reset()
        return (list(self._zero) if self.latch.halt() or answer else None), False

    def exit_commands(self, max_steps: int) -> list[list[float]]:
        """The stop on the way out, one command a period: the deceleration (at most
        `max_steps`), then zero `zero_repeats` times. Leaves the stage halted at rest."""
        out = []
        while self.shaping and not self.shaper.stopped and len(out) < max_steps:
            out.append(self.shaper.shape(self._zero).velocity)
        self.shaper.reset()
        out += [list(self._zero) for _ in range(self.latch.repeats)]
        self.latch.halted = True
        return out
