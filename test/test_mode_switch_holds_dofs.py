"""mode_switch holds the DOFs a mode does not move, end to end on the real sim robot.

Issue 15: in mode XY a long push forward moved the hand x 0.31 -> 0.78 m while z fell
0.59 -> 0.45 m ("near a singularity"). Pushing XY forward at full deflection for 5 s now
moves the hand forward until the stretched-out arm's slowdown stops it, with z, roll,
pitch and yaw (and y, the stick's idle axis) held; read back from the sim's /joint_states
(FK of the controlled frame).
"""

from __future__ import annotations

import time

import numpy as np
from mode_switch_support import Hand, settle, sim_teleop

PUSH_S = 5.0
HELD_POSITION = 5e-3  # m
HELD_ANGLE = np.radians(1.0)


def test_xy_forward_for_five_seconds_holds_z_and_the_orientation() -> None:
    with sim_teleop() as (g, node, joy, rec):
        hand = Hand(rec)
        start = hand.pose()
        worst = np.zeros(6)
        joy.stick(0.0, 1.0)  # forward, full deflection
        end = time.monotonic() + PUSH_S
        while time.monotonic() < end:
            g.spin_for(0.02)
            worst = np.maximum(worst, np.abs(hand.motion_from(start)))
        joy.stick(0.0, 0.0)
        assert settle(g, rec)
        moved = hand.motion_from(start)
        worst = np.maximum(worst, np.abs(moved))
        summary = (f"moved {np.round(moved, 4)}, worst |drift| {worst[1:3] * 1e3} mm, "
                   f"{np.degrees(worst[3:])} deg")
        assert moved[0] > 0.2, f"the hand did not go forward: {summary}"
        assert worst[2] < HELD_POSITION, f"z drifted: {summary}"
        assert np.all(worst[3:] < HELD_ANGLE), f"the hand turned: {summary}"
        assert worst[1] < HELD_POSITION, f"y drifted: {summary}"
