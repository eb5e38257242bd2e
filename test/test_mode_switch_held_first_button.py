"""A mode button already held in the first Joy mode_switch receives is a press (joy_teleop's
convention: a press is the first message with the button down), and holding it on is still one
press: a Joy stream whose every message holds `next_mode_button` moves xy -> xz once."""

from __future__ import annotations

from ros2_cli import NodeProcess
from ros_graph import RosGraph
from sensor_msgs.msg import Joy
from std_msgs.msg import Header, String

from actionmap_teleop.resources import config_file
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.params import load_yaml_parameters

STARTUP_S = 90.0  # Pinocchio and DDS discovery on a busy 2-core machine


def test_a_button_held_from_the_first_message_switches_the_mode_once() -> None:
    defaults = load_yaml_parameters(config_file("mode_switch.yaml"))
    buttons = [0] * 12
    buttons[defaults["next_mode_button"]] = 1
    with RosGraph() as g:
        probe = g.node("stick")
        modes: list[str] = []
        probe.create_subscription(String, defaults["mode_topic"], lambda m: modes.append(m.data),
                                  topics.MODE_QOS)
        pub = probe.create_publisher(Joy, defaults["joy_topic"], topics.JOY_QOS)
        node = NodeProcess("mode_switch", g.domain_id)
        try:
            assert g.spin_until(lambda: node.has("mode xy;") and pub.get_subscription_count() > 0,
                                STARTUP_S), node.output

            def held() -> None:  # only held messages: whichever arrives first holds the button
                stamp = probe.get_clock().now().to_msg()
                pub.publish(Joy(header=Header(stamp=stamp), axes=[0.0] * 6, buttons=buttons))

            probe.create_timer(0.05, held)
            assert g.spin_until(lambda: modes and modes[-1] == "xz", 10.0), (modes[-3:], node.output)
            g.spin_for(1.5)  # 30 more held messages, and the once-a-second mode repeat
            assert set(modes) <= {"xy", "xz"} and modes[-1] == "xz", modes
            assert node.proc.poll() is None, node.output
        finally:
            node.stop()
