"""Zero is sent on every transition to halted, `zero_repeats` times (one per period),
then nothing while halted — for the mapper and for mode_switch."""

from __future__ import annotations

import time

import numpy as np
import pytest
from fault_support import CommandLog, Feeder, mapper_overrides
from mode_switch_support import Joystick
from ros_graph import RosGraph

from actionmap_teleop.nodes.mapper import MapperNode
from actionmap_teleop.nodes.mode_switch import ModeSwitchNode
from actionmap_teleop.safety.halt import ZeroLatch


def test_latch_counts() -> None:
    latch = ZeroLatch(3)
    assert [latch.halt() for _ in range(5)] == [False] * 5  # halted from the start: nothing to stop
    assert latch.move() is True and latch.move() is False
    assert [latch.halt() for _ in range(5)] == [True, True, True, False, False]
    latch.move()
    assert [latch.halt() for _ in range(2)] == [True, True]
    latch.move()  # moving again resets the count
    assert sum(latch.halt() for _ in range(10)) == 3
    with pytest.raises(ValueError):
        ZeroLatch(0)


def halts_with(g: RosGraph, cmds: CommandLog, stop, resume, repeats: int) -> None:
    assert g.spin_until(cmds.moving, 5.0), "never moved"
    stop()
    assert g.spin_until(lambda: not cmds.moving(), 2.0)
    t_first = cmds.commands[-1][0]
    g.spin_for(0.6)
    tail = []
    for t, c in reversed(cmds.commands):
        if np.any(c):
            break
        tail.append(t)
    assert len(tail) == repeats, f"{len(tail)} zeros, expected {repeats}"
    assert max(tail) - min(tail) < 0.05 * repeats + 0.2, "the zeros are not one per period"
    assert max(tail) < t_first + 0.5, "a zero came long after the halt"
    quiet_from = time.monotonic()
    g.spin_for(0.3)
    assert cmds.since(quiet_from) == [], "published while halted"
    resume()


def test_mapper_sends_n_zeros_on_every_halt(tmp_path) -> None:
    with RosGraph() as g:
        g.add(MapperNode(context=g.context, overrides=mapper_overrides(tmp_path, zero_repeats=5)))
        node = g.node("zeros_test")
        cmds, feed = CommandLog(node), Feeder(node)
        feed.buttons = [1]
        halts_with(g, cmds, lambda: setattr(feed, "buttons", [0]), lambda: setattr(feed, "buttons", [1]), 5)
        # A second halt for another reason gets its own five zeros; a reason change while halted none.
        def stop() -> None:
            feed.send_action = False

        def resume() -> None:
            feed.send_action = True

        halts_with(g, cmds, stop, resume, 5)


def test_mode_switch_sends_n_zeros_on_every_halt() -> None:
    from test_mode_switch_bad_input import Arm

    with RosGraph() as g:
        g.add(ModeSwitchNode(context=g.context, overrides={"zero_repeats": 2, "enable_button": 11}))
        node = g.node("zeros_test")
        cmds, joy, _arm = CommandLog(node), Joystick(node), Arm(node)
        joy.buttons[11] = 1
        joy.stick(0.0, 1.0)

        def release() -> None:
            joy.buttons[11] = 0

        def hold() -> None:
            joy.buttons[11] = 1

        halts_with(g, cmds, release, hold, 2)
        halts_with(g, cmds, lambda: setattr(joy, "active", False), lambda: setattr(joy, "active", True), 2)
