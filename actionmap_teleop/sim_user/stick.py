"""From the value the user wants the interface to receive to the Joy axes that give it.

The simulated user decides in the interface's units: an action `a` for a learned map
(what `joy_input` publishes, so what the mapper receives) or the two stick values after
the dead zone for mode switching. `StickModel` inverts the Joy mapping on the way
(actionmap_teleop.joy.mapping: pick axes, clamp, dead zone with rescaling, invert, scale)
so the wanted value arrives, then adds the hand's noise to the raw deflection, which is
what a person's noise is: it passes through the same dead zone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from actionmap_teleop.joy.mapping import JoyMapping, clip_norm
from actionmap_teleop.resources import config_file
from actionmap_teleop.ros.params import load_yaml_parameters


def inverse_deadzone(values: np.ndarray, deadzone: float) -> np.ndarray:
    """The raw deflection that `apply_deadzone` maps to `values` (0 stays 0, |v| <= 1)."""
    v = np.clip(np.asarray(values, dtype=float), -1.0, 1.0)
    return np.where(v == 0.0, 0.0, np.sign(v) * (deadzone + np.abs(v) * (1.0 - deadzone)))


@dataclass(frozen=True)
class StickModel:
    """Joy axes for wanted (post-mapping) values, for any teleop_twist_joy-style mapping."""

    mapping: JoyMapping
    n_axes: int = 0  # axes in the published Joy (0: just enough for the mapping)

    @property
    def size(self) -> int:
        return max(self.n_axes, max(self.mapping.axes) + 1)

    def axes(self, wanted: Sequence[float], noise: float = 0.0, rng: np.random.Generator | None = None,
             ) -> list[float]:
        """Joy axes that the mapping turns into `wanted` (norm clipped to the mapping's max),
        plus Gaussian noise of std `noise` on each used raw axis, clamped to [-1, 1]."""
        m = self.mapping
        wanted = clip_norm(np.asarray(wanted, dtype=float), m.max_norm)
        if wanted.shape != (m.n,):
            raise ValueError(f"the mapping makes {m.n} values, got {wanted.shape[0]}")
        out = np.zeros(self.size)
        for k, idx in enumerate(m.axes):
            if idx < 0 or m.scale[k] == 0.0:
                continue
            v = wanted[k] / m.scale[k]
            if m.invert[k]:
                v = -v
            raw = float(inverse_deadzone(np.array([v]), m.deadzone)[0])
            if noise > 0.0 and rng is not None:
                raw += float(rng.normal(0.0, noise))
            out[idx] = float(np.clip(raw, -1.0, 1.0))
        return out.tolist()


def joy_input_mapping(path: str = "", node_name: str = "joy_input") -> JoyMapping:
    """The mapping joy_input uses, read from its params file (empty: config/joy_input.yaml)."""
    p = load_yaml_parameters(path or config_file("joy_input.yaml"), node_name)
    return JoyMapping(
        axes=tuple(int(i) for i in p["axes"]), scale=tuple(float(s) for s in p["scale"]),
        invert=tuple(bool(v) for v in p["invert"]), deadzone=float(p["deadzone"]),
        max_norm=float(p["max_action_norm"]), enable_button=int(p["enable_button"]),
    )


@dataclass(frozen=True)
class ModeSwitchButtons:
    """What the mode-switching user needs from mode_switch's params file."""

    mapping: JoyMapping  # its two stick axes and dead zone (no scale: the node scales by mode)
    next_button: int
    previous_button: int
    enable_button: int
    scale_linear: float  # m/s at full deflection
    scale_angular: float  # rad/s


def mode_switch_settings(path: str = "", node_name: str = "mode_switch") -> ModeSwitchButtons:
    """mode_switch's axes, dead zone, buttons and speeds (empty path: config/mode_switch.yaml)."""
    p = load_yaml_parameters(path or config_file("mode_switch.yaml"), node_name)
    mapping = JoyMapping(axes=(int(p["axis_horizontal"]), int(p["axis_vertical"])), scale=(1.0, 1.0),
                         invert=(False, False), deadzone=float(p["deadzone"]), max_norm=np.sqrt(2.0))
    return ModeSwitchButtons(mapping, int(p["next_mode_button"]), int(p["previous_mode_button"]),
                             int(p["enable_button"]), float(p["scale_linear"]), float(p["scale_angular"]))
