"""mode_switch stops on bad or missing input: three zero commands, then silence; never NaN.

The joint state comes from the test itself here (a fixed READY_POSE), so each bad
message can be injected exactly; the sim-driven behaviour is in the other tests.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from mode_switch_support import Joystick, Recorder
from ros_graph import RosGraph
from sensor_msgs.msg import JointState

from actionmap_teleop.nodes.mode_switch import ModeSwitchNode
from actionmap_teleop.resources import config_file
from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.params import load_yaml_parameters


class Arm:
    """Publishes a joint state at 100 Hz; `position` may be edited to inject bad values."""

    def __init__(self, node) -> None:
        self.node = node
        self.pub = node.create_publisher(JointState, topics.JOINT_STATES, 10)
        self.names = list(ARM_JOINTS)
        self.position = list(READY_POSE)
        self.active = True
        node.create_timer(0.01, self._tick)

    def _tick(self) -> None:
        if self.active:
            msg = JointState(name=self.names, position=[float(x) for x in self.position])
            msg.header.stamp = self.node.get_clock().now().to_msg()
            self.pub.publish(msg)


def moving(rec: Recorder, g: RosGraph) -> bool:
    """Waits until the node is sending non-zero commands."""
    return g.spin_until(lambda: bool(rec.commands) and any(rec.commands[-1][1]), timeout=5.0)


ZERO_REPEATS = 3  # config/mode_switch.yaml: zeros sent on each transition to halted


def stops_once(rec: Recorder, g: RosGraph) -> None:
    """After a stop: exactly ZERO_REPEATS zero commands (one per period), then nothing for 0.5 s."""
    g.spin_until(lambda: bool(rec.commands) and not any(rec.commands[-1][1]), timeout=2.0)
    assert rec.commands and not any(rec.commands[-1][1]), "no zero command after the stop"
    g.spin_for(0.5)
    run = 0
    while run < len(rec.commands) and not any(rec.commands[-1 - run][1]):
        run += 1
    assert run == ZERO_REPEATS, f"{run} zeros at the end, expected {ZERO_REPEATS}"
    t_first, t_last = rec.commands[-run][0], rec.commands[-1][0]
    assert t_last - t_first < 0.2, f"the zeros were spread over {t_last - t_first:.3f} s"


@pytest.fixture
def graph():
    with RosGraph() as g:
        g.add(ModeSwitchNode(context=g.context, overrides={"enable_button": 11}))
        test = g.node("bad_input_test")
        joy, arm, rec = Joystick(test), Arm(test), Recorder(test)
        joy.buttons[11] = 1  # deadman held
        joy.stick(0.0, 1.0)
        yield g, joy, arm, rec


def all_finite(rec: Recorder) -> bool:
    return all(len(c) == 7 and all(math.isfinite(x) for x in c) for _, c in rec.commands)


def test_nan_axis_stops(graph) -> None:
    g, joy, arm, rec = graph
    assert moving(rec, g)
    joy.axes[1] = float("nan")
    stops_once(rec, g)
    joy.axes[1] = 0.5
    assert moving(rec, g), "fresh valid input must move again"
    assert all_finite(rec)


def test_too_few_axes_stops(graph) -> None:
    g, joy, arm, rec = graph
    assert moving(rec, g)
    joy.axes = [0.3]  # axis_vertical (1) is missing
    stops_once(rec, g)


@pytest.mark.parametrize("fault", ["nan", "missing_joint"])
def test_bad_joint_state_stops(graph, fault: str) -> None:
    g, joy, arm, rec = graph
    assert moving(rec, g)
    if fault == "nan":
        arm.position[3] = float("nan")
    else:
        arm.names = [n.replace("panda_joint4", "elbow") for n in arm.names]
    stops_once(rec, g)
    assert all_finite(rec)


def test_deadman_release_stops(graph) -> None:
    g, joy, arm, rec = graph
    assert moving(rec, g)
    joy.buttons[11] = 0
    stops_once(rec, g)
    joy.buttons[11] = 1
    assert moving(rec, g)


def test_centred_stick_sends_zero_velocity(graph) -> None:
    g, joy, arm, rec = graph
    assert moving(rec, g)
    joy.stick(0.05, -0.08)  # inside the 0.1 dead zone
    t = time.monotonic()
    g.spin_for(0.3)
    recent = [c for (tc, c) in rec.commands if tc > t + 0.1]
    assert recent and all(not any(c) for c in recent)


@pytest.mark.parametrize("preset", ["mode_switch_extreme3d.yaml", "mode_switch_xbox.yaml"])
def test_presets_have_every_parameter(preset: str) -> None:
    values = load_yaml_parameters(config_file(preset), "mode_switch")
    defaults = load_yaml_parameters(config_file("mode_switch.yaml"), "mode_switch")
    assert sorted(values) == sorted(defaults)
    with RosGraph() as g:
        node = g.add(ModeSwitchNode(context=g.context, overrides=values))
        assert node.get_parameter("next_mode_button").value == values["next_mode_button"]
        assert np.isclose(node.get_parameter("scale_linear").value, values["scale_linear"])


def test_conflicting_buttons_refused() -> None:
    with RosGraph() as g, pytest.raises(ValueError, match="must differ"):
        ModeSwitchNode(context=g.context, overrides={"next_mode_button": 3, "reset_button": 3})
