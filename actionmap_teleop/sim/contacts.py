"""Which contacts of the arm's sim count as collisions (the rules: sim/panda_sim.py's docstring).

`ContactRules` tells a collision from an allowed contact by the bodies involved; `collisions`
reads MuJoCo's contact list after mj_collision; `blocking` keeps the contacts that refuse a
step (a step that only keeps or reduces the penetration of an unheld cup is allowed).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from actionmap_teleop.sim.cup import HELD_TOLERANCE
from actionmap_teleop.sim.scene import body_name, geom_name


@dataclass(frozen=True)
class Contact:
    """A contact between two geoms (and their bodies); distance < 0 is penetration (m)."""

    geom1: str
    geom2: str
    body1: str
    body2: str
    distance: float

    def describe(self) -> str:
        depth = -self.distance
        return f"{self.body1} ({self.geom1}) touches {self.body2} ({self.geom2}), depth {depth:.4f} m"


@dataclass(frozen=True)
class ContactRules:
    """The body ids the rules name: the hand frame's body, the fingers, the graspable objects
    and every body of the arm and its gripper."""

    hand: int
    fingers: frozenset[int]
    graspable: frozenset[int]
    robot: frozenset[int]

    def counts(self, b1: int, b2: int, dist: float = -1.0, held: int | None = None) -> bool:
        """Whether a contact between bodies b1, b2 is a collision; `held`: the held cup's body."""
        if (b1 in self.fingers and b2 in self.graspable) or (b2 in self.fingers and b1 in self.graspable):
            return False
        if held in (b1, b2):
            other = b2 if b1 == held else b1
            if other == self.hand:
                return False
            return other in self.robot or dist < -HELD_TOLERANCE
        return b1 in self.robot or b2 in self.robot


def collisions(model: mujoco.MjModel, data: mujoco.MjData, rules: ContactRules, held: int | None, *,
               first: bool, include_ignored: bool) -> list[Contact]:
    """The contacts that count (all of them with include_ignored) at data's configuration, after
    kinematics; runs mj_collision."""
    mujoco.mj_collision(model, data)
    found: list[Contact] = []
    if data.ncon == 0:
        return found
    contacts = data.contact  # struct of arrays: far cheaper than one Python object per contact
    geoms, dists = contacts.geom.copy(), contacts.dist.copy()
    bodies = model.geom_bodyid[geoms]
    for (g1, g2), (b1, b2), dist in zip(geoms.tolist(), bodies.tolist(), dists.tolist(), strict=True):
        if include_ignored or rules.counts(b1, b2, dist, held):
            names = geom_name(model, g1), geom_name(model, g2), body_name(model, b1), body_name(model, b2)
            found.append(Contact(*names, dist))
            if first:
                break
    return found


def _deepest(contacts: list[Contact]) -> dict[tuple[str, str], float]:
    out: dict[tuple[str, str], float] = {}
    for c in contacts:
        out[(c.geom1, c.geom2)] = min(out.get((c.geom1, c.geom2), np.inf), c.distance)
    return out


def blocking(hits: list[Contact], before: Callable[[], list[Contact]], cups: set[str],
             held: str | None) -> list[Contact]:
    """The contacts that refuse a step: all of them, unless each is with an unheld cup and was at
    least as deep before the step (moving out of a cup that landed on the arm). `before` gives
    the contacts before the step; it is called only in that case (it moves the sim's data)."""
    if not hits or any({h.body1, h.body2}.isdisjoint(cups) or held in (h.body1, h.body2) for h in hits):
        return hits
    was, now = _deepest(before()), _deepest(hits)
    deeper = {pair for pair, dist in now.items() if dist < was.get(pair, np.inf) - 1e-9}
    return [h for h in hits if (h.geom1, h.geom2) in deeper]
