"""An `axes` index beyond the axes the joystick reports gets one WARN when the first Joy
arrives, naming the index and the Joy's axis count (not one per message); the action is
zero, as for any Joy too short for the mapping."""

from __future__ import annotations

from fault_support import RosoutLog
from rclpy.qos import QoSProfile
from ros_graph import RosGraph
from sensor_msgs.msg import Joy

from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.nodes.joy_input import JoyInputNode
from actionmap_teleop.ros import topics


def test_axis_index_beyond_the_joystick_warns_once(record_property):
    with RosGraph() as g:
        probe = g.node("driver")
        log = RosoutLog(probe)
        node = g.add(JoyInputNode(context=g.context, overrides={"axes": [0, 99]}))
        pub = probe.create_publisher(Joy, topics.JOY, JOY_QOS)
        got: list[Joy] = []
        probe.create_subscription(Joy, topics.ACTION, got.append, QoSProfile(depth=100))
        assert g.spin_until(lambda: pub.get_subscription_count() > 0
                            and node.pub.get_subscription_count() > 0)
        g.spin_for(0.3)
        assert log.warnings("joy_input", "beyond") == []  # nothing known about the joystick yet
        for _ in range(20):
            pub.publish(Joy(axes=[0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
            g.spin_for(0.02)
        assert g.spin_until(lambda: len(got) >= 20, 5.0)
        g.spin_until(lambda: log.warnings("joy_input", "beyond"), 5.0)  # /rosout may trail (once, in CI)
        g.spin_for(0.3)
        beyond = log.warnings("joy_input", "beyond")
        assert len(beyond) == 1, beyond
        assert "axis index 99" in beyond[0] and "8 axes" in beyond[0], beyond[0]
        assert all(list(m.axes) == [0.0, 0.0] for m in got)
        record_property("observed", f"{len(got)} Joy of 8 axes: 1 WARN ({beyond[0][:70]}...), zero actions")
