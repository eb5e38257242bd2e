"""mode_switch's buttons on the real sim: modes cycle on press edges both ways with
wrap-around (reported on the mode topic), and reset works with the stick deflected.

Buttons are the defaults of config/mode_switch.yaml (Extreme 3D Pro): next = 1 (thumb),
previous = 2, reset = 6.
"""

from __future__ import annotations

import numpy as np
from mode_switch_support import Hand, press, settle, sim_teleop

from actionmap_teleop.cartesian import MODES

NEXT, PREVIOUS, RESET = 1, 2, 6


def test_next_and_previous_cycle_with_wrap_around() -> None:
    with sim_teleop() as (g, node, joy, rec):
        joy.publish()  # a first message with no button down: edges count from here
        g.spin_for(0.1)
        assert rec.modes[-1] == "xy"
        labels = [m.label for m in MODES]
        for expected in labels[1:] + labels[:1]:  # xz ... yaw_roll, then wrap to xy
            press(g, joy, NEXT)
            reported = g.spin_until(lambda e=expected: rec.modes[-1] == e, timeout=2.0)
            assert reported, (expected, rec.modes[-3:])
        press(g, joy, PREVIOUS)  # xy -> wraps back to yaw_roll
        assert g.spin_until(lambda: rec.modes[-1] == "yaw_roll", timeout=2.0), rec.modes[-3:]
        press(g, joy, PREVIOUS)
        assert g.spin_until(lambda: rec.modes[-1] == "pitch_roll", timeout=2.0), rec.modes[-3:]
        # Holding a button is one press, not a repeat.
        press(g, joy, NEXT, hold_s=0.5)
        g.spin_for(0.3)
        assert rec.modes[-1] == "yaw_roll" and node.mode.label == "yaw_roll", rec.modes[-3:]


def test_reset_with_the_stick_deflected() -> None:
    with sim_teleop() as (g, node, joy, rec):
        hand = Hand(rec)
        home_q = rec.arm_q().copy()
        start = hand.pose()
        joy.stick(0.0, 1.0)
        assert g.spin_until(lambda: hand.motion_from(start)[0] > 0.03, timeout=10.0)

        press(g, joy, RESET)  # the stick stays deflected throughout
        assert g.spin_until(lambda: np.allclose(rec.arm_q(), home_q, atol=1e-4), timeout=5.0), rec.arm_q()
        assert settle(g, rec), "the robot kept moving after the reset"
        assert np.allclose(rec.arm_q(), home_q, atol=1e-4), "a deflected stick drove the reset robot away"

        joy.stick(0.0, 0.0)  # centring re-arms; then the stick drives again
        g.spin_for(0.1)
        joy.stick(0.0, 1.0)
        assert g.spin_until(lambda: hand.motion_from(start)[0] > 0.01, timeout=10.0)
