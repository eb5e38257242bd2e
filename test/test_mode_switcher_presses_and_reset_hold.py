"""The mode switcher's button edges and reset hold, message by message (cartesian.mode_switch,
no ROS): a button held in the first Joy is one press, not one per message; next and previous
pressed together cancel; after a reset a centred stick releases the hold only once the reset
is no longer pending (asked only then). The node tests see these through DDS; a reset that
stays pending while the stick is centred they do not reach."""

from __future__ import annotations

import numpy as np

from actionmap_teleop.cartesian import HoldSettings, Mode, Scales
from actionmap_teleop.cartesian.mode_switch import Buttons, JoySettings, ModeSwitcher
from actionmap_teleop.robot.profile import load_profile
from actionmap_teleop.status_codes import StatusCode

SETTINGS = JoySettings(axes=(0, 1), deadzone=0.1, buttons=Buttons(next_mode=1, previous_mode=2, reset=6))
KIN = load_profile("panda").kinematics()


def buttons(*down: int) -> list[int]:
    return [int(i in down) for i in range(12)]


def never_pending() -> bool:
    return False


def test_a_held_first_button_is_one_press() -> None:
    core = ModeSwitcher(KIN, Mode.XY, 0.01)
    modes = []
    for held in (buttons(1), buttons(1), buttons(1), buttons(), buttons(1)):
        core.take_joy([0.0, 0.0], held, 0, SETTINGS, never_pending)
        modes.append(core.mode.label)
    assert modes == ["xz", "xz", "xz", "xz", "yz"]
    core.take_joy([0.0, 0.0], buttons(), 0, SETTINGS, never_pending)
    update = core.take_joy([0.0, 0.0], buttons(1, 2), 0, SETTINGS, never_pending)
    assert update.mode_step == 0 and core.mode is Mode.YZ and update.pressed == {1, 2}


def test_the_reset_hold_waits_for_a_centred_stick_and_the_reset() -> None:
    core = ModeSwitcher(KIN, Mode.XY, 0.01)
    core.take_joint_state(load_profile("panda").home_pose(), 0)
    asked: list[bool] = []
    pending = True

    def reset_pending() -> bool:
        asked.append(pending)
        return pending

    assert core.take_joy([0.0, 0.0], buttons(6), 0, SETTINGS, reset_pending).reset
    core.begin_reset()
    core.take_joy([0.8, 0.0], buttons(), 0, SETTINGS, reset_pending)  # deflected: not asked
    assert asked == [] and core.inactive(0, 0.2, 0.2).code is StatusCode.RESETTING
    core.take_joy([0.05, 0.0], buttons(), 0, SETTINGS, reset_pending)  # centred (dead zone), still pending
    assert asked == [True] and core.inactive(0, 0.2, 0.2).code is StatusCode.RESETTING
    pending = False
    core.take_joy([0.0, 0.0], buttons(), 0, SETTINGS, reset_pending)
    assert asked == [True, False] and core.inactive(0, 0.2, 0.2) is None
    core.take_joy([0.5, 0.0], buttons(), 0, SETTINGS, reset_pending)
    motion = core.step(Scales(0.1, 0.5), HoldSettings(max_correction=(0.1, 0.5)))
    assert np.any(motion.hold.velocity != 0.0)
