"""The gripper of the arm's sim (sim/panda_sim.py): the fingers, and the cup they hold.

Each step, on the arm's new pose, the fingers move towards open or closed (the gripper's
target, `closed`) at `finger_speed`. Closing around a cup between the fingers stops at its
surface and welds the cup to the hand (sim/cup.py); opening lets go at the next step. A
finger move that would collide is refused (the fingers hold where they were), which never
stops the arm: the arm and the fingers are checked separately.
"""

from __future__ import annotations

import numpy as np

from actionmap_teleop.sim.cup import Cup
from actionmap_teleop.sim.sim_model import SimModel


class SimGripper:
    """The fingers' positions (`f`, m), the target (`closed`) and the cup welded to the hand (`held`)."""

    def __init__(self, mj: SimModel, cups: dict[str, Cup], n_fingers: int, finger_open: float,
                 finger_closed: float, finger_speed: float) -> None:
        self.mj, self.cups = mj, cups
        self.n_fingers, self.finger_open, self.finger_closed = n_fingers, finger_open, finger_closed
        self.finger_speed = finger_speed
        self.f = np.full(n_fingers, finger_open)
        self.closed = False
        self.held: Cup | None = None

    def reset(self) -> None:
        """Open, holding nothing."""
        self.f = np.full(self.n_fingers, self.finger_open)
        self.closed = False
        self.held = None

    def step(self, q: np.ndarray, dt: float, info: dict) -> None:
        """Move the fingers with the arm at q; grasp (weld) or release a cup. `info` gets the
        StepResult fields released, gripper_contact and grasped."""
        f_old = self.f
        if not self.closed and self.held is not None:
            info["released"] = self.held.name
            self.held.detach()
            self.held = None
        stop = self._stop(q, f_old) if self.closed else None
        self._move(q, f_old, stop, dt, info)
        if stop is not None and self.held is None and np.all(self.f <= stop.radius + 1e-9):
            self.mj.pose(q, self.f)
            stop.attach(*self.mj.hand_frame())
            self.held = stop
            info["grasped"] = stop.name

    def _stop(self, q: np.ndarray, f_old: np.ndarray) -> Cup | None:
        """The cup the closing fingers stop at: the held one, or one between the open fingers."""
        if self.held is not None:
            return self.held
        self.mj.pose(q, f_old)
        grip, hand_r = self.mj.grip_frame()
        for cup in self.cups.values():
            if np.all(f_old >= cup.radius - 1e-9) and cup.between_fingers(grip, hand_r):
                return cup
        return None

    def _move(self, q: np.ndarray, f_old: np.ndarray, stop: Cup | None, dt: float, info: dict) -> None:
        """Towards the target at finger_speed, not inside `stop`; held where they would collide."""
        goal = self.finger_closed if self.closed else self.finger_open
        f_new = f_old + np.clip(goal - f_old, -self.finger_speed * dt, self.finger_speed * dt)
        if stop is not None:
            f_new = np.maximum(f_new, stop.radius)
        if np.any(f_new != f_old):
            hit = self.mj.detect(q, f_new, self.held)
            if hit:
                info["gripper_contact"] = hit[0]
                f_new = f_old
            self.f = f_new
