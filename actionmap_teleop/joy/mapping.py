"""Joy axes -> action vector: pure functions, shared by joy_input and the mode switch.

The steps, in order (`JoyMapping.map`):
1. `pick_axes`: the configured axis indices (-1 = unused component, always 0); fewer axes
   than an index needs, or a picked NaN/Inf, is `JoyInputError`.
2. clamp to [-1, 1] (the joy driver's range; a wild value must not pass through), then
   `apply_deadzone` with rescaling so the output still reaches ±1 just outside the dead zone.
3. per-component invert and scale.
4. `clip_norm`: the action vector's Euclidean norm is bounded (direction kept).
A configured deadman (`enable_button` >= 0) that is not held gives the zero action.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from actionmap_teleop.status_codes import Problem, StatusCode


class JoyInputError(ValueError):
    """A Joy message that cannot be mapped (too short, NaN/Inf): the caller sends zero.

    `code` says which: INVALID_INPUT (too few axes) or NONFINITE_INPUT (a NaN/Inf axis).
    """

    def __init__(self, reason: str, code: StatusCode = StatusCode.INVALID_INPUT) -> None:
        super().__init__(reason)
        self.code = code

    @property
    def problem(self) -> Problem:
        return Problem(self.code, str(self))


def apply_deadzone(values: np.ndarray | float, deadzone: float) -> np.ndarray:
    """|v| <= dz -> 0, else sign(v)(|v| - dz)/(1 - dz): continuous at the edge, ±1 stays ±1."""
    v = np.asarray(values, dtype=float)
    if deadzone <= 0.0:
        return v.copy()
    if deadzone >= 1.0:
        return np.zeros_like(v)
    mag = np.abs(v)
    return np.where(mag <= deadzone, 0.0, np.sign(v) * (mag - deadzone) / (1.0 - deadzone))


def pick_axes(axes: Sequence[float], indices: Sequence[int]) -> np.ndarray:
    """axes[i] for each index (-1 -> 0.0); raises JoyInputError naming the problem."""
    out = np.zeros(len(indices))
    for k, idx in enumerate(indices):
        if idx < 0:
            continue
        if idx >= len(axes):
            raise JoyInputError(f"Joy has {len(axes)} axes, axis index {idx} needs at least {idx + 1}",
                                StatusCode.INVALID_INPUT)
        value = float(axes[idx])
        if not math.isfinite(value):
            raise JoyInputError(f"Joy axis {idx} is {value}", StatusCode.NONFINITE_INPUT)
        out[k] = value
    return out


def clip_norm(action: np.ndarray, max_norm: float) -> np.ndarray:
    """Scale `action` down (direction kept) so that ||action|| <= max_norm."""
    norm = float(np.linalg.norm(action))
    if norm <= max_norm or norm == 0.0:
        return np.asarray(action, dtype=float).copy()
    return np.asarray(action, dtype=float) * (max_norm / norm)


def button_held(buttons: Sequence[int], index: int) -> bool:
    """Whether button `index` is pressed; a message too short to have it counts as released."""
    return 0 <= index < len(buttons) and bool(buttons[index])


@dataclass(frozen=True)
class JoyMapping:
    """teleop_twist_joy-style mapping of Joy axes to an n-component action (n = len(axes))."""

    axes: tuple[int, ...]
    scale: tuple[float, ...]
    invert: tuple[bool, ...]
    deadzone: float = 0.05
    max_norm: float = 1.0
    enable_button: int = -1  # -1: no deadman

    def __post_init__(self) -> None:
        n = len(self.axes)
        if n == 0:
            raise ValueError("axes must list at least one axis index")
        if len(self.scale) != n or len(self.invert) != n:
            raise ValueError(
                f"axes, scale and invert must have the same length (got {n}, {len(self.scale)}, "
                f"{len(self.invert)})"
            )
        if any(i < -1 for i in self.axes):
            raise ValueError(f"axis indices must be >= -1 (got {list(self.axes)})")
        if not all(math.isfinite(s) for s in self.scale):
            raise ValueError(f"scale must be finite (got {list(self.scale)})")
        if not 0.0 <= self.deadzone < 1.0:
            raise ValueError(f"deadzone must be in [0, 1) (got {self.deadzone})")
        if not (math.isfinite(self.max_norm) and self.max_norm > 0.0):
            raise ValueError(f"max_norm must be a positive number (got {self.max_norm})")

    @property
    def n(self) -> int:
        return len(self.axes)

    def zero(self) -> np.ndarray:
        return np.zeros(self.n)

    def map(self, axes: Sequence[float], buttons: Sequence[int]) -> np.ndarray:
        """The action for one Joy message; raises JoyInputError (caller publishes zero)."""
        raw = pick_axes(axes, self.axes)  # validate even when the deadman is released
        if self.enable_button >= 0 and not button_held(buttons, self.enable_button):
            return self.zero()
        v = apply_deadzone(np.clip(raw, -1.0, 1.0), self.deadzone)
        v = np.where(np.asarray(self.invert, dtype=bool), -v, v) * np.asarray(self.scale, dtype=float)
        return clip_norm(v, self.max_norm)
