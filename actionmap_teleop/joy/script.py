"""Scripted joystick input: a sequence of segments of constant stick and button state.

A script is a list of segments `(duration_s, axes, buttons)`, written as YAML or JSON
(JSON is YAML), either as lists `[[1.0, [0.0, 1.0], []], [0.5, [0.0, 0.0], [1]]]` or as
mappings `[{duration: 1.0, axes: [0.0, 1.0], buttons: []}, ...]`. Segments may have
different numbers of axes/buttons; `ScriptedJoy` pads them all to the widest with 0 so
every published message has the same shape, as a real joystick's would.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml


@dataclass(frozen=True)
class Segment:
    duration_s: float
    axes: tuple[float, ...]
    buttons: tuple[int, ...] = ()


def _segment(item: Any, k: int) -> Segment:
    if isinstance(item, dict):
        unknown = set(item) - {"duration", "duration_s", "axes", "buttons"}
        if unknown:
            raise ValueError(f"script segment {k}: unknown key(s) {sorted(unknown)}")
        duration = item.get("duration", item.get("duration_s"))
        axes, buttons = item.get("axes", []), item.get("buttons", [])
    elif isinstance(item, list | tuple) and 1 <= len(item) <= 3:
        duration, axes, buttons = (list(item) + [[], []])[:3]
    else:
        raise ValueError(f"script segment {k} must be [duration_s, axes, buttons] or a mapping, got {item!r}")
    try:
        duration = float(duration)
        axes_t = tuple(float(a) for a in axes)
        buttons_t = tuple(int(b) for b in buttons)
    except (TypeError, ValueError) as err:
        raise ValueError(f"script segment {k}: {err}") from None
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"script segment {k}: duration must be a positive number, got {duration}")
    if not all(math.isfinite(a) for a in axes_t):
        raise ValueError(f"script segment {k}: axes must be finite, got {list(axes_t)}")
    return Segment(duration, axes_t, buttons_t)


def parse_script(data: Any) -> list[Segment]:
    """Segments from already-parsed data or a YAML/JSON string; raises ValueError."""
    if isinstance(data, str):
        try:
            data = yaml.safe_load(data)
        except yaml.YAMLError as err:
            raise ValueError(f"script is not valid YAML/JSON: {err}") from None
    if not isinstance(data, list) or not data:
        raise ValueError(f"script must be a non-empty list of segments, got {data!r}")
    return [_segment(item, k) for k, item in enumerate(data)]


def load_script_file(path: str | Path) -> list[Segment]:
    """Segments from a YAML/JSON file: the list itself, or a mapping with a `script` key."""
    data = yaml.safe_load(Path(path).read_text())
    if isinstance(data, dict) and "script" in data:
        data = data["script"]
    return parse_script(data)


class ScriptedJoy:
    """The state a scripted joystick shows at time t since the start."""

    def __init__(self, segments: Sequence[Segment]) -> None:
        if not segments:
            raise ValueError("a script needs at least one segment")
        self.segments = list(segments)
        self.n_axes = max(len(s.axes) for s in self.segments)
        self.n_buttons = max(len(s.buttons) for s in self.segments)
        self.duration_s = sum(s.duration_s for s in self.segments)
        self._ends = list(_cumsum(s.duration_s for s in self.segments))

    def state(self, t: float) -> tuple[list[float], list[int]] | None:
        """(axes, buttons) at `t` seconds (segment k holds on [start_k, end_k)); None once over."""
        if t < 0.0 or t >= self.duration_s:
            return None
        k = next(i for i, end in enumerate(self._ends) if t < end)
        seg = self.segments[k]
        axes = list(seg.axes) + [0.0] * (self.n_axes - len(seg.axes))
        buttons = list(seg.buttons) + [0] * (self.n_buttons - len(seg.buttons))
        return axes, buttons

    def samples(self, rate_hz: float) -> Iterator[tuple[float, list[float], list[int]]]:
        """(t, axes, buttons) at t = 0, 1/rate, ... while the script lasts (e.g. to write a bag)."""
        i = 0
        while (state := self.state(i / rate_hz)) is not None:
            yield (i / rate_hz, *state)
            i += 1


def _cumsum(values) -> Iterator[float]:
    total = 0.0
    for v in values:
        total += v
        yield total
