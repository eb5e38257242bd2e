"""mode_switch drives the real sim robot in the base frame, REP 103 signs.

XY: stick up (axis 1 = +1) moves the hand forward (+x), stick left (axis 0 = +1) moves it
left (+y), with no motion in z. A rotation mode turns the hand with its position held.
Motion is read back from the sim: FK of its /joint_states (the controlled frame) and its
own /hand_pose for the translation.
"""

from __future__ import annotations

import numpy as np
from mode_switch_support import Hand, settle, sim_teleop

MOVE = 0.03  # m (or rad x 0.1/0.03 below) the driven DOF must reach
DRIFT = 3e-3  # m in the DOFs that must hold still
ROT_DRIFT = 0.01  # rad


def pose_xyz(rec) -> np.ndarray:
    return rec.hand()[0]


def test_xy_up_is_forward_and_left_is_left() -> None:
    with sim_teleop() as (g, node, joy, rec):
        hand = Hand(rec)
        start, sim_start = hand.pose(), pose_xyz(rec)

        joy.stick(0.0, 1.0)  # up
        assert g.spin_until(lambda: hand.motion_from(start)[0] > MOVE, timeout=10.0), hand.motion_from(start)
        joy.stick(0.0, 0.0)
        assert settle(g, rec)
        fwd = hand.motion_from(start)
        assert abs(fwd[1]) < DRIFT and abs(fwd[2]) < DRIFT, f"stick up: {fwd}"
        assert np.all(np.abs(fwd[3:]) < ROT_DRIFT), f"stick up turned the hand: {fwd}"
        sim_fwd = pose_xyz(rec) - sim_start
        assert sim_fwd[0] > MOVE and abs(sim_fwd[1]) < DRIFT and abs(sim_fwd[2]) < DRIFT, sim_fwd

        mid, sim_mid = hand.pose(), pose_xyz(rec)
        joy.stick(1.0, 0.0)  # left
        assert g.spin_until(lambda: hand.motion_from(mid)[1] > MOVE, timeout=10.0), hand.motion_from(mid)
        joy.stick(0.0, 0.0)
        assert settle(g, rec)
        left = hand.motion_from(mid)
        assert abs(left[0]) < DRIFT and abs(left[2]) < DRIFT, f"stick left: {left}"
        assert np.all(np.abs(left[3:]) < ROT_DRIFT), f"stick left turned the hand: {left}"
        sim_left = pose_xyz(rec) - sim_mid
        assert sim_left[1] > MOVE and abs(sim_left[0]) < DRIFT and abs(sim_left[2]) < DRIFT, sim_left


def test_yaw_pitch_left_turns_about_z_in_place() -> None:
    with sim_teleop({"initial_mode": "yaw_pitch"}) as (g, node, joy, rec):
        hand = Hand(rec)
        start = hand.pose()
        joy.stick(1.0, 0.0)  # left: +yaw, counter-clockwise seen from above
        assert g.spin_until(lambda: hand.motion_from(start)[5] > 0.15, timeout=10.0), hand.motion_from(start)
        joy.stick(0.0, 0.0)
        assert settle(g, rec)
        turn = hand.motion_from(start)
        assert np.all(np.abs(turn[:3]) < DRIFT), f"yaw moved the hand: {turn}"
        assert abs(turn[3]) < ROT_DRIFT and abs(turn[4]) < ROT_DRIFT, f"yaw tilted the hand: {turn}"
