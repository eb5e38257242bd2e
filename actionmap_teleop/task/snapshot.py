"""What the task monitor sees of the scene at one instant: the cup and its contents.

`PandaSim.task_snapshot(t)` makes one; `sim_robot` publishes it as a JSON std_msgs/String
(`to_json`) and `task_monitor` reads it back (`from_json`), so the same scoring runs on a
live sim, over ROS, or on a recorded list of snapshots.

Fields (all in the robot base frame, SI units):
- t: time (s) of the state (the sim's clock).
- cup: the cup's object name; position (3,), quaternion (w, x, y, z); tilt (rad from upright).
- held: welded to the hand (the gripper closed around it).
- location: `hand` (held), `falling`, or the name of what it stands on or in: an object
  (`blue_box`, `red_container`, `green_bin`), `table` or `floor`.
- clearance: height (m) of the cup's lowest point above the surface under its centre.
- contents: fractions of the contents by where they are: `cup` (still in it), `falling`,
  or the name of where they landed (as for `location`); empty for a cup without contents.
- resets: how many times the sim was reset (the robot's /reset service) since it started.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

IN_CUP = "cup"
FALLING = "falling"
HAND = "hand"


@dataclass(frozen=True)
class TaskSnapshot:
    t: float
    cup: str
    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]
    tilt: float
    held: bool
    location: str
    clearance: float
    contents: dict[str, float] = field(default_factory=dict)
    resets: int = 0

    def fraction(self, place: str) -> float:
        return float(self.contents.get(place, 0.0))

    def to_dict(self) -> dict:
        return {
            "t": self.t,
            "cup": self.cup,
            "position": list(self.position),
            "quaternion": list(self.quaternion),
            "tilt": self.tilt,
            "held": self.held,
            "location": self.location,
            "clearance": self.clearance,
            "contents": dict(self.contents),
            "resets": self.resets,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"))

    @classmethod
    def from_dict(cls, doc: dict) -> TaskSnapshot:
        """A snapshot from its dict form; ValueError naming the bad field (never NaN through)."""
        if not isinstance(doc, dict):
            raise ValueError(f"a task snapshot must be a JSON object, got {type(doc).__name__}")
        try:
            snap = cls(
                t=float(doc["t"]),
                cup=str(doc["cup"]),
                position=tuple(float(v) for v in doc["position"]),
                quaternion=tuple(float(v) for v in doc["quaternion"]),
                tilt=float(doc["tilt"]),
                held=bool(doc["held"]),
                location=str(doc["location"]),
                clearance=float(doc["clearance"]),
                contents={str(k): float(v) for k, v in (doc.get("contents") or {}).items()},
                resets=int(doc.get("resets", 0)),
            )
        except KeyError as err:
            raise ValueError(f"task snapshot lacks the field {err}") from None
        except (TypeError, ValueError) as err:
            raise ValueError(f"task snapshot has a bad field: {err}") from None
        numbers = [
            snap.t,
            snap.tilt,
            snap.clearance,
            *snap.position,
            *snap.quaternion,
            *snap.contents.values(),
        ]
        if len(snap.position) != 3 or len(snap.quaternion) != 4 or not all(math.isfinite(v) for v in numbers):
            raise ValueError(
                "task snapshot: position/quaternion must be 3/4 finite numbers, all values finite"
            )
        if snap.resets < 0 or any(v < 0 for v in snap.contents.values()):
            raise ValueError("task snapshot: resets and contents fractions must not be negative")
        return snap

    @classmethod
    def from_json(cls, text: str) -> TaskSnapshot:
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as err:
            raise ValueError(f"task snapshot is not JSON: {err}") from None
        return cls.from_dict(doc)
