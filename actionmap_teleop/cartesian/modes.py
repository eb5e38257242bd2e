"""The six Cartesian modes of the mode-switching baseline and the stick-to-twist mapping.

A 2-axis stick drives two of the hand's six Cartesian DOFs at a time, all in the
robot base (table) frame, REP 103: x forward, y left, z up. Twists are
(vx, vy, vz, wx, wy, wz) at the hand origin with base-aligned axes, the layout of
`PandaKinematics.jacobian`.

Stick signs follow the joy driver: `h` (the left/right axis) is +1 for stick left,
`v` (the forward/back axis) is +1 for stick up/forward. Each mode says what +1 on
each of them does. Translation modes read like looking at the robot from where
the plane is seen head-on, so "stick left" is "screen left":

- XY (from above, robot's front up):  up -> +x (forward),  left -> +y (left).
- XZ (from the robot's right side):   up -> +z (up),       left -> -x (back);
  so stick right moves the hand forward, as +x lies to the right in that view.
- YZ (from behind the robot):         up -> +z (up),       left -> +y (left).

Rotation modes are pure angular velocity about base axes (yaw = z, pitch = y,
roll = x) with zero linear velocity, so the hand's position is held. The hand
turns the way the stick itself is tilted (the stick is a little copy of the tool):

- YAW_PITCH:  left -> +yaw (counter-clockwise seen from above), up -> +pitch
  (rotating about +y takes the stick's top, +z, towards +x: forward).
- PITCH_ROLL: up -> +pitch, left -> -roll (rotating about -x takes +z towards +y: left).
- YAW_ROLL:   left -> +yaw, up -> +roll (yaw stays on the left/right axis in both yaw modes).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np


def _unit(index: int, sign: float) -> tuple[float, ...]:
    t = [0.0] * 6
    t[index] = sign
    return tuple(t)


VX, VY, VZ, WX, WY, WZ = range(6)


class Mode(Enum):
    """A mode: its name on the mode topic and the twist directions of +1 on each axis.

    `horizontal` is the unit twist for the left/right axis at +1 (stick left),
    `vertical` the one for the forward/back axis at +1 (stick up).
    """

    XY = ("xy", _unit(VY, 1.0), _unit(VX, 1.0))
    XZ = ("xz", _unit(VX, -1.0), _unit(VZ, 1.0))
    YZ = ("yz", _unit(VY, 1.0), _unit(VZ, 1.0))
    YAW_PITCH = ("yaw_pitch", _unit(WZ, 1.0), _unit(WY, 1.0))
    PITCH_ROLL = ("pitch_roll", _unit(WX, -1.0), _unit(WY, 1.0))
    YAW_ROLL = ("yaw_roll", _unit(WZ, 1.0), _unit(WX, 1.0))

    def __init__(self, label: str, horizontal: tuple[float, ...], vertical: tuple[float, ...]) -> None:
        self.label = label
        self.horizontal = np.array(horizontal)
        self.vertical = np.array(vertical)

    @property
    def is_rotation(self) -> bool:
        return not np.any(self.horizontal[:3]) and not np.any(self.vertical[:3])

    @property
    def title(self) -> str:
        """The mode as people read it (the study's screens): "XY translation", "yaw-pitch rotation"."""
        if self.is_rotation:
            return f"{self.label.replace('_', '-')} rotation"
        return f"{self.label.upper()} translation"

    @property
    def dofs(self) -> tuple[int, int]:
        """Indices (0..5 in the twist) of the two DOFs this mode drives."""
        return int(np.flatnonzero(self.horizontal)[0]), int(np.flatnonzero(self.vertical)[0])

    @classmethod
    def from_label(cls, label: str) -> Mode:
        for mode in cls:
            if mode.label == label.strip().lower():
                return mode
        raise ValueError(f"unknown mode {label!r}; expected one of {', '.join(m.label for m in cls)}")


# The cycling order of the user study: the three planes, then the three rotation pairs.
MODES: tuple[Mode, ...] = tuple(Mode)


def next_mode(mode: Mode, step: int = 1) -> Mode:
    """The mode `step` places on in the cycle (negative: previous), wrapping around."""
    return MODES[(MODES.index(mode) + step) % len(MODES)]


@dataclass(frozen=True)
class Scales:
    """Speed at full deflection: m/s for translation modes, rad/s for rotation modes."""

    linear: float
    angular: float


def twist_from_axes(mode: Mode, ax0: float, ax1: float, scales: Scales) -> np.ndarray:
    """Hand twist (6,) for stick values ax0 (left/right, left = +1) and ax1 (up = +1).

    Values are clipped to [-1, 1]; the caller applies the dead zone first
    (`actionmap_teleop.joy.mapping.apply_deadzone`).
    Non-finite input gives zero: the caller also rejects it, this is the last guard.
    """
    if not (np.isfinite(ax0) and np.isfinite(ax1)):
        return np.zeros(6)
    h, v = float(np.clip(ax0, -1.0, 1.0)), float(np.clip(ax1, -1.0, 1.0))
    speed = scales.angular if mode.is_rotation else scales.linear
    return speed * (h * mode.horizontal + v * mode.vertical)
