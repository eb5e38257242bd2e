"""mode_switch holds the DOFs a mode does not move, end to end on the real sim robot.

Issue 15: in mode XY a long push forward moved the hand x 0.31 -> 0.78 m while z fell
0.59 -> 0.45 m ("near a singularity"). Pushing XY forward at full deflection for 5 s (and
on until the edge is reached, should a loaded machine have slowed the loop) now moves the
hand forward until the stretched-out arm's slowdown stops it, with z, roll, pitch and yaw
(and y, the stick's idle axis) held; read back from the sim's /joint_states (FK of the
controlled frame). At the edge mode_switch reports SINGULARITY_SLOWDOWN.
"""

from __future__ import annotations

import time

import numpy as np
from fault_support import StatusLog
from mode_switch_support import Hand, settle, sim_teleop

from actionmap_teleop.status_codes import StatusCode

PUSH_S = 5.0  # at least; on a loaded machine, on until the edge's slowdown shows (MAX_PUSH_S at most)
MAX_PUSH_S = 20.0
HELD_POSITION = 5e-3  # m
HELD_ANGLE = np.radians(1.0)


def test_xy_forward_for_five_seconds_holds_z_and_the_orientation() -> None:
    with sim_teleop() as (g, node, joy, rec):
        hand = Hand(rec)
        status = StatusLog(g.node("holds_dofs_test"), "/mode_switch/status")
        start = hand.pose()
        worst = np.zeros(6)

        def slowed() -> list[str]:
            return [r for _, c, r in status.entries
                    if c == StatusCode.SINGULARITY_SLOWDOWN and "moving towards a singularity" in r]

        joy.stick(0.0, 1.0)  # forward, full deflection
        t0 = time.monotonic()
        while time.monotonic() - t0 < MAX_PUSH_S and (time.monotonic() - t0 < PUSH_S or not slowed()):
            g.spin_for(0.02)
            worst = np.maximum(worst, np.abs(hand.motion_from(start)))
        pushed = time.monotonic() - t0
        joy.stick(0.0, 0.0)
        assert settle(g, rec)
        moved = hand.motion_from(start)
        worst = np.maximum(worst, np.abs(moved))
        summary = (f"pushed {pushed:.1f} s, moved {np.round(moved, 4)}, worst |drift| y, z "
                   f"{worst[1:3] * 1e3} mm, roll, pitch, yaw {np.degrees(worst[3:])} deg")
        assert moved[0] > 0.2, f"the hand did not go forward: {summary}"
        assert worst[2] < HELD_POSITION, f"z drifted: {summary}"
        assert np.all(worst[3:] < HELD_ANGLE), f"the hand turned: {summary}"
        assert worst[1] < HELD_POSITION, f"y drifted: {summary}"
        assert slowed(), f"no slowdown at the edge: {sorted({c for _, c, _ in status.entries})}; {summary}"
