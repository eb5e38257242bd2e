"""The participant view shows the mode of a mode-switching trial, and only while it runs.

The real mode_switch node and the view's ROS side (participant_view.ViewNode, no window: the
window's drawing is test_study_participant_view's) on one domain: the view reads mode_switch's
latched initial mode, follows a press of the next-mode button on /joy, shows nothing for a
mode that is not one, and drops the mode within a few seconds of mode_switch going away (the
next trial may be a map's: a stale mode would tell the participant something untrue).
"""

from __future__ import annotations

import time

from ros_graph import RosGraph
from sensor_msgs.msg import Joy
from std_msgs.msg import String

from actionmap_teleop.graph import NodeSpec
from actionmap_teleop.nodes.participant_view import ViewNode
from actionmap_teleop.resources import config_file
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.params import load_yaml_parameters

NEXT_MODE = load_yaml_parameters(config_file("mode_switch.yaml"), "mode_switch")["next_mode_button"]


def _press(g: RosGraph, joy_pub, button: int) -> None:
    for pressed in (True, False):  # mode_switch acts on the press
        msg = Joy(axes=[0.0] * 6, buttons=[0] * 12)
        msg.buttons[button] = int(pressed)
        msg.header.stamp = g.nodes[0].get_clock().now().to_msg()
        joy_pub.publish(msg)
        g.spin_for(0.2)


def test_the_view_shows_the_mode_while_mode_switch_runs():
    with RosGraph([NodeSpec("mode_switch")]) as g:
        view = g.add(ViewNode(context=g.context))
        line = lambda: view.mode_line(time.monotonic())  # noqa: E731
        assert g.spin_until(lambda: line() == "mode 1 of 6: XY translation", 10.0), line()
        probe = g.node("probe")
        joy_pub = probe.create_publisher(Joy, "joy", topics.JOY_QOS)
        assert g.spin_until(lambda: joy_pub.get_subscription_count() > 0, 5.0)
        _press(g, joy_pub, NEXT_MODE)
        assert g.spin_until(lambda: line() == "mode 2 of 6: XZ translation", 5.0), line()

        rogue = probe.create_publisher(String, "mode_switch/mode", topics.MODE_QOS)
        rogue.publish(String(data="warp drive"))
        g.spin_for(0.5)
        assert line() == "mode 2 of 6: XZ translation"  # not a mode: ignored, the last one stays
        probe.destroy_publisher(rogue)

        mode_switch = g["mode_switch"]
        g.executor.remove_node(mode_switch)
        mode_switch.destroy_node()
        g.nodes.remove(mode_switch)
        assert g.spin_until(lambda: line() == "", 10.0), line()
