"""`ros2 param set` means what it says: a live parameter changes what the node does at
once, `ros2 param get` shows the value in use, and a read-only one is refused with the
reason. The mapper and joy_input run as their own processes, driven through the real
ros2 CLI; mode_switch's live checks run in-process."""

from __future__ import annotations

import numpy as np
import pytest
from fault_support import CommandLog, Feeder, StatusLog, trusted_manifest
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from ros2_cli import NodeProcess, requires_ros2, ros2, ros2_at_once
from ros_graph import RosGraph
from sensor_msgs.msg import Joy

from actionmap_teleop.ros import topics
from actionmap_teleop.ros.params import READ_ONLY_REASON
from actionmap_teleop.ros.status import StatusCode

STARTUP_S = 90.0  # torch + the model on a busy 2-core machine


@requires_ros2
def test_mapper_speed_scale_and_input_timeout_apply_live(tmp_path) -> None:
    with RosGraph() as g:
        node = g.node("params_live_test")
        feeder = Feeder(node)  # stick up, READY_POSE, every 10 ms, stamped now
        cmds = CommandLog(node)
        status = StatusLog(node, "/mapper/status")
        mapper = NodeProcess("mapper", g.domain_id, "-p", f"model_manifest:={trusted_manifest(tmp_path)}")
        try:
            assert g.spin_until(lambda: bool(cmds.commands) and np.any(cmds.commands[-1][1]), STARTUP_S), \
                mapper.output

            def commands_after_set(settle: float = 0.3) -> list[np.ndarray]:
                g.spin_for(settle)  # what was under way when the set returned
                since = cmds.commands[-1][0]
                g.spin_for(0.3)
                return cmds.since(since + 1e-9)

            assert "Set parameter successful" in ros2(g, "param", "set", "/mapper", "speed_scale", "0.0")
            after = commands_after_set()
            assert len(after) >= 10, "the mapper stopped publishing"
            assert all(not np.any(c) for c in after), "speed_scale 0.0 did not zero the command"
            assert "Double value is: 0.0" in ros2(g, "param", "get", "/mapper", "speed_scale")
            assert mapper.has("parameter speed_scale: 1.0 -> 0.0")

            # An integer, as anyone types it, for a float parameter.
            assert "Set parameter successful" in ros2(g, "param", "set", "/mapper", "speed_scale", "1")
            assert all(np.any(c) for c in commands_after_set()), "speed_scale 1 did not restore motion"

            # input_timeout: an action 0.35 s old is stale at 0.2 s, fresh at 0.5 s.
            feeder.action_offset = -0.35
            assert g.spin_until(lambda: status.last() == StatusCode.STALE_INPUT, 5.0)
            assert "timeout 0.2" in status.entries[-1][2], status.entries[-1][2]
            assert "Set parameter successful" in ros2(g, "param", "set", "/mapper", "input_timeout", "0.5")
            assert g.spin_until(lambda: status.last() == StatusCode.OK, 5.0), status.entries[-1]
            assert all(np.any(c) for c in commands_after_set())
            assert "Double value is: 0.5" in ros2(g, "param", "get", "/mapper", "input_timeout")

            # Read-only: refused with the reason; out of range: refused. The values in use stay.
            rate, model, scale = ros2_at_once(g, ("param", "set", "/mapper", "rate_hz", "50"),
                                              ("param", "set", "/mapper", "model", "/tmp/other.pt"),
                                              ("param", "set", "/mapper", "speed_scale", "7.0"))
            assert "Setting parameter failed" in rate and READ_ONLY_REASON in rate, rate
            assert READ_ONLY_REASON in model, model
            assert "Setting parameter failed" in scale, scale
            rate, scale = ros2_at_once(g, ("param", "get", "/mapper", "rate_hz"),
                                       ("param", "get", "/mapper", "speed_scale"))
            assert "Double value is: 100.0" in rate, rate
            assert "Double value is: 1.0" in scale, scale
        finally:
            mapper.stop()


@requires_ros2
def test_joy_input_mapping_applies_live() -> None:
    with RosGraph() as g:
        node = g.node("params_live_joy_test")
        actions: list[Joy] = []
        node.create_subscription(Joy, topics.ACTION, actions.append, QoSProfile(depth=100))
        joy_pub = node.create_publisher(Joy, topics.JOY, topics.JOY_QOS)

        def send() -> None:
            msg = Joy(axes=[0.5, 0.0], buttons=[])
            msg.header.stamp = node.get_clock().now().to_msg()
            joy_pub.publish(msg)

        node.create_timer(0.02, send)
        joy_input = NodeProcess("joy_input", g.domain_id)

        def action_now() -> float:
            g.spin_for(0.2)
            n = len(actions)
            assert g.spin_until(lambda: len(actions) > n, 5.0), joy_input.output
            return actions[-1].axes[0]

        def set_(name: str, value: str) -> str:
            return ros2(g, "param", "set", "/joy_input", name, value)

        try:
            assert g.spin_until(lambda: bool(actions), 30.0), joy_input.output
            assert action_now() == pytest.approx((0.5 - 0.05) / 0.95)  # config/joy_input.yaml
            assert "successful" in set_("deadzone", "0.6")
            assert action_now() == 0.0
            assert "successful" in set_("deadzone", "0")  # an integer for a float
            assert action_now() == pytest.approx(0.5)
            assert "successful" in set_("scale", "[2, 1]")  # integers for floats
            assert action_now() == pytest.approx(1.0)
            assert "successful" in set_("invert", "[true, false]")
            assert action_now() == pytest.approx(-1.0)
            assert joy_input.has("parameter invert: [False, False] -> [True, False]")
            # A mapping that cannot work is refused whole, a read-only one with the reason; the
            # mapping in use stays.
            deadzone, scale, axes = ros2_at_once(g, ("param", "get", "/joy_input", "deadzone"),
                                                 ("param", "set", "/joy_input", "scale", "[1.0]"),
                                                 ("param", "set", "/joy_input", "axes", "[1, 0]"))
            assert "Double value is: 0.0" in deadzone, deadzone
            assert "Setting parameter failed" in scale and "scale" in scale, scale
            assert READ_ONLY_REASON in axes, axes
            assert action_now() == pytest.approx(-1.0)
        finally:
            joy_input.stop()


def test_mode_switch_scales_apply_live_and_bad_buttons_are_refused() -> None:
    from actionmap_teleop.nodes.mode_switch import ModeSwitchNode

    with RosGraph() as g:
        node = g.add(ModeSwitchNode(context=g.context))
        result = node.set_parameters([Parameter("scale_linear", value=0)])[0]  # an integer
        assert result.successful, result.reason
        assert node.get_parameter("scale_linear").value == 0.0 and node._param("scale_linear") == 0.0
        assert node.set_parameters([Parameter("scale_angular", value=1.5)])[0].successful
        assert node._param("scale_angular") == 1.5
        clash = node.set_parameters([Parameter("next_mode_button", value=6)])[0]  # = reset_button
        assert not clash.successful and "must differ" in clash.reason, clash.reason
        assert node.get_parameter("next_mode_button").value == 1
        fixed = node.set_parameters([Parameter("rate_hz", value=50.0)])[0]
        assert not fixed.successful and READ_ONLY_REASON in fixed.reason, fixed.reason
